"""Pictures of a world: ASCII for the terminal, RGB arrays (Pillow) for the app and figures.

Pure functions of a :class:`learch.core.World`; may import :mod:`learch.core` only (and numpy,
Pillow). No viser here: the app shows what these functions draw.
"""

from learch.render.ascii import world_to_ascii
from learch.render.image import render_world, side_by_side

__all__ = ["render_world", "side_by_side", "world_to_ascii"]
