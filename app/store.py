"""The data every browser tab shares (docs/design.md §6): saved demonstrations, models, the trainer.

:class:`AppState` is one per server. A lock guards it, and ``version`` grows at every change
of the saved data (or of its figures, :mod:`learch_app.episodes_table`) so that pages know
to refresh. Models live in the
:class:`~learch_app.trainer.Trainer`; :meth:`AppState.policy` hands out snapshots of them.

Data folder layout (everything the app writes lives under it)::

    <data>/demonstrations/   one file per demonstration (learch.demos.files)
    <data>/trash/            demonstrations deleted on the page (Undo moves them back)
    <data>/models/<scenario>/  learch-n<N>.json + its .state.json, baseline.json
    <data>/drafts/<tab id>/  recordings in progress (learch_app.drafts)
    <data>/server.lock       the pid of the server using the folder (learch_app.serverlock)

An upload with the content of a saved demonstration (the same record: scenario content,
start, commands, source, seed, creation time; the label aside) is not saved again: it would
train twice.

Every demonstration file passes :mod:`learch_app.intake` before the loader replays it: an upload may
name only a bundled scenario or a scenario file in the data folder, and no file may hold
more commands than its scenario's horizon (a saved one that does is set aside at start,
:func:`learch_app.datadir.set_aside`).
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

from learch_app import datadir, intake
from learch_app.episodes_table import FigureCache, Row
from learch_app.locking import locked
from learch_app.errors import AppError, UploadError
from learch_app.policies import PolicyKey, PolicyKind, learch_key, learned_keys, learned_policy
from learch.core.errors import UserError
from learch.core.fileio import write_atomic
from learch.core.parsing import read_limited
from learch.core.scenario import Scenario, bundled_names, load_scenario
from learch.demos import files as demos_io
from learch.demos.files import Demonstration
from learch.demos.record import trimmed

if TYPE_CHECKING:  # pragma: no cover
    from learch_app.slots import Goal
    from learch_app.trainer import Trainer

logger = logging.getLogger(__name__)

DEFAULT_SCENARIO = "complex"
DISAGREEMENT_N = 5
"""The model the Saved table measures each demonstration against (the paper's N=5)."""
TRASH = "trash"
MAX_UPLOAD_BYTES = 262_144
"""Bytes of an uploaded (or, at start, a saved) demonstration file, before it is read: room
for a horizon of 250,000 ticks (:func:`learch_app.intake.max_bytes` then holds it to its scenario)."""


def _record(demo: Demonstration) -> tuple:
    """What makes two demonstrations the same (the label aside): the scenario's content and
    every recorded field, wherever the scenario file was read from."""
    return (demo.scenario.content_hash, tuple(demo.start), tuple(demo.commands), demo.source,
            demo.seed, demo.created, demo.instances_from, demo.handback, demo.takeover_reason)


@dataclasses.dataclass(frozen=True)
class DemoEntry:
    """A saved demonstration as listed on the page."""

    name: str
    """File name inside the demonstrations folder."""
    demo: Demonstration
    ticket: int | None = None
    """The trainer's ticket when it was saved in this run (``None``: no trainer, or found on
    disk at start); :meth:`learch_app.trainer.Trainer.done` tells when a model has trained on it."""

    @property
    def scenario(self) -> str:
        return self.demo.scenario.name

    @property
    def source_kind(self) -> str:
        """``human``, ``expert`` or ``correction`` (the style of an expert is dropped)."""
        return self.demo.source.split(":", 1)[0]


class AppState:
    """The data shared by every tab: saved demonstrations, models (through the trainer)."""

    def __init__(self, data_dir: Path | str, trainer: "Trainer | None" = None,
                 models_dir: Path | str | None = None, learner: str = "paper"):
        self.data_dir = Path(data_dir)
        self.demos_dir = self.data_dir / "demonstrations"
        self.models_dir = Path(models_dir) if models_dir is not None else self.data_dir / "models"
        self.learner = learner
        """Which models the trainer trains (``serve --learner``; :data:`learch_app.slots.LEARNERS`)."""
        self.demos_dir.mkdir(parents=True, exist_ok=True)
        self.models_dir.mkdir(parents=True, exist_ok=True)
        self.trainer = trainer
        self._lock = threading.RLock()
        self._scenarios: dict[str, Scenario] = {}
        self._entries: dict[str, DemoEntry] = {}
        self.warnings: list[str] = []
        """Files in the demonstrations folder that could not be loaded (one line each)."""
        self.version = 0
        self.figures = FigureCache(on_ready=self._figures_ready)
        """The saved demonstrations' figures, computed once (:mod:`learch_app.episodes_table`)."""
        self._rescan()

    # scenarios

    def scenario_names(self) -> list[str]:
        return bundled_names()

    @locked
    def scenario(self, name: str) -> Scenario:
        """A bundled scenario, loaded once (demonstrations of it share the same object)."""
        if name not in self._scenarios:
            self._scenarios[name] = load_scenario(name)
        return self._scenarios[name]

    # demonstrations

    @locked
    def _rescan(self) -> None:
        """Load every demonstration file; files that do not load are listed in ``warnings``,
        and those over the limits are also set aside."""
        entries: dict[str, DemoEntry] = {}
        self.warnings = []
        lookup = self._lookup()
        files: dict[str, Scenario | None] = {}
        for path in demos_io.demonstration_files(self.demos_dir):
            if path.is_symlink():  # the app writes plain files: a link would read another file
                self.warnings.append(f"{path.name}: a symbolic link, not read (the data "
                                     "folder holds the app's own files only)")
                continue
            demo = self._load_saved(path, lookup, files)
            if demo is not None:
                entries[path.name] = DemoEntry(path.name, demo)
        self._entries = entries
        self.version += 1

    def _load_saved(self, path: Path, lookup: dict[str, Scenario],
                    files: dict[str, Scenario | None]) -> Demonstration | None:
        """One saved file, checked by :mod:`learch_app.intake` before it is replayed."""
        try:
            doc, ends_cleanly, scenarios = self._check_saved(path, lookup, files)
            return demos_io.from_document(doc, ends_cleanly, name=str(path), scenarios=scenarios,
                                          scenario_folders=(self.data_dir,))
        except UploadError as refusal:  # over a limit: out of the way of every later start
            aside = datadir.set_aside(path)
            where = f"set aside as {aside.name}" if aside is not None else "not loaded"
            self.warnings.append(f"{refusal} ({where})")
            logger.warning("%s (%s)", refusal, where)
        except UserError as error:
            self.warnings.append(str(error))
        except Exception as error:  # a loader bug must not keep the app from starting
            logger.exception("%s: not loaded", path)
            self.warnings.append(f"{path}: not loaded ({type(error).__name__})")
        return None

    def _check_saved(self, path: Path, lookup: dict[str, Scenario],
                     files: dict[str, Scenario | None]) -> tuple[Any, bool, dict[str, Scenario]]:
        """A saved file read once, its size and length refused (:class:`UploadError`) before
        the replay: ``(value, ends cleanly, the scenarios to load it with)``."""
        raw = read_limited(path, demos_io.DemonstrationError, max_bytes=MAX_UPLOAD_BYTES + 1)
        if len(raw) > MAX_UPLOAD_BYTES:  # over the limit: set aside, out of every later start's way
            raise UploadError(f"{path}: file too large (more than {MAX_UPLOAD_BYTES} bytes)")
        doc, ends_cleanly = demos_io.read_document(raw, str(path))
        name = doc.get("scenario") if isinstance(doc, dict) else None
        if not isinstance(name, str):
            return doc, ends_cleanly, lookup  # the loader says what is wrong
        scenario = lookup.get(name)
        allowed = intake.allowed_scenario_path(doc.get("scenario_path"), self.data_dir)
        if scenario is None and allowed is not None:
            scenario = self._scenario_file(allowed, files)
            if scenario is not None:
                lookup = {**lookup, name: scenario}
        if scenario is not None:
            intake.check_length(doc, str(path), scenario)
        return doc, ends_cleanly, lookup

    @staticmethod
    def _scenario_file(path: Path, cache: dict[str, Scenario | None] | None = None):
        """The scenario file a demonstration names, once per path in ``cache`` (``None`` if it
        does not load: the demonstration loader then says why)."""
        cache = {} if cache is None else cache
        key = str(path)
        if key not in cache:
            try:
                cache[key] = load_scenario(path)
            except (UserError, OSError, ValueError):
                cache[key] = None
        return cache[key]

    @locked
    def _lookup(self) -> dict[str, Scenario]:
        """Every bundled scenario, loaded once, so that all worlds of one scenario share one
        object (world equality compares scenarios by identity)."""
        for name in bundled_names():
            self.scenario(name)
        return dict(self._scenarios)

    @locked
    def resume(self) -> None:
        """At start: give the trainer every saved demonstration, per scenario; it loads the
        saved models of those scenarios and trains on from them."""
        if self.trainer is None:
            return
        on_disk = {int(p.stem[len("learch-n"):]) for p in self.models_dir.glob("*/learch-n*.json")
                   if p.stem[len("learch-n"):].isdigit()}  # the .state.json files are not
        steps = set(self.trainer.steps()) | {n for n in on_disk if 1 <= n <= 5}
        if steps != set(self.trainer.steps()):  # models of every N on disk stay offered
            self.trainer.set_steps(steps)
        for name in sorted({e.scenario for e in self._entries.values()}):
            self.trainer.load_saved(name, {e.name: e.demo for e in self.entries(name)})

    @locked
    def entries(self, scenario: str | None = None) -> list[DemoEntry]:
        """Saved demonstrations, oldest first (of one scenario if given)."""
        entries = sorted(self._entries.values(), key=lambda e: (e.demo.created, e.name))
        return [e for e in entries if scenario is None or e.scenario == scenario]

    @locked
    def demonstrations(self, scenario: str) -> list[Demonstration]:
        return [e.demo for e in self.entries(scenario)]

    @locked
    def counts(self) -> dict[tuple[str, str], int]:
        """Number of saved demonstrations per ``(scenario, source kind)``."""
        counter = collections.Counter((e.scenario, e.source_kind) for e in self._entries.values())
        return dict(sorted(counter.items()))

    @locked
    def save(self, demo: Demonstration, goal: "Goal | None" = None) -> DemoEntry:
        """Save a demonstration (atomically, by :mod:`learch.demos.files`); it joins training.

        ``goal``: for a correction, what the corrected model should do (see the trainer).
        """
        path = demos_io.save_demonstration(demo, self.demos_dir)
        ticket = None
        if self.trainer is not None:
            ticket = self.trainer.add(demo.scenario.name, [(Path(path).name, demo)], goal=goal)
        entry = DemoEntry(Path(path).name, demo, ticket)
        self._entries[entry.name] = entry
        self.version += 1
        return entry

    @property
    def trash_dir(self) -> Path:
        return self.data_dir / TRASH

    @locked
    def delete(self, name: str) -> Path:
        """Move a saved demonstration to the trash folder (:meth:`restore` brings it back);
        the models go on without it (:meth:`learch_app.trainer.Trainer.forget`). Its path there."""
        entry = self._entry(name)
        target = self.trash_dir / entry.name
        number = 2
        while target.exists():
            target = self.trash_dir / f"{Path(entry.name).stem}-{number}{Path(entry.name).suffix}"
            number += 1
        try:
            self.trash_dir.mkdir(exist_ok=True)
            (self.demos_dir / entry.name).rename(target)
        except FileNotFoundError:
            target = None  # gone already: nothing to undo
        except OSError as error:
            raise AppError(f"{self.demos_dir / entry.name}: cannot be moved to the trash "
                           f"({error.strerror or error})") from None
        del self._entries[entry.name]
        self.version += 1
        if self.trainer is not None:
            self.trainer.forget(entry.scenario, entry.name)
        return target

    @locked
    def restore(self, trashed: Path, name: str) -> DemoEntry:
        """Undo a delete: the file in the trash goes back as ``name`` and joins training."""
        path = self.demos_dir / name
        if trashed is None or not Path(trashed).is_file():
            raise AppError(f"{name}: no longer in the trash folder")
        if path.exists():
            raise AppError(f"{path}: a file of that name is saved again; {trashed} stays in "
                           f"the trash")
        lookup = self._lookup()
        demo = self._load_saved(Path(trashed), lookup, {})
        if demo is None:
            raise AppError(f"{trashed}: does not load any more; left in the trash")
        try:
            Path(trashed).rename(path)
        except OSError as error:
            raise AppError(f"{trashed}: cannot be moved back ({error.strerror or error})") \
                from None
        ticket = None
        if self.trainer is not None:
            ticket = self.trainer.add(demo.scenario.name, [(name, demo)])
        entry = DemoEntry(name, demo, ticket)
        self._entries[name] = entry
        self.version += 1
        return entry

    @locked
    def duplicate_of(self, demo: Demonstration) -> DemoEntry | None:
        """A saved demonstration with the same record as ``demo`` (see the module
        docstring), or ``None``."""
        record = _record(demo)
        return next((e for e in self._entries.values()
                     if e.scenario == demo.scenario.name and _record(e.demo) == record), None)

    @locked
    def set_label(self, name: str, label: str | None) -> DemoEntry:
        """Store a person's label (``good``, ``bad``, ``review`` or ``None``) in the saved
        file itself (rewritten atomically under its name; training is not affected)."""
        if label is not None and label not in demos_io.LABELS:
            raise AppError(f"label: expected one of {', '.join(demos_io.LABELS)} or none, "
                           f"got {label!r}")
        entry = self._entry(name)
        if entry.demo.label == label:
            return entry
        demo = dataclasses.replace(entry.demo, label=label)
        path = self.demos_dir / entry.name
        try:
            write_atomic(path, demos_io.dumps(demo, "json" if path.suffix == ".json" else "yaml"))
        except OSError as error:
            raise AppError(f"{path}: cannot be written ({error.strerror or error})") from None
        entry = dataclasses.replace(entry, demo=demo)
        self._entries[name] = entry
        self.version += 1
        return entry

    @locked
    def trim(self, name: str, first: int, last: int) -> DemoEntry:
        """Save ticks ``first..last`` of a saved demonstration as a new one
        (:func:`learch.demos.record.trimmed`); the original stays saved (the page asks before
        it goes to the trash)."""
        entry = self._entry(name)
        try:
            demo = trimmed(entry.demo, int(first), int(last))
        except ValueError as error:
            raise AppError(f"{name}: trim {error}") from None
        return self.save(demo)

    @locked
    def read(self, name: str) -> bytes:
        """The bytes of a saved demonstration file, for download."""
        path = self.demos_dir / self._entry(name).name
        try:
            return path.read_bytes()
        except OSError as error:
            raise AppError(f"{path}: cannot be read ({error.strerror or error})") from None

    def _entry(self, name: str) -> DemoEntry:
        if name not in self._entries:
            raise AppError(f"no saved demonstration named {name!r}")
        return self._entries[name]

    def upload(self, filename: str, content: bytes) -> DemoEntry:
        """Check an uploaded file (:mod:`learch_app.intake`), validate it with the demonstration
        loader, then save it.

        A bad file raises :class:`UploadError` naming the file and the problem; nothing changes.
        """
        safe = Path(filename).name or "upload"
        if len(content) > MAX_UPLOAD_BYTES:
            raise UploadError(f"{safe}: file too large ({len(content)} bytes, at most "
                              f"{MAX_UPLOAD_BYTES})")
        if Path(safe).suffix.lower() not in demos_io.SUFFIXES:
            raise UploadError(f"{safe}: not a demonstration file (expected "
                              f"{', '.join(demos_io.SUFFIXES)})")
        lookup = self._lookup()  # checks and replay run outside the lock: other tabs go on
        doc, ends_cleanly = intake.read(content, safe)  # one reading for every check
        scenario = None
        if isinstance(doc, dict):
            intake.refuse_scenario_file(doc, safe)
            scenario = self._upload_scenario(doc, safe, lookup)
            if scenario is not None:
                intake.check_length(doc, safe, scenario)
        intake.check_size(len(content), safe, scenario)
        try:  # no scenario folders: the loader opens no recorded path (lookup holds the one allowed)
            demo = demos_io.from_document(doc, ends_cleanly, name=safe, scenarios=lookup)
        except UserError as error:
            raise UploadError(str(error)) from None
        with self._lock:  # no second copy can slip in between the check and the save
            same = self.duplicate_of(demo)
            if same is not None:
                raise UploadError(f"{safe}: already saved as {same.name} (same content); "
                                  f"not saved again, so it is not trained twice")
            try:
                return self.save(demo)
            except UserError as error:  # a read-only or full data folder: one line, nothing saved
                raise UploadError(str(error)) from None

    def _upload_scenario(self, doc: dict, where: str,
                         lookup: dict[str, Scenario]) -> Scenario | None:
        """The scenario an upload names: bundled, or a file in the data folder (then added to
        ``lookup``, so that the loader never opens the recorded path itself). Any other
        ``scenario_path`` is refused, with one message whatever it names."""
        name, recorded = doc.get("scenario"), doc.get("scenario_path")
        allowed = None
        if recorded is not None:
            allowed = intake.allowed_scenario_path(recorded, self.data_dir)
            if allowed is None:
                raise intake.path_refusal(where)
        if not isinstance(name, str):
            return None  # the loader refuses the field
        if name in lookup or allowed is None:
            return lookup.get(name)  # none: the loader says the scenario is unknown
        scenario = self._scenario_file(allowed)
        if scenario is None:
            raise UploadError(f"{where}: scenario_path: not a valid scenario file in the "
                              f"data folder")
        lookup[name] = scenario
        return scenario

    @locked
    def _figures_ready(self) -> None:
        """New disagreements measured: the pages redraw their tables."""
        self.version += 1

    def episode_rows(self) -> list[Row]:
        """One row of figures per saved demonstration (oldest first), with its disagreement
        with the current N=:data:`DISAGREEMENT_N` model and the outlier flags."""
        entries = [(e.name, e.demo) for e in self.entries()]
        return self.figures.rows(entries, lambda scenario: self.policy(
            scenario, learch_key(DISAGREEMENT_N)))

    # policies

    def policy_keys(self) -> list[PolicyKey]:
        """The policies the page offers: for each trained N LEARCH as trained and under the
        shield, the adaptive policy (two N or more), the baseline, the expert
        (:func:`learch_app.policies.learned_keys`)."""
        steps = self.trainer.steps() if self.trainer is not None else ()
        return learned_keys(steps) + [PolicyKey(PolicyKind.BASELINE),
                                      PolicyKey(PolicyKind.DEMONSTRATOR)]

    def policy(self, scenario: str, key: PolicyKey):
        """A policy to drive with (built from snapshots: training goes on meanwhile), or
        ``None`` if a model it needs has not been trained yet."""
        if key.kind is PolicyKind.DEMONSTRATOR:
            from learch.expert.demonstrator import Demonstrator

            return Demonstrator()
        if self.trainer is None:
            return None
        if key.kind is PolicyKind.BASELINE:
            return self.trainer.baseline(scenario)
        return learned_policy(key, lambda n: self.trainer.snapshot(scenario, n))
