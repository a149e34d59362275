"""What the scene shows of each activity (docs/design.md §6): the episodes' frozen views as
:class:`~learch.render.movie.Track` pictures at the tick shown, with the cell size that fills
the browser's canvas, as layers (:func:`render_marks`, :mod:`learch.render.marks`) that the
scene updates piece by piece (an export draws the same tracks whole, with
:func:`learch.render.movie.track_image`). No viser here: :mod:`learch_app.scene` puts the layers in the
3-D scene.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import TYPE_CHECKING, Sequence

import numpy as np

from learch_app import text
from learch_app.episodes.correct import CorrectPhase
from learch_app.episodes.demonstrate import DemoPhase
from learch.render.image import MIN_WIDTH, layout_for
from learch.render.marks import Marks, with_help_mark, world_marks
from learch.render.movie import Track

if TYPE_CHECKING:  # pragma: no cover
    from learch_app.episodes.compare import CompareView
    from learch_app.episodes.correct import CorrectView
    from learch_app.episodes.demonstrate import DemonstrateView
    from learch.core.scenario import Scenario

GAP = 16
"""Pixels between two worlds shown side by side."""
MARGIN = 12
"""Pixels kept free around the pictures, inside the canvas."""
MIN_CELL, MAX_CELL = 8, 96


@dataclasses.dataclass(frozen=True)
class Picture:
    """One activity's worlds at the tick shown, side by side."""

    tracks: tuple[Track, ...]
    index: int
    """The index of the world shown in each track (a track that ended stays on its last)."""
    asking: tuple[int, ...] = ()
    """The tracks whose robot asks for help at the tick shown (ringed: a help marker)."""

    @property
    def scenario(self) -> "Scenario":
        return self.tracks[0].worlds[0].scenario


def demonstrate_picture(view: "DemonstrateView") -> Picture:
    if view.watching is not None:
        w = view.watching
        return Picture((Track(f"Watching {w.source}", w.worlds, (), "saved"),), w.shown_index)
    note = "episode over" if view.phase is DemoPhase.ENDED else "recording"
    return Picture((Track("Demonstrate", view.worlds, (), note),), len(view.worlds) - 1)


def compare_tracks(view: "CompareView") -> tuple[Track, ...]:
    """Both sides, every tick played, with their plans (what an export writes)."""
    return tuple(Track(side.key.label, side.worlds, side.plans, text.side_note(side))
                 for side in view.sides)


def compare_picture(view: "CompareView") -> Picture:
    index = view.shown_index
    tracks = tuple(Track(side.key.label, side.worlds, side.plans,
                         text.side_note(side.at(index))) for side in view.sides)
    return Picture(tracks, index)


def correct_picture(view: "CorrectView") -> Picture:
    index = view.shown_index
    plans = tuple(view.plan if k == index else None for k in range(index + 1))
    note = view.phase.value
    if view.phase is CorrectPhase.DRIVING and view.cursor is not None:
        note = "stepped back"
    asking = view.asking is not None and index == len(view.worlds) - 1
    if asking:
        note = f"asks for help: {view.asking.reason}"
    return Picture((Track(f"Correct {view.key.label}", view.worlds, plans, note),), index,
                   asking=(0,) if asking else ())


def train_picture(scenario: "Scenario", models: Sequence[tuple[str, object]]) -> Picture:
    """What each trained model plans at the scenario's start (Train: N=1 next to N=5)."""
    from learch_app.episodes.common import plan_of
    from learch.core.world import initial_world

    world = initial_world(scenario)
    return Picture(tuple(Track(label, (world,), (plan_of(policy, world),), "plan at the start")
                         for label, policy in models), 0)


def fit_cell(scenario: "Scenario", count: int, width: int, height: int,
             stacked: bool = False) -> int:
    """The largest cell size at which ``count`` pictures of ``scenario`` fit side by side (one
    above the other if ``stacked``) in a ``width`` x ``height`` canvas (at least
    :data:`MIN_CELL`)."""
    return _fit_cell(scenario.width, scenario.height, count, width, height, stacked)


@functools.lru_cache(maxsize=256)
def _fit_cell(map_width: int, map_height: int, count: int, width: int, height: int,
              stacked: bool) -> int:
    """:func:`fit_cell` by the map's size (cached: each redraw asks again, and laying out the
    header of each cell size tried measures text)."""
    width, height = width - 2 * MARGIN, height - 2 * MARGIN
    for cell in range(MAX_CELL, MIN_CELL, -1):
        layout = layout_for(map_width, map_height, cell)
        across, down = (1, count) if stacked else (count, 1)
        if across * layout.image_width + GAP * (across - 1) <= width and \
                down * layout.image_height + GAP * (down - 1) <= height:
            return cell
    return MIN_CELL


def arrange(scenario: "Scenario", count: int, width: int, height: int) -> tuple[int, bool]:
    """``(cell, stacked)``: side by side, unless one above the other makes cells at least a
    fifth bigger (two wide worlds in a narrow window)."""
    across = fit_cell(scenario, count, width, height)
    if count < 2:
        return across, False
    down = fit_cell(scenario, count, width, height, stacked=True)
    return (down, True) if down >= 1.2 * across else (across, False)


def render_marks(picture: Picture, cell: int, show_plan: bool = True) -> list[Marks]:
    """The layers of the tracks at the tick shown, one :class:`Marks` per track (ringed where
    the robot asks for help)."""
    marks = [track_marks(t, picture.index, cell=cell, show_plan=show_plan)
             for t in picture.tracks]
    for k in picture.asking:
        track = picture.tracks[k]
        world = track.worlds[min(picture.index, len(track.worlds) - 1)]
        marks[k] = with_help_mark(marks[k], world, cell=cell, min_width=MIN_WIDTH)
    return marks


def track_marks(track: Track, tick: int, *, cell: int, show_plan: bool = True) -> Marks:
    """:func:`learch.render.movie.track_image` as layers."""
    k = min(max(tick, 0), len(track.worlds) - 1)
    plan = track.plans[k] if show_plan and k < len(track.plans) else None
    return world_marks(track.worlds[k], title=track.label, path=track.worlds[:k], plan=plan,
                       cell=cell, note=track.note, min_width=MIN_WIDTH)


def sizes(images: Sequence[np.ndarray]) -> tuple[tuple[int, int], ...]:
    return tuple((int(i.shape[1]), int(i.shape[0])) for i in images)
