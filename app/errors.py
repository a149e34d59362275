"""The app's refusals: user mistakes shown on the page as a one-line notification (docs/design.md §6).

Each is a :class:`learch.core.errors.UserError`; a refused action changes nothing.
"""

from __future__ import annotations

from learch.core.errors import UserError


class AppError(UserError):
    """A refused action; its one-line message is shown on the page."""


class RefusedCommand(AppError):
    """A command the robot may not take now (into an obstacle, off the map, or not allowed)."""


class UploadError(AppError):
    """An uploaded file that is not a valid demonstration."""
