"""The worlds of the "Beyond the paper" experiment: training, validation and held-out sets.

docs/design.md §7. Every world comes from :func:`learch.repro.families.generate`, and the seeds keep
the sets apart:

* training worlds: seeds ``0 .. K-1`` of each family (:data:`TRAINING_SEED`); their
  *validation starts* (:func:`validation_starts`) choose between candidate configurations;
* held-out worlds: the three bundled ``<family>-heldout`` files (seed
  :data:`HELDOUT_WORLD_SEED`, written by ``scripts/make_heldout_worlds.py``) and seeds
  ``100 .. 100+K-1`` (:data:`HELDOUT_SEED`); they report, and never choose a default.

A held-out world is also tested from other starts (:func:`validation_starts` with another
seed) and with other waypoints (:func:`waypoint_variant`: the same map and agents, new
waypoints, a world of its own built from edited YAML text so the scenario loader checks it).
Every start and variant used is one the scripted demonstrator finishes without a collision
(:func:`expert_solves`), so a learned policy's collisions there are its own.
"""

from __future__ import annotations

import dataclasses
import functools
import random
import re
from typing import Sequence

from learch.core.grid import UNREACHABLE, geodesic_distances
from learch.core.scenario import Scenario, load_scenario, parse_scenario, resolve
from learch.core.world import Position, initial_world
from learch.repro.families import FAMILIES, generate
from learch.repro.training import free_cells

TRAINING_SEED = 0
"""Training worlds are seeds ``TRAINING_SEED .. TRAINING_SEED + K - 1`` of each family."""
HELDOUT_SEED = 100
"""Generated held-out worlds are seeds ``HELDOUT_SEED .. HELDOUT_SEED + K - 1``."""
HELDOUT_WORLD_SEED = 1000
"""The seed of the bundled ``<family>-heldout`` worlds; used nowhere else."""
START_DISTANCE = 6
"""A validation or held-out start lies at least this far (geodesic) from the first waypoint."""
WAYPOINT_APART = 8
"""New waypoints of a variant lie at least this far apart (Manhattan), and as far from starts."""


@dataclasses.dataclass(frozen=True, eq=False)
class FamilyWorld:
    """One generated world, with the YAML text it was parsed from (to build variants)."""

    family: str
    scenario: Scenario
    text: str

    @property
    def name(self) -> str:
        return self.scenario.name


def heldout_world_name(family: str) -> str:
    """The bundled held-out world of ``family``: ``<family>-heldout``."""
    return f"{family}-heldout"


def heldout_world_text(family: str) -> str:
    """The YAML text of the bundled held-out world of ``family``, generated afresh."""
    return generate(family, HELDOUT_WORLD_SEED, name=heldout_world_name(family))


@functools.lru_cache(maxsize=64)
def _generated(family: str, seed: int) -> FamilyWorld:
    text = generate(family, seed)
    return FamilyWorld(family, parse_scenario(text, source=f"{family}-{seed}"), text)


def generated_worlds(seed: int, count: int,
                     families: Sequence[str] = FAMILIES) -> list[FamilyWorld]:
    """Seeds ``seed .. seed + count - 1`` of each family, family by family."""
    return [_generated(family, seed + i) for family in families for i in range(count)]


def training_worlds(count: int, families: Sequence[str] = FAMILIES) -> list[FamilyWorld]:
    return generated_worlds(TRAINING_SEED, count, families)


@functools.lru_cache(maxsize=8)
def _bundled(family: str) -> FamilyWorld:
    name = heldout_world_name(family)
    return FamilyWorld(family, load_scenario(name), resolve(name).read_text(encoding="utf-8"))


def heldout_worlds(count: int, families: Sequence[str] = FAMILIES) -> list[FamilyWorld]:
    """The bundled ``<family>-heldout`` world of each family, then ``count`` generated ones."""
    worlds = []
    for family in families:
        worlds.append(_bundled(family))
        worlds += generated_worlds(HELDOUT_SEED, count, (family,))
    return worlds


@functools.lru_cache(maxsize=1)
def _expert():
    """One demonstrator for every check: it keeps the space-time tables of recent worlds."""
    from learch.expert.demonstrator import Demonstrator

    return Demonstrator(style="smooth")


