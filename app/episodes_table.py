"""The saved demonstrations as data (docs/design.md §6): one row of figures per episode, the
table sorted by any column, outliers flagged by an interquartile rule. No viser here: the
Saved demonstrations panel (:mod:`learch_app.tabs.saved`) shows :func:`table_markdown`.

The figures are the evaluation's (docs/design.md §5, :mod:`learch.evaluation.episodes`) over the
demonstration's own replay: ``length`` its ticks, ``outcome`` as its file says it
(``success``, ``failure`` at the horizon, ``unfinished``), ``collisions`` and the
``avoidable`` ones, ``stalls`` every tick without progress before the last waypoint
(:func:`learch.evaluation.episodes.stall_ticks`), ``turns`` its direction changes, and
``disagree``: the share of its demonstrated ticks where the current model's command differs
from the demonstration's (one minus :func:`learch.evaluation.episodes.first_command_agreement`;
``None`` while the model is not trained).

Outliers (:func:`outliers`): among the demonstrations of one scenario, a ``length`` or
``stalls`` value beyond ``[Q1 - 1.5 IQR, Q3 + 1.5 IQR]`` (quartiles by linear interpolation),
only once a scenario has :data:`MIN_FOR_OUTLIERS` demonstrations. With every ``stalls`` equal
to 0 (an IQR of 0), any stall at all stands out: that is the rule, kept as it is.
"""

from __future__ import annotations

import dataclasses
import html
import math
import re
import logging
import threading
import time
from typing import Callable, Iterable, Sequence

import numpy as np

from learch.demos.checks import episode_outcome
from learch.demos.record import Demonstration
from learch.evaluation.episodes import episode_of, first_command_agreement, stall_ticks

logger = logging.getLogger(__name__)

MIN_FOR_OUTLIERS = 4
"""Demonstrations of one scenario before the interquartile rule flags any."""
IQR_FACTOR = 1.5
OUTLIER_FIELDS = ("length", "stalls")
"""The columns the interquartile rule looks at."""
NO_VALUE = "—"
PENDING = "measuring…"


@dataclasses.dataclass(frozen=True)
class Column:
    field: str
    title: str


COLUMNS: tuple[Column, ...] = (
    Column("name", "file"), Column("scenario", "scenario"), Column("source", "source"),
    Column("start", "start"), Column("length", "length"), Column("outcome", "outcome"),
    Column("collisions", "collisions"), Column("avoidable", "avoidable"),
    Column("stalls", "stall ticks"), Column("turns", "direction changes"),
    Column("disagree", "disagreement"), Column("label", "label"), Column("flags", "outlier"),
)
"""The table's columns, in order; each is also a sort key (:func:`sort_rows`)."""
SORT_KEYS = tuple(c.field for c in COLUMNS)


@dataclasses.dataclass(frozen=True)
class Row:
    """One saved demonstration's figures."""

    name: str
    scenario: str
    source: str
    start: tuple[int, int]
    length: int
    outcome: str
    collisions: int
    avoidable: int
    stalls: int
    turns: int
    demonstrated: tuple[int, int]
    """The ticks ``instances_from..end`` that train (a trimmed or corrected file starts late)."""
    label: str | None = None
    disagree: float | None = None
    flags: tuple[str, ...] = ()
    """The :data:`OUTLIER_FIELDS` where this row is an outlier (:func:`outliers`)."""
    pending: bool = False
    """The disagreement is being measured (against a new model, or for the first time)."""


def row_of(name: str, demo: Demonstration) -> Row:
    """The figures of one demonstration (no disagreement, no flags yet)."""
    worlds = demo.worlds()
    episode = episode_of(worlds)
    end = len(demo.commands) if demo.handback is None else demo.handback
    return Row(name=name, scenario=demo.scenario.name, source=demo.source,
               start=(int(demo.start[0]), int(demo.start[1])), length=len(demo.commands),
               outcome=episode_outcome(worlds[-1]), collisions=episode.collisions,
               avoidable=episode.avoidable_collisions, stalls=stall_ticks(worlds),
               turns=episode.direction_changes, demonstrated=(demo.instances_from, end),
               label=demo.label)


def disagreement(policy, demo: Demonstration) -> float | None:
    """The share of the demonstrated ticks where ``policy`` commands otherwise (``None``
    without a policy or without a tick to compare)."""
    if policy is None:
        return None
    agreement = first_command_agreement(policy, [demo])
    return None if agreement.total == 0 else 1.0 - agreement.rate


def fences(values: Sequence[float]) -> tuple[float, float]:
    """``(Q1 - 1.5 IQR, Q3 + 1.5 IQR)`` of ``values``."""
    q1, q3 = np.percentile(np.asarray(values, dtype=float), [25, 75])
    spread = IQR_FACTOR * (q3 - q1)
    return float(q1 - spread), float(q3 + spread)


