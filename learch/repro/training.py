"""Steps every experiment shares: demonstrations, fits, and the starts of ``complex``.

The scripted demonstrator (docs/design.md §4) stands in for the paper's human subject; every seed
derives from :data:`learch.repro.settings.SEED`.
"""

from __future__ import annotations

import functools
import random
from typing import Sequence

from learch.core.scenario import Scenario, load_scenario
from learch.core.world import Position
from learch.repro.settings import SEED, Progress


def demonstrate(scenario: Scenario, starts: Sequence[Position], *, style: str = "smooth",
                noise: float = 0.0, repeats: int = 1, seed: int = SEED) -> list:
    """Demonstrations from each start, ``repeats`` times each, every one with its own seed."""
    from learch.expert.demonstrator import Demonstrator

    demonstrator = Demonstrator(style=style, noise=noise)
    demos = []
    for r in range(repeats):
        for i, start in enumerate(starts):
            demos.append(
                demonstrator.demonstrate(scenario, start=tuple(start), seed=seed + 1000 * r + i)
            )
    return demos


@functools.lru_cache(maxsize=16)
def bundled_demonstrations(name: str, starts: tuple[Position, ...], *, style: str = "smooth",
                           noise: float = 0.0, repeats: int = 1, seed: int = SEED) -> tuple:
    """:func:`demonstrate` on the bundled scenario ``name``, remembered in this process.

    Several units of work of a run (:mod:`learch.repro.units`) train on the same
    demonstrations; a process that runs more than one of them makes them once. Demonstrations
    are immutable and a function of these arguments, so remembering them changes no number.
    """
    return tuple(demonstrate(load_scenario(name), starts, style=style, noise=noise,
                             repeats=repeats, seed=seed))


def fit(demos, *, n_steps: int, feature_set: str, n_iter: int, refine: str, loss: str,
        label: str, progress: Progress):
    """A :class:`learch.learn.learner.Learch` fitted on ``demos``, reporting each iteration.

    It acts as the paper's method does (``safety="off"``: the plain argmin, no shield); the
    product's shield is measured in the "Beyond the paper" part (:mod:`learch.repro.beyond`).
    """
    from learch.learn.learner import Learch

    learner = Learch(
        n_steps=n_steps, feature_set=feature_set, n_iter=n_iter, refine=refine, loss=loss,
        random_state=SEED, safety="off",
    )

    def callback(record) -> None:
        progress(f"{label}: iteration {record.iteration}/{n_iter}")

    learner.fit(demos, callback=callback)
    return learner


def instances(learner) -> int:
    """The number of training instances at the learner's last iteration."""
    return int(learner.history_[-1].n_instances) if learner.history_ else 0


def unavoidable_mismatches(demos) -> int:
    """Demonstrated commands that contradict another demonstration in the same world state.

    Worlds that agree on everything but the tick (robot, active waypoint, agents and their
    next moves) give the same step features whenever the features of the world after each
    command agree too, as they always do without moving agents (``simple-static``, where this
    is used): a policy then gives them one command, and in each such group at least the
    instances outside the most frequent command mismatch. There it is a lower bound on the
    mismatches without loss of any learned policy (N = 1) whose features see neither the tick
    nor the previous command.
    """
    groups: dict[tuple, dict[str, int]] = {}
    for demo in demos:
        worlds = demo.worlds()
        for t in range(demo.instances_from, len(demo.commands)):
            if worlds[t].done:
                break
            key = worlds[t].key()[1:]
            counts = groups.setdefault(key, {})
            counts[demo.commands[t]] = counts.get(demo.commands[t], 0) + 1
    return sum(sum(c.values()) - max(c.values()) for c in groups.values())


def free_cells(scenario: Scenario, exclude: Sequence[Position] = ()) -> list[Position]:
    """Free cells that are not waypoints, agent starts or in ``exclude``, in row-major order."""
    taken = set(map(tuple, exclude)) | set(scenario.waypoints)
    taken |= {spec.start for spec in scenario.agents}
    return [
        (x, y)
        for y in range(scenario.height)
        for x in range(scenario.width)
        if scenario.is_free((x, y)) and (x, y) not in taken
    ]


def split_complex_starts(scenario: Scenario, n_extra: int, n_test: int,
                         seed: int = SEED) -> tuple[list[Position], list[Position]]:
    """Training starts (listed starts + ``n_extra`` sampled cells) and disjoint test starts."""
    listed = [tuple(s) for s in scenario.starts]
    pool = free_cells(scenario, exclude=listed)
    rng = random.Random(seed)
    rng.shuffle(pool)
    test = sorted(pool[:n_test])
    train = listed + sorted(pool[n_test:n_test + n_extra])
    return train, test
