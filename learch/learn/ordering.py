"""The canonical order of demonstrations, so a model depends on their set, not their order.

The learner and the baseline sort the demonstrations they are given before anything else
(docs/design.md §3: a trained model is data; the same data must give the same model, bit for bit,
whichever order a folder listing or a caller hands them in). The key is the demonstration's
content: scenario name and content hash, start, commands, source, seed and ``instances_from``.
Never a file name or ``created``: renaming or re-saving a file does not change the model.
"""

from __future__ import annotations

from typing import Iterable

from learch.core.world import COMMANDS

_ORDER = {command: i for i, command in enumerate(COMMANDS)}


def content_key(demo) -> tuple:
    """The sort key of one demonstration (see the module docstring)."""
    scenario = demo.scenario
    seed = getattr(demo, "seed", None)
    return (scenario.name, scenario.content_hash, tuple(int(v) for v in demo.start),
            tuple(_ORDER[c] for c in demo.commands), str(getattr(demo, "source", "")),
            (seed is not None, -1 if seed is None else int(seed)),
            int(getattr(demo, "instances_from", 0)))


def canonical_order(demos: Iterable) -> list:
    """``demos`` sorted by :func:`content_key` (equal keys: equal content, any order)."""
    return sorted(demos, key=content_key)


__all__ = ["canonical_order", "content_key"]
