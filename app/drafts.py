"""Recordings in progress, kept on disk so that a reload does not lose them (docs/design.md §6).

**One folder per browser tab, one file per recording.** A tab is known by the id its page
keeps in ``sessionStorage`` (:func:`learch_app.viser_shims.tab_id`: the same across reloads of that
tab, another in every other tab). Each recording of the Demonstrate tab has its own file,
``<data>/drafts/<tab id>/<UTC time to the microsecond>-<random>.json``, rewritten atomically
(:func:`learch.core.fileio.write_atomic`) after every command and removed when the recording
is saved (Finish) or discarded. So:

* a reloaded tab is offered the drafts of that tab, newest first; a new recording started
  before one is resumed writes a file of its own, and the draft offered stays as it was until
  it is resumed or dropped on purpose (``Drop draft``, which asks first);
* another tab never sees them, and nothing it does (record, drop, discard) touches them;
* changing Scenario or Start during a recording keeps the recording as a draft of the tab.

A draft is *claimed* while a live episode records into it (this process's
:data:`_claimed`); a claimed draft is offered to nobody else, so two views of one tab id (a
browser's "Duplicate tab" copies ``sessionStorage``) never write one file. Drafts of a tab
that never comes back stay on disk under its id. The file is plain JSON::

    {"scenario": "complex", "start": [5, 3], "seed": 12, "start_mode": "default",
     "commands": ["up", "right"], "updated": "2026-01-01T12:00:00Z"}

A draft that does not load (a hand-edited file, a scenario no longer bundled, a command the
scenario refuses) is reported once in the log and not offered; its file is left alone.
The one draft per data folder of earlier versions, ``drafts/demonstrate.json``, is not
offered to any tab (:func:`legacy_draft` names it at start so it can be looked at).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import logging
import re
import secrets
import threading
from pathlib import Path

from learch.core.fileio import write_atomic
from learch.core.world import COMMANDS

logger = logging.getLogger(__name__)

FOLDER = "drafts"
LEGACY_FILE = "demonstrate.json"
TAB = re.compile(r"[0-9a-f]{8,64}")
"""A tab id (as :data:`learch_app.viser_shims.TAB_ID`): also the name of the tab's folder."""
DRAFT_FILE = re.compile(r"\d{8}T\d{12}Z-[0-9a-f]{8}\.json")

_claimed: set[Path] = set()
"""Draft files a live episode of this process records into."""
_claimed_lock = threading.Lock()
_reported: set[Path] = set()
"""Draft files already reported as not loading."""


def new_tab_id() -> str:
    return secrets.token_hex(16)


@dataclasses.dataclass(frozen=True)
class Draft:
    """A recording in progress."""

    scenario: str
    start: tuple[int, int]
    seed: int
    start_mode: str
    commands: tuple[str, ...]
    updated: str = ""

    def to_dict(self) -> dict:
        return {"scenario": self.scenario, "start": list(self.start), "seed": self.seed,
                "start_mode": self.start_mode, "commands": list(self.commands),
                "updated": self.updated}

    @classmethod
    def from_dict(cls, data: object) -> "Draft":
        """Raise ``ValueError`` naming the field that is wrong."""
        if not isinstance(data, dict):
            raise ValueError("expected a JSON object")
        scenario, start, seed = data.get("scenario"), data.get("start"), data.get("seed")
        commands, mode = data.get("commands"), data.get("start_mode", "default")
        if not isinstance(scenario, str):
            raise ValueError("scenario: expected a name")
        if not (isinstance(start, list) and len(start) == 2
                and all(isinstance(v, int) for v in start)):
            raise ValueError("start: expected [x, y]")
        if not isinstance(seed, int):
            raise ValueError("seed: expected an integer")
        if not (isinstance(commands, list) and all(c in COMMANDS for c in commands)):
            raise ValueError(f"commands: expected a list of {', '.join(COMMANDS)}")
        if not isinstance(mode, str):
            raise ValueError("start_mode: expected a name")
        return cls(scenario, (start[0], start[1]), seed, mode, tuple(commands),
                   str(data.get("updated", "")))


def read_draft(path: Path) -> Draft | None:
    """The draft in ``path``, or ``None`` (gone, or not a draft: logged)."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except OSError as error:
        logger.warning("%s: the draft could not be read (%s)", path, error)
        return None
    try:
        return Draft.from_dict(json.loads(text))
    except (json.JSONDecodeError, ValueError) as error:
        with _claimed_lock:
            first = path not in _reported
            _reported.add(path)
        if first:
            logger.warning("%s: not a draft, not offered (%s)", path, error)
        return None


def claim(path: Path) -> bool:
    """Record that a live episode records into ``path``; ``False`` if one already does."""
    with _claimed_lock:
        if path in _claimed:
            return False
        _claimed.add(path)
        return True


def release(path: Path) -> None:
    with _claimed_lock:
        _claimed.discard(path)


def claimed(path: Path) -> bool:
    with _claimed_lock:
        return path in _claimed


def legacy_draft(data_dir: Path | str) -> Path | None:
    """The draft file of earlier versions (one per data folder), if there is one."""
    path = Path(data_dir) / FOLDER / LEGACY_FILE
    return path if path.is_file() else None


class DraftStore:
    """The drafts of one browser tab in one data folder."""

    def __init__(self, data_dir: Path | str, tab: str):
        if not TAB.fullmatch(tab):
            raise ValueError(f"tab id {tab!r}: expected 8 to 64 hexadecimal digits")
        self.tab = tab
        self.folder = Path(data_dir) / FOLDER / tab

    def new_path(self) -> Path:
        """A file name for a new recording (not yet written)."""
        stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%S%fZ")
        while True:
            path = self.folder / f"{stamp}-{secrets.token_hex(4)}.json"
            if not path.exists():
                return path

    def save(self, path: Path, draft: Draft) -> None:
        try:
            write_atomic(path, json.dumps(draft.to_dict()))
        except OSError as error:
            logger.warning("%s: the draft could not be saved (%s)", path, error)

    def paths(self) -> list[Path]:
        """The tab's draft files, newest first."""
        try:
            names = [p for p in self.folder.iterdir() if DRAFT_FILE.fullmatch(p.name)]
        except FileNotFoundError:
            return []
        except OSError as error:
            logger.warning("%s: the drafts could not be listed (%s)", self.folder, error)
            return []
        return sorted(names, key=lambda p: p.name, reverse=True)

    def offers(self) -> list[tuple[Path, Draft]]:
        """The drafts no live episode records into, that load and hold a command; newest
        first."""
        found = []
        for path in self.paths():
            if claimed(path):
                continue
            draft = read_draft(path)
            if draft is not None and draft.commands:
                found.append((path, draft))
        return found

    def remove(self, path: Path) -> None:
        try:
            path.unlink(missing_ok=True)
        except OSError as error:
            logger.warning("%s: the draft could not be removed (%s)", path, error)
