"""The teacher of the headless loop, and the trouble a teacher sees (docs/design.md §8).

The scripted demonstrator (:class:`learch.expert.demonstrator.Demonstrator`) stands in for the
person: ``demonstrator[:STYLE[:NOISE]]`` (:meth:`TeacherSpec.parse`). Its whole demonstrations
are :meth:`Demonstrator.demonstrate`'s; when it takes over a world mid-episode it drives with
:meth:`Demonstrator.act` from that world, and with probability ``noise`` per tick takes a safe
but different command instead (valid, no collision this tick, a plan still finishes from
there), drawn from the teacher's own seeded generator.

**Trouble** (docs/design.md §8) at a tick of an episode: an *avoidable collision* (the command taken
there collides and some valid command would not have; :func:`learch.core.world.avoidable_at`)
or the *start of a stall* (from that tick, ``stall_ticks`` consecutive ticks without progress;
progress as the adaptive policy and the evaluation count it: a new waypoint, or a cell not
visited since the active waypoint became active). :func:`trouble` lists them.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from learch.core.errors import UserError
from learch.core.world import World, avoidable_at, step, valid_commands

DEFAULT_STALL_TICKS = 6
"""Ticks without progress that a watching teacher reads as a stall (the issue's measurement)."""


@dataclasses.dataclass(frozen=True)
class TeacherSpec:
    """``demonstrator[:STYLE[:NOISE]]``."""

    style: str = "smooth"
    noise: float = 0.0

    @property
    def label(self) -> str:
        return f"demonstrator:{self.style}:{self.noise:g}"

    @classmethod
    def parse(cls, text: str) -> "TeacherSpec":
        from learch.expert.costs import STYLES

        kind, _, rest = text.partition(":")
        if kind != "demonstrator":
            raise UserError(f"--teacher: expected demonstrator[:STYLE[:NOISE]], got {text!r}")
        style, _, noise = rest.partition(":")
        style = style or "smooth"
        if style not in STYLES:
            raise UserError(f"--teacher: unknown style {style!r} (styles: {', '.join(STYLES)})")
        try:
            value = float(noise) if noise else 0.0
        except ValueError:
            raise UserError(f"--teacher: noise must be a number in [0, 1], got {noise!r}") from None
        if not 0 <= value <= 1:
            raise UserError(f"--teacher: noise must be a number in [0, 1], got {noise!r}")
        return cls(style, value)


class Teacher:
    """The scripted stand-in for the person (module docstring)."""

    def __init__(self, spec: TeacherSpec, seed: int):
        from learch.expert.demonstrator import Demonstrator

        self.spec = spec
        self.expert = Demonstrator(spec.style, spec.noise)
        self._clean = self.expert.with_noise(0.0)
        self._rng = np.random.default_rng([int(seed), 7])

    def demonstrate(self, scenario, start, seed: int, created: str):
        return self.expert.demonstrate(scenario, start=start, seed=seed, created=created)

    def drive(self, world: World, ticks: int) -> list[World]:
        """The worlds after up to ``ticks`` commands of the teacher from ``world`` (fewer if
        the episode ends); the first is ``world``."""
        worlds = [world]
        while len(worlds) <= ticks and not worlds[-1].done \
                and worlds[-1].tick < world.scenario.horizon:
            current = worlds[-1]
            command = self._clean.act(current)
            if self.spec.noise > 0 and self._rng.random() < self.spec.noise:
                command = self._noisy(current, command)
            worlds.append(step(current, command))
        return worlds

    def _noisy(self, world: World, planned: str) -> str:
        others = [c for c in valid_commands(world) if c != planned]
        for index in self._rng.permutation(len(others)):
            after = step(world, others[int(index)])
            if after.collisions == world.collisions and self._clean.plan(after) is not None:
                return others[int(index)]
        return planned


@dataclasses.dataclass(frozen=True)
class Trouble:
    """Trouble at ``tick`` (the world where it begins): ``collision`` or ``stall``; ``seen``
    is the tick a watching teacher sees it (after the collision; the stall's last tick)."""

    tick: int
    kind: str
    seen: int


def trouble(worlds: Sequence[World], stall_ticks: int = DEFAULT_STALL_TICKS) -> list[Trouble]:
    """Every trouble of an episode's consecutive ``worlds``, in order of ``seen``."""
    found: list[Trouble] = []
    if not worlds:
        return found
    visited = {worlds[0].robot}
    stall_from, reported = None, False
    for t, (before, after) in enumerate(zip(worlds, worlds[1:])):
        if avoidable_at(before, after) > 0:
            found.append(Trouble(t, "collision", t + 1))
        if after.waypoint_index > before.waypoint_index:
            visited, progress = {after.robot}, True
        elif after.robot not in visited:
            visited.add(after.robot)
            progress = True
        else:
            progress = False
        if progress:
            stall_from, reported = None, False
            continue
        stall_from = t if stall_from is None else stall_from
        if not reported and t + 1 - stall_from >= stall_ticks:
            found.append(Trouble(stall_from, "stall", t + 1))
            reported = True
    return sorted(found, key=lambda x: (x.seen, x.tick))


__all__ = ["DEFAULT_STALL_TICKS", "Teacher", "TeacherSpec", "Trouble", "trouble"]
