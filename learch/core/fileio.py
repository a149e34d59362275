"""Atomic file writes: a file is either complete or absent, never half-written.

Every file learch-nav writes (demonstrations, models, figures, tables) goes through
:func:`write_atomic`: a temporary file in the same folder, flushed to disk, then renamed over
the target with ``os.replace`` (atomic on POSIX and Windows).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

FILE_MODE = 0o644
"""Files are meant to be shared (``mkstemp`` alone would make them 0600)."""
PROBE_BYTES = 64 * 1024
"""Bytes :func:`writable_folder` writes (and removes) to tell a full disk."""
TEMP_STEM = 100
"""Characters of the target's name kept in a temporary file's name (``.<name>.<8>.tmp``), so
that a target name of up to 255 bytes has a temporary name within 255 bytes too."""


def shown_path(path: str | Path | bytes, limit: int = 200) -> str:
    """``path`` for a message: whole up to ``limit`` characters, else its start and end
    around ``...`` (a 5,000-character path still gives a short line that names it)."""
    text = os.fsdecode(path) if isinstance(path, bytes) else str(path)
    text = text.encode("unicode_escape").decode("ascii") if not text.isprintable() else text
    return text if len(text) <= limit else f"{text[:limit - 63]}...{text[-60:]}"


def os_problem(error: OSError) -> str:
    """An :class:`OSError` as a few words (``File name too long``, ``Read-only file
    system``, ``No space left on device``), never a traceback."""
    return error.strerror or type(error).__name__


def writable_folder(path: str | Path, option: str) -> Path:
    """``path`` as a folder to write into, created if needed and probed with a temporary file
    before any work is done (``train --out`` trains for minutes before it writes), so that a
    name too long, a read-only or full disk or a file in the way is one line naming
    ``option`` and the folder, and nothing computed is lost. :class:`UserError` if not."""
    from learch.core.errors import UserError

    path = Path(path).expanduser()
    where = f"{shown_path(path)}: {option}"
    try:
        if path.exists() and not path.is_dir():
            raise UserError(f"{where}: exists and is not a folder")
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path, prefix=".learch-nav-probe.") as probe:
            probe.write(bytes(PROBE_BYTES))  # a full disk refuses these; an empty file it takes
            probe.flush()
            os.fsync(probe.fileno())
    except OSError as error:
        raise UserError(f"{where}: cannot write there: {os_problem(error)}") from None
    return path


def write_atomic(path: str | Path, data: bytes | str) -> Path:
    """Write ``data`` (text is UTF-8 encoded) to ``path`` atomically; creates the folder."""
    path = Path(path)
    payload = data.encode("utf-8") if isinstance(data, str) else data
    folder = path.parent if str(path.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    fd, temporary = tempfile.mkstemp(dir=folder, prefix=f".{path.name[:TEMP_STEM]}.",
                                      suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(payload)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(temporary, FILE_MODE)
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise
    return path
