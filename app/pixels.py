"""The scene's small pictures as points (docs/design.md §6): each pixel a picture draws as one
square point (:func:`pixel_cloud`), a solid square as one point as wide (:func:`solid_square`),
an opaque picture as its plain band and the pixels that differ (:func:`band_of`), in picture
pixels about the picture's centre, ``+y`` up. :mod:`learch_app.scene` puts them in viser's
scene; no viser here.
"""

from __future__ import annotations

import collections
import threading

import numpy as np

from learch_app.frames import Still
from learch.render.marks import Sprite


def band_of(sprite: Sprite) -> tuple[Still, tuple[int, int, int]] | None:
    """The plain band under an opaque (RGB) sprite shown as a cloud (the header): a picture of
    the colour of its top-left pixel, keyed by colour and size only, so it is sent once; or
    ``None`` for a sprite with transparency (its cloud is its visible pixels only)."""
    pixels = sprite.pixels()
    if pixels.shape[2] != 3:
        return None
    colour = tuple(int(c) for c in pixels[0, 0])
    height, width = pixels.shape[:2]
    band = Still(("band", colour, width, height), sprite.box, sprite.layer,
                paint=lambda: np.full((height, width, 3), colour, dtype=np.uint8))
    return band, colour


UNDER = (246, 246, 242)
"""What a cloud's partly transparent pixels (antialiased text) are blended over: a free
cell's colour (:data:`learch.render.image.FREE`)."""
_clouds: "collections.OrderedDict[tuple, tuple[np.ndarray, np.ndarray]]" = \
    collections.OrderedDict()
_clouds_lock = threading.Lock()
CLOUD_CACHE = 512
"""Pixel clouds kept by sprite key (every view and thread shares them: read-only)."""


def pixel_cloud(sprite: Sprite) -> tuple[np.ndarray, np.ndarray]:
    """``(points, colours)``: one point per pixel drawn of ``sprite``, in pixels about the
    centre of its box, ``+y`` up, unturned (``z`` 0; :func:`turned` turns them). An opaque sprite's
    points are the pixels that differ from its band (:func:`band_of`); a transparent one's
    the pixels not fully transparent, partly transparent ones blended over :data:`UNDER`
    (as the browser blends the picture)."""
    with _clouds_lock:
        found = _clouds.get(sprite.key)
        if found is not None:
            _clouds.move_to_end(sprite.key)
            return found
    pixels = sprite.pixels()
    height, width = pixels.shape[:2]
    if pixels.shape[2] == 3:
        keep = np.any(pixels != pixels[0, 0], axis=2)
        colours = pixels[keep]
    else:
        alpha = pixels[..., 3]
        keep = alpha > 0
        a = alpha[keep].astype(np.float32)[:, None] / 255.0
        colours = np.rint(pixels[keep][:, :3] * a + np.array(UNDER, np.float32) * (1 - a))
    rows, cols = np.nonzero(keep)
    points = np.zeros((len(rows), 3), dtype=np.float32)
    points[:, 0] = cols + 0.5 - width / 2
    points[:, 1] = height / 2 - rows - 0.5
    found = (points, colours.astype(np.uint8))
    for array in found:
        array.setflags(write=False)
    with _clouds_lock:
        _clouds[sprite.key] = found
        while len(_clouds) > CLOUD_CACHE:
            _clouds.popitem(last=False)
    return found


def solid_square(sprite: Sprite) -> tuple[int, tuple[float, float]] | None:
    """``(side, centre)`` when all ``sprite`` draws is one square of one colour, fully opaque
    (a waypoint, an agent that stays): it is then one square point ``side`` pixels wide at
    ``centre`` (pixels about the box's centre, ``+y`` up, as :func:`pixel_cloud`), not ``side``
    squared points. Software rendering slows with every point drawn each frame."""
    points, colours = pixel_cloud(sprite)
    pixels = sprite.pixels()
    if pixels.shape[2] != 4 or not len(points) or np.any(colours != colours[0]):
        return None
    alpha = pixels[..., 3]
    rows, cols = np.nonzero(alpha)
    side = int(rows.max() - rows.min() + 1)
    if side != cols.max() - cols.min() + 1 or side * side != len(rows) or \
            np.any(alpha[rows, cols] != 255):
        return None
    return side, (float(points[:, 0].mean()), float(points[:, 1].mean()))


def turned(points: np.ndarray, turns: int) -> np.ndarray:
    """``points`` (``x``, ``y`` about a centre) turned ``turns`` quarter turns
    counter-clockwise on screen (exactly: pixel centres stay on pixel centres)."""
    x, y = points[:, 0], points[:, 1]
    out = points.copy()
    turns %= 4
    if turns == 1:
        out[:, 0], out[:, 1] = -y, x
    elif turns == 2:
        out[:, 0], out[:, 1] = -x, -y
    elif turns == 3:
        out[:, 0], out[:, 1] = y, -x
    return out
