"""What several commands share: reading a model, a policy's name, a folder of demonstrations,
a cell, an output folder. A command never imports another command (a contract of
``pyproject.toml``, docs/architecture.md); what two of them need lives here.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from learch.core.errors import UserError
from learch.core.fileio import os_problem, shown_path


class OutputError(UserError):
    """The output folder cannot be used."""



def parse_start(text: str) -> tuple[int, int]:
    parts = text.replace("[", "").replace("]", "").split(",")
    try:
        x, y = (int(p) for p in parts)
    except ValueError:
        raise UserError(f"--starts: expected a cell X,Y of two integers, got {text!r}") from None
    return (x, y)


def load_model(path: Path):
    """A LEARCH or behaviour-cloning model from ``path`` (told apart by the file's content),
    the file read and parsed once (:func:`learch.learn.model_file.read_document`)."""
    return load_policy_model(path)[1]


def load_policy_model(path: Path, safety: str | None = None):
    """``(spec, model)``: the model in ``path`` (:func:`load_model`) and its spec
    (:mod:`learch.policies`; a LEARCH one acting with ``safety``)."""
    from learch.learn.baseline import BehaviourCloning, is_baseline_file
    from learch.learn.learner import Learch
    from learch.learn.model_file import read_document
    from learch.policies import PolicyKind, PolicySpec

    try:
        found = path.is_file()
    except OSError:  # e.g. a name too long: the reader names the problem
        found = True
    if not found:
        raise UserError(f"{path}: --model: no such file")
    doc = read_document(path)
    if is_baseline_file(doc):
        return PolicySpec(PolicyKind.BASELINE), BehaviourCloning.from_dict(doc, source=str(path))
    model = Learch.from_document(doc, str(path))
    return PolicySpec(PolicyKind.LEARCH, n=int(model.n_steps), safety=safety), model


def policy_spec(name: str, option: str = "--policy"):
    """The spec ``name`` (learch.policies), one line naming ``option`` if it is not one."""
    from learch.policies import PolicySpec, SpecError

    try:
        return PolicySpec.parse(name)
    except SpecError as error:
        raise UserError(f"{option}: {error} (e.g. demonstrator, demonstrator:<style>, adaptive, "
                        "adaptive:low, learch:5,shield)") from None


def load_demos(folder: Path) -> list:
    """The folder's demonstrations; warnings for skipped files go to stderr."""
    from learch.demos.files import ANYWHERE, load_folder

    try:
        found = folder.is_dir()
    except OSError as error:  # a name too long, a folder it may not read
        raise UserError(f"{shown_path(folder)}: --demos: cannot read: {os_problem(error)}") \
            from None
    if not found:
        raise UserError(f"{folder}: --demos: no such folder")
    # The person named this folder on their own command line: its scenario paths are theirs.
    demos, warnings = load_folder(folder, scenario_folders=ANYWHERE)
    if not demos:  # one line, whatever was skipped: the first file's problem and the count
        skipped = "" if not warnings else (
            f": {warnings[0].removeprefix('skipped ')}" if len(warnings) == 1 else
            f": {len(warnings)} skipped, the first {warnings[0].removeprefix('skipped ')}")
        raise UserError(f"{folder}: --demos: no usable demonstration file{skipped}")
    for warning in warnings:
        print(f"learch-nav: warning: {warning}", file=sys.stderr)
    return demos


def output_folder(text: str) -> Path:
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise OutputError(f"--out {text}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputError(f"--out {text}: cannot create folder: {error.strerror}") from None
    if not os.access(path, os.W_OK):
        raise OutputError(f"--out {text}: folder is not writable")
    return path
