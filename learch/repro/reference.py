"""The previous implementation of the learner, for ``learch-nav bench`` to measure beside this
one in the same run (docs/design.md §3, last paragraph), and the runner of :mod:`learch.repro.probe`.

The reference is the library at :data:`REFERENCE_COMMIT`, the last commit before the training
set kept distinct states and instances with their counts (every instance's graph and rows
stored, AdaBoost on the repeated rows). :func:`reference_tree` exports its ``learch/`` package
with ``git archive`` from the repository this package lives in; outside a git checkout (a plain
install) there is no reference and the bench says so.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REFERENCE_COMMIT = "f57834b85d2fb87130762106b6528e4802c08cd8"
"""AdaBoost rounds on a 2**-52 grid: the learner before distinct rows with counts."""
HERE = Path(__file__).resolve().parents[2]
"""The tree this package is imported from (the directory holding ``learch/``)."""


def reference_tree(commit: str = REFERENCE_COMMIT) -> tuple[Path | None, str]:
    """``(directory holding the reference's learch/, description)``, or ``(None, why not)``.
    The caller removes the directory (:func:`remove_tree`)."""
    if shutil.which("git") is None:
        return None, "no reference: git is not installed"
    found = subprocess.run(["git", "-C", str(HERE), "rev-parse", "--verify", "--quiet",
                            f"{commit}^{{commit}}"], capture_output=True, text=True, check=False)
    if found.returncode != 0:
        return None, f"no reference: commit {commit[:10]} is not in a git repository at {HERE}"
    target = Path(tempfile.mkdtemp(prefix="learch-reference-"))
    archive = subprocess.run(["git", "-C", str(HERE), "archive", "--format=tar", commit, "learch"],
                             capture_output=True, check=False)
    if archive.returncode != 0:
        remove_tree(target)
        return None, f"no reference: git archive {commit[:10]} failed"
    subprocess.run(["tar", "-x", "-C", str(target)], input=archive.stdout, check=True)
    return target, f"the library at commit {commit[:10]}"


def remove_tree(tree: Path | None) -> None:
    if tree is not None:
        shutil.rmtree(tree, ignore_errors=True)


def run_probe(task: dict, tree: Path) -> dict:
    """Run :mod:`learch.repro.probe`'s source in a fresh process importing ``learch`` from
    ``tree``; its JSON result (which names the ``learch`` it imported)."""
    source = (Path(__file__).with_name("probe.py")).read_text(encoding="utf-8")
    env = dict(os.environ, PYTHONPATH=str(tree))
    completed = subprocess.run([sys.executable, "-c", source], input=json.dumps(task),
                               capture_output=True, text=True, cwd=str(tree), env=env, check=False)
    if completed.returncode != 0:
        tail = completed.stderr.strip().splitlines()[-1:] or ["no message"]
        raise RuntimeError(f"bench probe {task['task']!r} in {tree} failed: {tail[0]}")
    result = json.loads(completed.stdout)
    if not Path(result["library"]).resolve().is_relative_to(Path(tree).resolve()):
        raise RuntimeError(f"bench probe imported {result['library']}, not the tree {tree}")
    return result
