"""The one exception type for user mistakes: bad files, bad arguments, bad uploads.

Its message is one line that names the file (or argument) and the field; the CLI prints it and
exits with status 2, the app shows it as a notification. Anything else is a bug. A value quoted
in a message goes through :func:`short`, so a bad file never makes a long or multi-line one.
"""

from __future__ import annotations

import reprlib
from typing import Any

SHORT = 60
"""Characters of a value quoted in an error message, at most."""


class UserError(ValueError):
    """A mistake in something the user gave us; ``str(error)`` is the one-line message."""


class _Short(reprlib.Repr):
    """``repr`` that looks at a bounded part of a value: long strings, lists and mappings are
    cut, deep nesting is elided, and an integer too long for ``repr`` is described instead."""

    def __init__(self) -> None:
        super().__init__()
        self.maxlevel, self.maxtuple, self.maxlist, self.maxarray = 3, 4, 4, 4
        self.maxdict, self.maxset, self.maxfrozenset, self.maxdeque = 3, 4, 4, 4
        self.maxstring, self.maxlong, self.maxother = SHORT, SHORT, SHORT

    def repr_int(self, x: int, level: int) -> str:
        if x.bit_length() > 190:  # more than about 57 digits (repr refuses > 4,300 digits)
            return f"<an integer of about {int(x.bit_length() * 0.30103) + 1} digits>"
        return repr(x)


_SHORT = _Short()


def short(value: Any, limit: int = SHORT) -> str:
    """``repr(value)`` on one line and at most ``limit`` characters (``...`` marks a cut).

    Never raises: a value whose ``repr`` fails is named by its type.
    """
    try:
        text = _SHORT.repr(value)
    except Exception:  # noqa: BLE001 - any repr failure: fall back to the type's name
        text = f"<{type(value).__name__}>"
    text = " ".join(text.split()) if ("\n" in text or "\r" in text) else text
    return text if len(text) <= limit else text[: max(limit - 3, 1)] + "..."
