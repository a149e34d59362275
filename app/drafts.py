"""The demonstration being recorded, kept on disk so that a reload does not lose it (DESIGN §6).

One draft per data folder, ``<data>/drafts/demonstrate.json``, rewritten atomically
(:func:`learch.core.fileio.write_atomic`) after every command of the Demonstrate tab and
removed when the recording is saved or discarded. A new page finds it and offers to resume
it. The file is plain JSON::

    {"scenario": "complex", "start": [5, 3], "seed": 12, "start_mode": "default",
     "commands": ["up", "right"], "updated": "2026-01-01T12:00:00Z"}

A draft that does not load (a hand-edited file, a scenario no longer bundled, a command the
scenario refuses) is reported once in the log and ignored.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from pathlib import Path

from learch.core.fileio import write_atomic
from learch.core.world import COMMANDS

logger = logging.getLogger(__name__)

FILE_NAME = "demonstrate.json"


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


class DraftStore:
    """The draft file of one data folder."""

    def __init__(self, data_dir: Path | str):
        self.path = Path(data_dir) / "drafts" / FILE_NAME

    def save(self, draft: Draft) -> None:
        try:
            write_atomic(self.path, json.dumps(draft.to_dict()))
        except OSError as error:
            logger.warning("%s: the draft could not be saved (%s)", self.path, error)

    def load(self) -> Draft | None:
        """The saved draft, or ``None`` (no file, or one that does not load)."""
        try:
            text = self.path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return None
        except OSError as error:
            logger.warning("%s: the draft could not be read (%s)", self.path, error)
            return None
        try:
            return Draft.from_dict(json.loads(text))
        except (json.JSONDecodeError, ValueError) as error:
            logger.warning("%s: not a draft, ignored (%s)", self.path, error)
            return None

    def clear(self) -> None:
        try:
            self.path.unlink(missing_ok=True)
        except OSError as error:
            logger.warning("%s: the draft could not be removed (%s)", self.path, error)