def outliers(rows: Sequence[Row]) -> list[Row]:
    """``rows`` with their ``flags`` set, per scenario (module docstring)."""
    flags: dict[str, list[str]] = {row.name: [] for row in rows}
    by_scenario: dict[str, list[Row]] = {}
    for row in rows:
        by_scenario.setdefault(row.scenario, []).append(row)
    for group in by_scenario.values():
        if len(group) < MIN_FOR_OUTLIERS:
            continue
        for field in OUTLIER_FIELDS:
            low, high = fences([getattr(row, field) for row in group])
            for row in group:
                if not low <= getattr(row, field) <= high:
                    flags[row.name].append(field)
    return [dataclasses.replace(row, flags=tuple(flags[row.name])) for row in rows]


def sort_rows(rows: Iterable[Row], key: str, descending: bool = False) -> list[Row]:
    """``rows`` by the column ``key`` (one of :data:`SORT_KEYS`), ties by file name; rows
    without a value (no disagreement, no label, no flag) go last either way."""
    if key not in SORT_KEYS:
        raise ValueError(f"unknown sort key {key!r} (one of {', '.join(SORT_KEYS)})")
    rows = sorted(rows, key=lambda r: r.name)
    present = [r for r in rows if _value(r, key) is not None]
    missing = [r for r in rows if _value(r, key) is None]
    present.sort(key=lambda r: _value(r, key), reverse=descending)
    return present + missing


def _value(row: Row, key: str):
    value = getattr(row, key)
    if key == "flags":
        return len(value) or None
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def cell(row: Row, field: str) -> str:
    """The text of one cell."""
    value = getattr(row, field)
    if field == "start":
        return f"({value[0]}, {value[1]})"
    if field == "length" and row.demonstrated != (0, row.length):
        return f"{value} (trains {row.demonstrated[0]}..{row.demonstrated[1]})"
    if field == "disagree":
        shown = NO_VALUE if value is None else f"{100 * value:.0f}%"
        return (PENDING if value is None else f"{shown} …") if row.pending else shown
    if field == "flags":
        return ", ".join(value)
    if field == "label":
        return value or ""
    return str(value)


def short_name(name: str) -> str:
    """The file column: the content digest at the end of a saved file's name
    (:func:`learch.demos.files.demonstration_filename`), or the whole name."""
    found = re.search(r"-([0-9a-f]{8}(?:-\d+)?)\.[A-Za-z]+$", name)
    return found.group(1) if found else name


def table_rows(rows: Sequence[Row]) -> list[list[str]]:
    """The cells of ``rows``, every column of :data:`COLUMNS` (the file by its digest)."""
    return [[short_name(row.name) if c.field == "name" else cell(row, c.field)
             for c in COLUMNS] for row in rows]


TABLE_STYLE = ("font-size:11px;border-collapse:collapse;white-space:nowrap")
CELL_STYLE = "padding:1px 4px;border-bottom:1px solid #ddd;text-align:left"
FLAGGED_STYLE = "background:#fde2e1"


def table_html(rows: Sequence[Row], sort_key: str | None = None, descending: bool = False) -> str:
    """The table as HTML (every value escaped), scrolling sideways in a narrow panel;
    outlier rows shaded, the sort column's title marked with an arrow."""
    if not rows:
        return "<p>No saved demonstrations yet.</p>"
    arrow = " ▼" if descending else " ▲"
    head = "".join(f'<th style="{CELL_STYLE}">{html.escape(c.title)}'
                   f'{arrow if c.field == sort_key else ""}</th>' for c in COLUMNS)
    body = []
    for row, cells in zip(rows, table_rows(rows)):
        shade = f' style="{FLAGGED_STYLE}"' if row.flags else ""
        tds = "".join(f'<td style="{CELL_STYLE}">{html.escape(c)}</td>'
                      for c in cells)
        body.append(f"<tr{shade} title=\"{html.escape(row.name)}\">{tds}</tr>")
    note = ('<div style="font-size:10px;color:#777">Scroll sideways for every column; '
            'shaded rows are outliers (length or stall ticks).</div>')
    return (f'{note}<div style="overflow-x:auto;max-height:320px;overflow-y:auto">'
            f'<table style="{TABLE_STYLE}"><thead><tr>{head}</tr></thead>'
            f'<tbody>{"".join(body)}</tbody></table></div>')


REFRESH_SECONDS = 30.0
"""While a model trains, each file's disagreement is measured again at most this often."""