def expert_solves(scenario: Scenario, starts: Sequence[Position]) -> bool:
    """The scripted demonstrator finishes from every start without a collision."""
    expert = _expert()
    for start in starts:
        plan = expert.plan(initial_world(scenario, start))
        if plan is None or plan.collisions:
            return False
    return True


def validation_starts(scenario: Scenario, count: int, seed: int,
                      min_distance: int = START_DISTANCE) -> list[Position]:
    """``count`` free cells that are not starts, waypoints or agent starts, drawn by ``seed``.

    Each lies at least ``min_distance`` steps (geodesic) from the first waypoint and is one
    the demonstrator finishes from without a collision; sorted, so the order is the cells'.
    """
    distance = geodesic_distances(scenario, scenario.waypoints[0])
    pool = [c for c in free_cells(scenario, exclude=scenario.starts)
            if min_distance <= distance[c[1], c[0]] != UNREACHABLE]
    random.Random(f"{seed}:{scenario.name}").shuffle(pool)
    chosen: list[Position] = []
    for cell in pool:
        if len(chosen) == count:
            break
        if expert_solves(scenario, [cell]):
            chosen.append(cell)
    return sorted(chosen)


def waypoint_variant(world: FamilyWorld, seed: int, attempts: int = 20) -> Scenario:
    """The same map, agents and starts with new waypoints (as many as before), drawn by ``seed``.

    Built by editing the world's YAML text (its ``name`` and ``waypoints`` lines) and parsing
    it, so the loader checks the new world like any file. The new waypoints avoid the old ones,
    the starts and the agents' start cells, lie :data:`WAYPOINT_APART` apart and from every
    start, and the demonstrator finishes the variant from every start without a collision.
    """
    return parse_scenario(waypoint_variant_text(world, seed, attempts),
                          source=f"{world.name}-waypoints")


def waypoint_variant_text(world: FamilyWorld, seed: int, attempts: int = 20) -> str:
    """The YAML text of :func:`waypoint_variant` (plain data for a worker)."""
    scenario = world.scenario
    old = set(scenario.waypoints)
    pool = [c for c in free_cells(scenario, exclude=scenario.starts) if c not in old]
    rng = random.Random(f"{seed}:{scenario.name}:waypoints")
    for attempt in range(attempts):
        rng.shuffle(pool)
        waypoints = _spread(pool, len(scenario.waypoints), scenario.starts)
        if len(waypoints) < len(scenario.waypoints):
            continue
        text = _with_waypoints(world.text, waypoints, f"{world.name}-waypoints")
        if expert_solves(parse_scenario(text, source=f"{world.name}-waypoints"), scenario.starts):
            return text
    raise RuntimeError(f"no solvable waypoint variant of {world.name} in {attempts} draws")


def _spread(pool: Sequence[Position], count: int,
            starts: Sequence[Position]) -> list[Position]:
    """The first cells of ``pool`` that lie :data:`WAYPOINT_APART` from starts and each other."""
    chosen: list[Position] = []
    for cell in pool:
        if all(abs(cell[0] - o[0]) + abs(cell[1] - o[1]) >= WAYPOINT_APART
               for o in [*starts, *chosen]):
            chosen.append(cell)
            if len(chosen) == count:
                break
    return chosen


def _with_waypoints(text: str, waypoints: Sequence[Position], name: str) -> str:
    """``text`` with its ``name:`` and ``waypoints:`` lines replaced."""
    cells = ", ".join(f"[{x}, {y}]" for x, y in waypoints)
    text, renamed = re.subn(r"(?m)^name: .*$", f"name: {name}", text, count=1)
    text, replaced = re.subn(r"(?m)^waypoints: .*$", f"waypoints: [{cells}]", text, count=1)
    if not (renamed and replaced):
        raise ValueError("expected one 'name:' and one 'waypoints:' line in the scenario text")
    return text


__all__ = [
    "HELDOUT_SEED", "HELDOUT_WORLD_SEED", "START_DISTANCE", "TRAINING_SEED", "WAYPOINT_APART",
    "FamilyWorld", "expert_solves", "generated_worlds", "heldout_world_name",
    "heldout_world_text", "heldout_worlds", "training_worlds", "validation_starts",
    "waypoint_variant", "waypoint_variant_text",
]
