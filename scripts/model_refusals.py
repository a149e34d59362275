"""Time and memory of every absurd model file's refusal, and of the largest model within limits.

    python scripts/model_refusals.py            # the table (Markdown)

Each absurd file of ``tests/fuzzing.py`` (``ABSURD_LEARCH``, ``ABSURD_BASELINE``) is given to
``learch-nav eval --model`` in a process of its own; the table shows its exit status, lines on
stderr, CPU seconds and peak resident memory (the whole process: Python and its imports
included, about 100 MB before any file is read). The last rows load the largest LEARCH model
within every limit (10,000 iterations, 99,990 stumps, N = 3 step-shared) and time one ``act``.
Exits with status 1 when a refusal is not one line with exit status 2 within
:data:`LIMIT_CPU_S` and :data:`LIMIT_RSS_MB` (the in-process bounds of ``scripts/fuzz.py`` are
tighter: the loader alone).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

import fuzzing  # noqa: E402 - the absurd files shared with tests/test_model_limits.py


PEAK = (
    "import atexit, os, sys\n"
    "def _peak(out=os.environ['LEARCH_PEAK_FILE']):\n"
    "    with open('/proc/self/status') as status:\n"
    "        kb = next(line.split()[1] for line in status if line.startswith('VmHWM'))\n"
    "    with open(out, 'w') as f:\n"
    "        f.write(kb)\n"
    "atexit.register(_peak)\n"
)
"""Run first in every child: at exit it writes the child's own peak resident memory
(``VmHWM``, of the memory map made by ``exec``). ``ru_maxrss`` from ``wait4`` will not do:
Linux counts in it the parent's memory at ``fork``, and this script holds 50 MB files."""
LIMIT_CPU_S = 2.0
LIMIT_RSS_MB = 300.0
"""The issue's bound for one refusal: CPU seconds beyond those of starting Python and
importing learch (measured first, about 1.5 s on a loaded machine), and peak resident memory of
the whole ``learch-nav eval`` process (Python and its imports included)."""


def run(code: str, args: list[str]) -> tuple[int, int, float, float, float]:
    """(exit status, stderr lines, CPU s, wall s, peak RSS MB) of ``python -c code args``."""
    with tempfile.NamedTemporaryFile(suffix=".peak") as peak:
        began = time.perf_counter()
        child = subprocess.Popen([sys.executable, "-c", PEAK + code, *args],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                 env=dict(os.environ, PYTHONPATH=str(ROOT),
                                          LEARCH_PEAK_FILE=peak.name), cwd=ROOT)
        err = child.stderr.read()
        _, status, usage = os.wait4(child.pid, 0)
        child.returncode = os.waitstatus_to_exitcode(status)
        wall = time.perf_counter() - began
        text = Path(peak.name).read_text()
    lines = len(err.decode("utf-8", "replace").strip().splitlines())
    return (child.returncode, lines, usage.ru_utime + usage.ru_stime, wall,
            int(text) / 1024 if text else float("nan"))


CLI = "import runpy; runpy.run_module('learch', run_name='__main__')"
"""``python -m learch`` (its arguments after ``-c``)."""


def largest_model(folder: Path, seed: bytes) -> Path:
    """The N = 3 step-shared seed grown to every limit: 10,000 iterations, 3,333 rounds of 30
    stumps (99,990 stumps), weights and etas as training makes them."""
    doc = json.loads(seed)
    rounds = [dict(doc["rounds"][i % len(doc["rounds"])], eta=1.0 / (i + 1) ** 0.5)
              for i in range(3_333)]
    record = doc["history"][0]
    history = [dict(record, iteration=i + 1, updated=i < len(rounds), eta=1.0 / (i + 1) ** 0.5)
               for i in range(10_000)]
    doc.update(rounds=rounds, history=history)
    doc["params"]["n_iter"] = 10_000
    path = folder / "largest.json"
    path.write_text(json.dumps(doc, indent=1))
    return path


def main() -> int:
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch)
        seeds = fuzzing.LOADERS["model"].seeds(folder)
        print("| file | bytes | exit | stderr lines | CPU s | wall s | peak RSS MB |")
        print("|---|---|---|---|---|---|---|")
        worst = [0.0, 0.0]
        bad = []
        baseline = run("import learch.commands.eval, learch.learn.learner", [])
        for name, _, _ in fuzzing.ABSURD_LEARCH + fuzzing.ABSURD_BASELINE:
            data, _ = fuzzing.absurd_model(seeds, name)
            path = folder / "absurd.json"
            path.write_bytes(data)
            del data
            code, lines, cpu, wall, rss = run(CLI, ["eval", "--model", str(path),
                                                    "--scenario", "simple-dynamic"])
            over = cpu - baseline[2] > LIMIT_CPU_S or not rss <= LIMIT_RSS_MB
            if code != 2 or lines != 1 or over:
                bad.append(name)
            worst = [max(worst[0], cpu), max(worst[1], rss)]
            print(f"| {name} | {path.stat().st_size:,} | {code} | {lines} | {cpu:.2f} | "
                  f"{wall:.2f} | {rss:.0f} |", flush=True)
        path = largest_model(folder, seeds[1])
        probe = ("import sys, time; from learch.learn import Learch; "
                 "from learch import load_scenario, initial_world; t = time.process_time(); "
                 "m = Learch.load(sys.argv[1]); t1 = time.process_time(); "
                 "w = initial_world(load_scenario('simple-dynamic')); m.act(w); "
                 "t2 = time.process_time(); m.act(w); "
                 "print(f'load {t1 - t:.2f} s, first act {t2 - t1:.3f} s, '"
                 "f'stumps {sum(len(r.feature) for r in m.rounds_)}', file=sys.stderr)")
        code, _, cpu, wall, rss = run(probe, [str(path)])
        print(f"| largest model within limits ({path.stat().st_size:,} bytes): load and 2 acts "
              f"| | {code} | | {cpu:.2f} | {wall:.2f} | {rss:.0f} |")
        print(f"| python with learch imported, nothing read | | {baseline[0]} | | "
              f"{baseline[2]:.2f} | {baseline[3]:.2f} | {baseline[4]:.0f} |")
        print(f"\nrefusals not one line with exit 2 within {LIMIT_CPU_S:g} CPU s (beyond the "
              f"imports' {baseline[2]:.2f} s) and {LIMIT_RSS_MB:g} MB: {len(bad)}"
              f"{' (' + ', '.join(bad) + ')' if bad else ''}; slowest {worst[0]:.2f} CPU s; "
              f"largest peak {worst[1]:.0f} MB RSS")
        subprocess.run([sys.executable, "-c", probe, str(path)],
                       env=dict(os.environ, PYTHONPATH=str(ROOT)), cwd=ROOT)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
