"""How the learner stores commands: one index convention and one sentinel (docs/design.md §1, §3).

Everywhere in :mod:`learch.learn` (graph edges, the training set, search results, the
arguments of the vectorised features, the ``turn`` tables) a command is stored as its **index
in** :data:`learch.core.world.COMMANDS`: ``up`` 0, ``left`` 1, ``stop`` 2, ``right`` 3,
``down`` 4, whatever subset and order the scenario's own ``commands`` list has. Lexicographic
order over these indices is the search's tie-break order (``up < left < stop < right < down``
at every step). A scenario's command list appears only where a feature is laid out over it
(the ``control`` group's one-hot columns).

:data:`NO_COMMAND` (``len(COMMANDS)``) stands for "no previous command"
(``World.last_command is None``: the start of an episode), wherever a previous command is
an argument.
"""

from __future__ import annotations

from typing import Iterable

import numpy as np

from learch.core.world import COMMANDS

INDEX: dict[str, int] = {command: i for i, command in enumerate(COMMANDS)}
"""Command name -> its index in :data:`learch.core.world.COMMANDS`."""
STOP = INDEX["stop"]
NO_COMMAND = len(COMMANDS)
"""The index standing for "no previous command" (``World.last_command is None``)."""


def index_of(command: str | None) -> int:
    """The index of ``command``; :data:`NO_COMMAND` for ``None``."""
    return NO_COMMAND if command is None else INDEX[command]


def indices(commands: Iterable[str]) -> np.ndarray:
    """int8 array of the indices of ``commands``."""
    return np.array([INDEX[c] for c in commands], dtype=np.int8)


def names(rows: Iterable[int]) -> tuple[str, ...]:
    """The command names of a sequence of indices."""
    return tuple(COMMANDS[int(i)] for i in rows)


__all__ = ["INDEX", "NO_COMMAND", "STOP", "index_of", "indices", "names"]
