"""Replays as pictures and movies (docs/design.md §6, Compare): the frames of policies driving side by
side, one frame per tick played, written as an animated GIF or an MP4 video.

A :class:`Track` is one side: its label, its worlds from tick 0 and, optionally, the plan its
policy chose at each of them. Frame ``k`` shows every side at tick ``k`` (a side that ended
earlier stays on its last world), so a replay of ``T`` ticks has ``T + 1`` frames: the start,
then one per tick played. GIFs are written with Pillow through ``imageio``, MP4 through
``imageio-ffmpeg`` (its bundled ffmpeg binary, H.264, ``yuv420p``); both are imported only
here and only when a movie is made.
"""

from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path
from typing import Sequence

import numpy as np

from learch.core.errors import UserError
from learch.core.world import World
from learch.render.image import render_world, side_by_side
from learch.render.overlays import PlanOverlay

FORMATS = (".gif", ".mp4")
DEFAULT_FPS = 8.0


@dataclasses.dataclass(frozen=True)
class Track:
    """One side of a replay."""

    label: str
    worlds: tuple[World, ...]
    """Tick 0 first."""
    plans: tuple[PlanOverlay | None, ...] = ()
    """``plans[k]``: the plan chosen at ``worlds[k]`` (empty: draw no plan)."""
    note: str = ""
    """Shown in the header at every tick (e.g. ``no model yet``)."""

    def __post_init__(self) -> None:
        if not self.worlds:
            raise ValueError(f"track {self.label!r} has no world")
        if len(self.plans) > len(self.worlds):
            raise ValueError(f"track {self.label!r}: {len(self.plans)} plans for "
                             f"{len(self.worlds)} worlds")


def track_image(track: Track, tick: int, *, cell: int | None = None, show_plan: bool = True,
                min_width: int = 300) -> np.ndarray:
    """One side at ``tick`` (its last world once it has ended): trail, and plan if asked."""
    k = min(max(tick, 0), len(track.worlds) - 1)
    plan = track.plans[k] if show_plan and k < len(track.plans) else None
    return render_world(track.worlds[k], title=track.label, path=track.worlds[:k], plan=plan,
                        cell=cell, note=track.note, min_width=min_width)


def frame_count(tracks: Sequence[Track]) -> int:
    """Frames of a replay: tick 0 and one per tick played by the longest side."""
    return max(len(t.worlds) for t in tracks)


def replay_frames(tracks: Sequence[Track], *, cell: int | None = None,
                  show_plan: bool = True) -> list[np.ndarray]:
    """Every frame of the replay, the sides side by side."""
    return [side_by_side([track_image(t, k, cell=cell, show_plan=show_plan) for t in tracks])
            for k in range(frame_count(tracks))]


def _even(frame: np.ndarray) -> np.ndarray:
    """Pad to even width and height with white (H.264 in yuv420p needs both even)."""
    h, w = frame.shape[:2]
    return np.pad(frame, ((0, h % 2), (0, w % 2), (0, 0)), constant_values=255)


def encode_movie(frames: Sequence[np.ndarray], suffix: str, fps: float = DEFAULT_FPS) -> bytes:
    """The frames as a looping GIF (``.gif``) or an H.264 MP4 (``.mp4``), as bytes."""
    suffix = suffix.lower()
    if suffix not in FORMATS:
        raise UserError(f"expected a movie file ending in {' or '.join(FORMATS)}, got {suffix!r}")
    if not frames:
        raise ValueError("a movie needs at least one frame")
    try:
        import imageio.v3 as iio
    except ImportError:
        raise UserError("writing a movie needs the imageio package (pip install imageio "
                        "imageio-ffmpeg)") from None
    if suffix == ".gif":
        return iio.imwrite("<bytes>", list(frames), extension=".gif",
                           duration=round(1000 / fps), loop=0)
    try:
        import imageio_ffmpeg  # noqa: F401  (the plugin's ffmpeg binary)
    except ImportError:
        raise UserError("writing an MP4 needs the imageio-ffmpeg package "
                        "(pip install imageio-ffmpeg)") from None
    with tempfile.TemporaryDirectory(prefix="learch-movie-") as folder:
        path = Path(folder) / "movie.mp4"
        iio.imwrite(path, [_even(f) for f in frames], fps=fps, codec="libx264",
                    pixelformat="yuv420p", macro_block_size=2)
        return path.read_bytes()