class FigureCache:
    """Rows computed once per saved demonstration, disagreements once per (demonstration,
    model), shared by every tab and thread-safe. The replay is quick and done at once; the
    model's search over every tick is not, so disagreements are measured on a thread of
    their own (:meth:`rows` never waits for one): a file not measured yet shows as pending,
    one measured against an older model keeps its figure until measured again (at most once
    per :data:`REFRESH_SECONDS`), and the thread rests as long as each file took, so that it
    takes at most half of a core from the pages and the trainer. ``on_ready`` is called after each round of measurements
    (the store then counts a change, and every tab redraws its table)."""

    def __init__(self, on_ready: Callable[[], None] | None = None,
                 refresh_seconds: float = REFRESH_SECONDS):
        self.on_ready = on_ready
        self.refresh_seconds = refresh_seconds
        self._lock = threading.Condition()
        self._rows: dict[tuple[str, int], tuple[Demonstration, Row]] = {}
        self._disagree: dict[tuple[str, int], tuple[Demonstration, object, float | None]] = {}
        self._jobs: dict[tuple[str, int], tuple[Demonstration, object, bool]] = {}
        """What to measure: ``key -> (demonstration, policy, never measured)``."""
        self._last_refresh = -math.inf
        self._busy = False
        self._stopped = False
        self._thread: threading.Thread | None = None

    def rows(self, entries: Iterable[tuple[str, Demonstration]],
             policy_of: Callable[[str], object]) -> list[Row]:
        """Rows of ``(name, demonstration)`` pairs with each one's disagreement with
        ``policy_of(scenario)`` (the current model, or ``None``) as far as measured, and the
        outlier flags."""
        rows, policies = [], {}
        entries = list(entries)
        self._keep({(name, id(demo)) for name, demo in entries})
        for name, demo in entries:
            scenario = demo.scenario.name
            if scenario not in policies:
                policies[scenario] = policy_of(scenario)
            value, pending = self._disagreement(name, demo, policies[scenario])
            rows.append(dataclasses.replace(self._row(name, demo), disagree=value,
                                            pending=pending))
        return outliers(rows)

    def wait(self, timeout: float = 60.0) -> bool:
        """Until no measurement is due now (tests); whether that happened in time."""
        deadline = time.monotonic() + timeout
        with self._lock:
            while self._busy or any(fresh for _, _, fresh in self._jobs.values()):
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._lock.wait(min(left, 0.1))
        return True

    def stop(self) -> None:
        with self._lock:
            self._stopped = True
            self._lock.notify_all()

    def _keep(self, keys: set) -> None:
        """Forget the demonstrations no longer saved."""
        with self._lock:
            for held in (self._rows, self._disagree, self._jobs):
                for key in [k for k in held if k not in keys]:
                    del held[key]

    def _row(self, name: str, demo: Demonstration) -> Row:
        key = (name, id(demo))
        with self._lock:
            held = self._rows.get(key)
        if held is not None and held[0] is demo:
            return held[1]
        row = row_of(name, demo)
        with self._lock:
            self._rows[key] = (demo, row)
        return row

    def _disagreement(self, name: str, demo: Demonstration, policy) -> tuple[float | None, bool]:
        """``(the figure as last measured, whether a measurement is due)``."""
        if policy is None:
            return None, False
        key = (name, id(demo))
        with self._lock:
            held = self._disagree.get(key)
            if held is not None and held[0] is demo:
                if _same_policy(held[1], policy):
                    return held[2], False
                self._queue(key, demo, policy, fresh=False)
                return held[2], True
            self._queue(key, demo, policy, fresh=True)
            return None, True

    def _queue(self, key, demo, policy, fresh: bool) -> None:
        self._jobs[key] = (demo, policy, fresh)
        if self._thread is None:
            self._thread = threading.Thread(target=self._work, daemon=True,
                                            name="learch-episode-figures")
            self._thread.start()
        self._lock.notify_all()

    def _due(self) -> list:
        """The jobs to run now (called with the lock held): the files never measured at
        once, the others once the refresh time has passed."""
        refresh = time.monotonic() - self._last_refresh >= self.refresh_seconds
        due = [(k, j) for k, j in self._jobs.items() if j[2] or refresh]
        if any(not j[2] for _, j in due):
            self._last_refresh = time.monotonic()
        for key, _ in due:
            del self._jobs[key]
        return due

    def _work(self) -> None:
        while True:
            with self._lock:
                due = self._due()
                while not due and not self._stopped:
                    self._lock.wait(1.0)
                    due = self._due()
                if self._stopped:
                    return
                self._busy = True
            try:
                for key, (demo, policy, _) in due:
                    began = time.monotonic()
                    value = _measured(policy, demo)
                    with self._lock:
                        self._disagree[key] = (demo, policy, value)
                    time.sleep(min(time.monotonic() - began, 1.0))  # at most half the time
                if self.on_ready is not None:
                    self.on_ready()
            finally:
                with self._lock:
                    self._busy = False
                    self._lock.notify_all()


def _measured(policy, demo: Demonstration) -> float | None:
    try:
        return disagreement(policy, demo)
    except Exception:  # a model that cannot act on a file must not stop the others
        logger.exception("disagreement of a saved demonstration not measured")
        return None


def _same_policy(a, b) -> bool:
    if a is None or b is None:
        return a is b
    return a is b or a == b
