"""Seeded malformed files for the file loaders, and the harness that feeds them to a loader.

Used by tests/test_fuzz.py (a few hundred files per loader) and scripts/fuzz.py (thousands).
Case ``i`` of loader ``L`` under seed ``S`` is a pure function of ``(S, L, i)``: a failure is
reproduced with ``scripts/fuzz.py --loader L --seed S --case i --show``.

A case starts from a good file (a bundled scenario, a demonstration of one) and applies one to
three mutations: truncation, byte flips, junk and non-UTF-8 bytes, a field set to a value of
the wrong type (huge and negative numbers, NaN/inf, deep nesting, long strings, dates, tags,
anchors), huge or odd maps, unknown and duplicate keys, YAML tags, aliases, several documents.
Model files also get ``absurd`` cases (:data:`ABSURD_LEARCH`, :data:`ABSURD_BASELINE`): sizes
and values beyond every limit of a model file (empty rounds by the million, arrays of zeros,
rounds of 300,000 stumps, 1e308 weights, costs that would overflow, 5 MB values).

Every outcome must be a :class:`~learch.core.errors.UserError` whose message is one line that
starts with the file's name, or a valid object; each within :data:`CASE_SECONDS` of CPU time
and :data:`CASE_BYTES` of memory growth (tracemalloc's peak).

To fuzz another loader, add a :class:`Loader` to :data:`LOADERS`: its ``seeds`` return good
files as bytes, ``load(data, name)`` reads one, ``valid(obj)`` checks a result, ``extra``
names mutations of its own (:data:`EXTRA_MUTATIONS`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import random
import signal
import tempfile
import time
import tracemalloc
import zlib
from pathlib import Path
from typing import Any, Callable

import yaml

from learch.core.errors import UserError
from learch.core.limits import MAX_AGENTS, MAX_HEIGHT, MAX_HORIZON, MAX_WIDTH
from learch.core.scenario import Scenario, bundled_dir, bundled_names, load_scenario, parse_scenario
from learch.core.world import initial_world
from learch.demos.files import ANYWHERE, Demonstration, dumps, loads
from fuzzing_absurd import ABSURD_BASELINE, ABSURD_LEARCH, _absurd, absurd_model  # noqa: F401
from fuzzing_mutations import _WEIGHTS, MUTATIONS

CASE_SECONDS = 2.0
"""CPU seconds one file may take, at most (the bound of the hardening issue; the slowest
refusals, models of 10,001 rounds or 102,000 stumps, took 1.0-1.5 s on a loaded machine)."""
CASE_BYTES = 300 * 2**20
"""Memory one file may add at its peak (tracemalloc), at most (the same issue's bound)."""
WATCHDOG_SECONDS = 20
"""Wall-clock seconds after which a case is stopped and counted as a hang."""

OUTCOMES = ("one-line error", "traceback", "bad message", "hang/runaway", "loaded anyway")


# --------------------------------------------------------------------------------------------
# Loaders


@dataclasses.dataclass(frozen=True)
class Loader:
    name: str
    seeds: Callable[[Path], list[bytes]]
    """Good files (bytes); the argument is a scratch folder for files they refer to."""
    load: Callable[[bytes, str], Any]
    valid: Callable[[Any], bool]
    extra: tuple[str, ...] = ()
    """Mutations of :data:`EXTRA_MUTATIONS` this loader's files also get."""


def _scenario_seeds(folder: Path) -> list[bytes]:
    files = [(bundled_dir() / f"{name}.yaml").read_bytes() for name in bundled_names()]
    doc = yaml.safe_load(files[0])
    files.append(json.dumps(doc).encode())  # JSON is YAML too
    return files


def _scenario_valid(scenario: Any) -> bool:
    return (isinstance(scenario, Scenario) and scenario.width <= MAX_WIDTH
            and scenario.height <= MAX_HEIGHT and len(scenario.agents) <= MAX_AGENTS
            and scenario.horizon <= MAX_HORIZON and initial_world(scenario) is not None)


_OWN_SCENARIO = """\
name: own
map: |
  .....
  .#...
  .....
robot: [0, 0]
waypoints: [[4, 2]]
horizon: 12
agents:
  - {name: pacer, start: [2, 1], motion: {type: script, moves: RRLL, loop: true}}
"""


def _demonstration_seeds(folder: Path) -> list[bytes]:
    from learch.expert.demonstrator import Demonstrator

    own = folder / "own.yaml"
    own.write_text(_OWN_SCENARIO)
    created = "2024-05-06T07:08:09+00:00"
    demos = [
        Demonstrator("direct").demonstrate(load_scenario("simple-dynamic"), seed=2, created=created),
        Demonstrator("smooth").demonstrate(load_scenario("trap"), seed=1, created=created),
        Demonstrator("direct").demonstrate(load_scenario(own), created=created),
    ]
    stops = Demonstration(scenario=load_scenario("gateway-yield"), start=(0, 0),
                          commands=("stop",) * 40, source="human", created=created)
    demos.append(stops)  # an episode that ends at the horizon
    return [dumps(d) for d in demos] + [dumps(demos[0], "json"), dumps(demos[2], "json")]


def _demonstration_valid(demo: Any) -> bool:
    return isinstance(demo, Demonstration) and len(demo.commands) <= demo.scenario.horizon


def _load_demonstration(data: bytes, name: str) -> Demonstration:
    # Half the files are read as the loader's default does (a recorded path is followed only
    # into the bundled folder: one neutral error elsewhere); the other half as files a person
    # named on their own command line (ANYWHERE).
    folders = () if zlib.crc32(data) % 2 else ANYWHERE
    return loads(data, name=name, scenario_folders=folders)


def _model_seeds(folder: Path) -> list[bytes]:
    from learch.expert.demonstrator import Demonstrator
    from learch.learn import BehaviourCloning, Learch

    scenario = load_scenario("simple-dynamic")
    demos = [Demonstrator("direct").demonstrate(scenario, seed=s) for s in range(2)]
    files = []
    for n_steps, cost in ((1, "indexed"), (3, "shared")):
        path = Learch(n_steps=n_steps, n_iter=3, cost=cost).fit(demos).save(folder / f"m{n_steps}.json")
        files.append(path.read_bytes())
    files.append(BehaviourCloning().fit(demos).save(folder / "bc.json").read_bytes())
    return files


def _load_model(data: bytes, name: str) -> Any:
    import tempfile as _tempfile

    from learch.commands.common import load_model

    # Read from the scratch folder as the working directory, so messages name the file as given.
    with _tempfile.TemporaryDirectory() as scratch, contextlib.chdir(scratch):
        Path(name).write_bytes(data)
        return load_model(Path(name))


def _model_valid(model: Any) -> bool:
    from learch.learn import BehaviourCloning, Learch

    if isinstance(model, BehaviourCloning):
        return True
    return isinstance(model, Learch) and 1 <= model.n_steps <= 5


# --------------------------------------------------------------------------------------------
# Uploads through the app's gate (learch_app.store.AppState.upload): parser differentials, server files

SECRET_LINE = "TOP-SECRET first line of a server file"
"""The first line of a file on the server that uploads name; no answer may quote it."""
DIFFERENTIALS = {"created": "2024-02-30", "scenario_hash": "=", "seed": "1:40"}
"""Values the loader's parser and PyYAML's SafeLoader read differently (an impossible date,
YAML 1.1's value key, a sexagesimal number): the gate once ran on the other reading."""
_UPLOAD: dict[str, Any] = {}


def _upload_seeds(folder: Path) -> list[bytes]:
    """Good uploads, and uploads naming a server file, a missing file and paths too long for a
    file system as their ``scenario_path``, each with one value two YAML readings disagree
    on (unquoted)."""
    from learch_app.store import AppState
    from learch.demos.files import demonstration_to_dict
    from learch.expert.demonstrator import Demonstrator

    secret = folder / "secret.txt"
    secret.write_text(SECRET_LINE + "\n")
    _UPLOAD["state"] = AppState(folder / "upload-data")
    demo = Demonstrator("direct").demonstrate(load_scenario("simple-dynamic"), seed=2,
                                             created="2024-05-06T07:08:09+00:00")
    files = _demonstration_seeds(folder)[:2]
    paths = [secret, folder / "missing.yaml", folder / ("x" * 300) / "s.yaml",
             "/" + "y" * 5000, folder / "upload-data" / ("z" * 256 + ".yaml")]
    for index, path in enumerate(paths):
        doc = dict(demonstration_to_dict(demo), scenario="not-bundled", scenario_path=str(path))
        field = sorted(DIFFERENTIALS)[index % len(DIFFERENTIALS)]
        files.append("".join(f"{key}: {DIFFERENTIALS[field] if key == field else json.dumps(v)}\n"
                             for key, v in doc.items()).encode())
    return files


def _load_upload(data: bytes, name: str) -> Any:
    from learch.core.errors import UserError as _UserError

    try:
        return _UPLOAD["state"].upload(name, data)
    except _UserError as error:
        if "TOP-SECRET" in str(error):
            raise AssertionError(f"the answer quotes a server file: {str(error)[:200]}") from None
        raise


def _upload_valid(entry: Any) -> bool:
    from learch_app.store import DemoEntry

    return isinstance(entry, DemoEntry) and entry.demo.scenario.name != "not-bundled"


LOADERS: dict[str, Loader] = {
    "model": Loader("model", _model_seeds, _load_model, _model_valid, extra=("absurd",)),
    "scenario": Loader("scenario", _scenario_seeds,
                       lambda data, name: parse_scenario(data, source=name), _scenario_valid),
    "demonstration": Loader("demonstration", _demonstration_seeds, _load_demonstration,
                            _demonstration_valid),
    "upload": Loader("upload", _upload_seeds, _load_upload, _upload_valid),
}


EXTRA_MUTATIONS: dict[str, tuple[Callable[[random.Random, bytes], bytes], int]] = {
    "absurd": (_absurd, 4),
}
"""Mutations for some loaders only (:attr:`Loader.extra`), with their weights; applied to a
good seed only, as ``structured``."""


def case(seeds: list[bytes], seed: int, loader: str, index: int) -> tuple[bytes, list[str]]:
    """The file of case ``index`` and the names of the mutations that made it."""
    rng = random.Random(f"{seed}:{loader}:{index}")
    data = seeds[rng.randrange(len(seeds))]
    weights = dict(_WEIGHTS)
    weights.update({name: EXTRA_MUTATIONS[name][1] for name in LOADERS[loader].extra}
                   if loader in LOADERS else {})
    names = rng.choices(list(weights), weights=list(weights.values()), k=rng.choice([1, 1, 2, 3]))
    applied = []
    for name in names:
        if name in ("structured", *EXTRA_MUTATIONS) and applied:
            continue  # only a good seed is parsed here (a mutated one may be a bomb)
        mutate = MUTATIONS[name] if name in MUTATIONS else EXTRA_MUTATIONS[name][0]
        data = mutate(rng, data)
        applied.append(name)
    return data, applied


# --------------------------------------------------------------------------------------------
# Running


@dataclasses.dataclass
class Result:
    outcome: str
    seconds: float
    peak_bytes: int
    detail: str = ""


class _Watchdog(BaseException):
    """Raised by the alarm in a case that runs away (not an Exception: no loader catches it)."""


@contextlib.contextmanager
def _watchdog(seconds: int):
    if not hasattr(signal, "SIGALRM"):  # pragma: no cover - no alarms on this platform
        yield
        return

    def ring(signum, frame):
        raise _Watchdog()

    previous = signal.signal(signal.SIGALRM, ring)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def run_one(loader: Loader, data: bytes, name: str) -> Result:
    """Feed one file to ``loader`` and sort the outcome into :data:`OUTCOMES`."""
    started = not tracemalloc.is_tracing()
    if started:
        tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    tracemalloc.reset_peak()
    cpu = time.process_time()
    outcome, detail = "", ""
    try:
        with _watchdog(WATCHDOG_SECONDS):
            result = loader.load(data, name)
        outcome = "loaded anyway" if loader.valid(result) else "traceback"
        detail = "" if outcome == "loaded anyway" else f"invalid object {type(result).__name__}"
    except _Watchdog:
        outcome, detail = "hang/runaway", f"still running after {WATCHDOG_SECONDS} s"
    except UserError as error:
        message = str(error)
        good = message.startswith(f"{name}: ") and "\n" not in message and "\r" not in message
        outcome = "one-line error" if good and len(message) <= 600 else "bad message"
        detail = message[:300]
    except Exception as error:  # noqa: BLE001 - what the fuzzer looks for
        outcome, detail = "traceback", f"{type(error).__name__}: {str(error)[:200]}"
    seconds = time.process_time() - cpu
    peak = tracemalloc.get_traced_memory()[1] - base
    if started:
        tracemalloc.stop()
    if outcome != "hang/runaway" and (seconds > CASE_SECONDS or peak > CASE_BYTES):
        detail = f"{seconds:.2f} s CPU, {peak / 2**20:.0f} MB peak ({outcome}: {detail})"
        outcome = "hang/runaway"
    return Result(outcome, seconds, peak, detail)


def run(loader_name: str, count: int, seed: int, folder: Path | None = None,
        on_result: Callable[[int, list[str], Result], None] | None = None) -> dict[str, int]:
    """Run ``count`` cases of one loader; the number of each outcome."""
    loader = LOADERS[loader_name]
    with contextlib.ExitStack() as stack:
        if folder is None:
            folder = Path(stack.enter_context(tempfile.TemporaryDirectory()))
        seeds = loader.seeds(folder)
        counts = dict.fromkeys(OUTCOMES, 0)
        tracemalloc.start()
        try:
            for index in range(count):
                data, names = case(seeds, seed, loader_name, index)
                result = run_one(loader, data, f"case{index}.{'yaml' if index % 3 else 'json'}")
                counts[result.outcome] += 1
                if on_result is not None:
                    on_result(index, names, result)
        finally:
            tracemalloc.stop()
    return counts


# --------------------------------------------------------------------------------------------
# The largest files within every limit


def worst_case_scenario() -> str:
    """A scenario at every limit of :mod:`learch.core.limits`: a 200x200 map, 400 agents (200
    scripted with 1,000-letter looping scripts, one in each column, and 200 ``ahead`` agents
    that yield and re-enter), horizon 1,000, 100 waypoints, 1,000 starts, 100-character names."""
    from learch.core import limits

    width, height = limits.MAX_WIDTH, limits.MAX_HEIGHT
    rows = ["." * width for _ in range(height)]
    script = "U" * (height - 1) + "D" * (height - 1)
    script += "S" * (limits.MAX_SCRIPT - len(script))
    agents = []
    for k in range(limits.MAX_AGENTS):
        name = f"agent-{k:03d}".ljust(limits.MAX_NAME, "x")
        j = k // 2
        if k % 2 == 0:  # scripted, each in a column of its own (every column of the map)
            start, motion = [j % width, 0], f"{{type: script, moves: {script}, loop: true}}"
        else:  # rows 1..199 (then row 1 again, further right), clear of the robot's starts
            start, motion = [150 + j % 40 + 5 * (j // (height - 1)), 1 + j % (height - 1)], \
                "{type: ahead, direction: right, yields: true, respawn: true}"
        agents.append(f"  - name: {name}\n    start: {start}\n    motion: {motion}\n")
    starts = [[x, y] for x in range(101, 141) for y in range(100, 125)][: limits.MAX_STARTS]
    waypoints = [[width - 1, y] for y in range(height - limits.MAX_WAYPOINTS, height)]
    return (f"name: {'w' * limits.MAX_NAME}\nmap: |\n" + "".join(f"  {row}\n" for row in rows)
            + f"starts: {json.dumps(starts)}\nwaypoints: {json.dumps(waypoints)}\n"
            + f"horizon: {limits.MAX_HORIZON}\nagents:\n" + "".join(agents))


def worst_case_demonstration(scenario: Scenario) -> Demonstration:
    """A demonstration of as many commands as the scenario's horizon, the robot pacing."""
    pattern = ("up",) * 50 + ("down",) * 50
    commands = (pattern * (scenario.horizon // len(pattern) + 1))[: scenario.horizon]
    return Demonstration(scenario=scenario, start=scenario.starts[0], commands=commands,
                         source="human", created="2024-05-06T07:08:09+00:00")
