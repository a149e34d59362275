"""The data folder at start (docs/design.md §6): usable, clean, and bad files set aside.

* :func:`prepare`: the folder (and its ``demonstrations/`` and ``models/``) exists or is
  created, and the app can write in it; otherwise one line (:class:`UserError`), no traceback.
* :func:`clean_temporaries`: a write killed half-way (:func:`learch.core.fileio.write_atomic`)
  leaves its temporary file, ``.<name>.<8 random characters>.tmp``, beside the target. Only
  files of exactly that form, inside the data folder (links not followed), are removed. One
  server per data folder: a second one writing at that moment would lose its write.
* :func:`set_aside`: a saved file the app will not load (a model state that is not what the
  trainer wrote, a demonstration longer than its scenario's horizon) is renamed to
  ``<name>.bad-<UTC time>`` in its folder, out of the loaders' way and kept for the person to
  look at; the app starts without it.
"""

from __future__ import annotations

import datetime as _dt
import logging
import os
import re
import tempfile
from pathlib import Path

from learch.core.errors import UserError
from learch.core.fileio import os_problem, shown_path

logger = logging.getLogger(__name__)

SUBFOLDERS = ("demonstrations", "models")
TEMPORARY = re.compile(r"\..+\.[a-z0-9_]{8}\.tmp")
"""The name of a temporary file of ``write_atomic`` (``tempfile.mkstemp`` with prefix
``.<name>.`` and suffix ``.tmp``)."""


def prepare(data_dir: Path | str) -> Path:
    """The data folder, created if needed and checked writable; :class:`UserError` if not."""
    path = Path(data_dir)
    where = f"data folder {shown_path(path)}"
    try:
        if path.exists() and not path.is_dir():
            raise UserError(f"{where}: not a folder")
        path.mkdir(parents=True, exist_ok=True)
        for name in SUBFOLDERS:
            (path / name).mkdir(exist_ok=True)
        for folder in (path, *(path / name for name in SUBFOLDERS)):
            with tempfile.TemporaryFile(dir=folder, prefix=".learch-nav-probe."):
                pass
    except OSError as error:
        problem = os_problem(error)
        culprit = f" ({shown_path(error.filename)})" if error.filename and str(error.filename) != str(
            path) else ""
        raise UserError(f"{where}: cannot be used: {problem}{culprit}") from None
    return path


def clean_temporaries(data_dir: Path | str) -> list[Path]:
    """Remove the temporary files of interrupted atomic writes under ``data_dir``."""
    removed = []
    for folder, _, names in os.walk(data_dir):
        for name in names:
            path = Path(folder) / name
            if TEMPORARY.fullmatch(name) and path.is_file() and not path.is_symlink():
                try:
                    path.unlink()
                except OSError as error:
                    logger.warning("%s: left over from an interrupted write, not removed (%s)",
                                   path, error.strerror or error)
                    continue
                removed.append(path)
    if removed:
        logger.info("removed %d temporary file(s) left by interrupted writes", len(removed))
    return removed


def set_aside(path: Path) -> Path | None:
    """Rename ``path`` to ``<name>.bad-<UTC time>`` beside it; the new path (``None``, with a
    warning, if it cannot be renamed)."""
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    target = path.with_name(f"{path.name}.bad-{stamp}")
    number = 2
    while target.exists():
        target = path.with_name(f"{path.name}.bad-{stamp}-{number}")
        number += 1
    try:
        path.rename(target)
    except OSError as error:
        logger.warning("%s: could not be set aside (%s)", path, error.strerror or error)
        return None
    return target
