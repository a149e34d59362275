"""The worlds in the browser tab's 3-D scene, seen from above (DESIGN §6).

Each browser tab has its own episodes, so each has its own scene nodes (``client.scene``):
one flat image per world (the Pillow pictures of :mod:`learch.render`, sent as PNG so cells
stay crisp), side by side in the plane ``z = 0``. viser has no orthographic camera: the
camera looks down from far along ``+z`` with a narrow field of view, ``+y`` up, at the
distance where one image pixel is one canvas pixel. The pictures are drawn at the cell size
that fills the canvas (:func:`app.frames.fit_cell`), so they are as big and as sharp as the
browser window allows; the camera is fitted again when the canvas or the pictures change
size, and on :meth:`WorldScene.fit` (the page's *Fit view* button), but not on every redraw,
so a person who zooms or pans keeps the view.
"""

from __future__ import annotations

import logging
import math
import threading
from typing import Sequence

import numpy as np
import viser

from app.frames import GAP, sizes

logger = logging.getLogger(__name__)

PIXELS_PER_UNIT = 100.0
FOV = math.radians(8.0)
"""A narrow vertical field of view: from this far away the scene looks nearly flat."""
DEFAULT_CANVAS = (880, 800)
"""Canvas size assumed until the browser reports its own (a 1280x800 window)."""
ROOT = "/learch-worlds"


class WorldScene:
    """The worlds shown in one client's scene."""

    def __init__(self, client: viser.ClientHandle):
        self.client = client
        self._lock = threading.Lock()
        self._nodes: list = []
        self._sizes: tuple[tuple[int, int], ...] = ()
        self._stacked = False
        self._fitted: tuple | None = None
        self._canvas: tuple[int, int] | None = None
        self.on_resize = None
        """Called (no arguments) when the browser reports a new canvas size."""
        self.shown = 0
        """Pictures sent so far (benchmarks wait on it)."""
        client.camera.on_update(self._camera_moved)

    # ------------------------------------------------------------------ canvas

    def canvas(self) -> tuple[int, int]:
        """The canvas size in pixels, as the browser last reported it."""
        return self._canvas or DEFAULT_CANVAS

    def _camera_moved(self, camera) -> None:
        try:
            size = (int(camera.image_width), int(camera.image_height))
        except (AssertionError, AttributeError):  # not reported yet
            return
        if size[0] <= 0 or size[1] <= 0 or size == self._canvas:
            return
        self._canvas = size
        if self.on_resize is not None:
            self.on_resize()

    # ------------------------------------------------------------------ pictures

    def show(self, images: Sequence[np.ndarray], stacked: bool = False) -> None:
        """Show these pictures side by side (top-aligned; or one above the other, centred),
        replacing the ones shown."""
        with self._lock:
            new_sizes = sizes(images)
            if (new_sizes, stacked) != (self._sizes, self._stacked):
                self._rebuild(images, new_sizes, stacked)
            else:
                for node, image in zip(self._nodes, images):
                    node.image = image
            if self._fitted != (self._sizes, self.canvas()):
                self._fit()
            self.shown += 1

    def _rebuild(self, images: Sequence[np.ndarray], new_sizes, stacked: bool) -> None:
        for node in self._nodes:
            node.remove()
        self._nodes = []
        for i, (image, centre) in enumerate(zip(images, self._centres(new_sizes, stacked))):
            w, h = new_sizes[i]
            self._nodes.append(self.client.scene.add_image(
                f"{ROOT}/{i}", image, render_width=w / PIXELS_PER_UNIT,
                render_height=h / PIXELS_PER_UNIT, format="png", wxyz=(0.0, 1.0, 0.0, 0.0),
                position=(centre[0] / PIXELS_PER_UNIT, centre[1] / PIXELS_PER_UNIT, 0.0),
                cast_shadow=False, receive_shadow=False))
        self._sizes, self._stacked = new_sizes, stacked

    def _centres(self, new_sizes, stacked: bool) -> list[tuple[float, float]]:
        """Pixel centres (``+y`` up) of pictures laid out around the origin."""
        if stacked:
            total_w = max(w for w, _ in new_sizes)
            total_h = sum(h for _, h in new_sizes) + GAP * (len(new_sizes) - 1)
        else:
            total_w = sum(w for w, _ in new_sizes) + GAP * (len(new_sizes) - 1)
            total_h = max(h for _, h in new_sizes)
        canvas_w, canvas_h = self.canvas()
        # half a pixel off when the parities differ, so image pixels land on canvas pixels
        dx, dy = ((canvas_w - total_w) % 2) / 2, ((canvas_h - total_h) % 2) / 2
        x, y = -total_w / 2 + dx, total_h / 2 - dy
        centres = []
        for w, h in new_sizes:
            if stacked:
                centres.append((x + total_w / 2, y - h / 2))
                y -= h + GAP
            else:
                centres.append((x + w / 2, total_h / 2 - dy - h / 2))
                x += w + GAP
        return centres

    def fit(self) -> None:
        """Look straight down at the pictures, one image pixel per canvas pixel."""
        with self._lock:
            self._fit()

    def _fit(self) -> None:
        camera = self.client.camera
        if camera.update_timestamp == 0.0:  # the browser has not reported its camera yet
            self._fitted = None
            return
        canvas_w, canvas_h = self.canvas()
        distance = canvas_h / (2 * math.tan(FOV / 2) * PIXELS_PER_UNIT)
        with self.client.atomic():
            camera.fov = FOV
            camera.up_direction = (0.0, 1.0, 0.0)
            camera.position = (0.0, 0.0, distance)
            camera.look_at = (0.0, 0.0, 0.0)
        self._fitted = (self._sizes, (canvas_w, canvas_h))

    @property
    def shown_sizes(self) -> tuple[tuple[int, int], ...]:
        """Pixel sizes of the pictures shown (for tests)."""
        return self._sizes
