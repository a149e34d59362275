"""The demonstration record: who drove the robot through which scenario, command by command.

docs/design.md §4. A :class:`Demonstration` holds enough to replay every world exactly: the scenario
(its name, source and content hash), the start cell and the commands from tick 0. A
``correction`` also holds the commands the learned policy took before the person took over;
``instances_from`` says where the demonstrated stretch begins, and only that stretch makes
training instances. Its files are :mod:`learch.demos.files`.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt

from learch.core.scenario import Scenario
from learch.core.world import COMMANDS, Position, World, initial_world, rollout


@dataclasses.dataclass(frozen=True, eq=False)
class Demonstration:
    """One demonstrated episode (or, for a correction, the episode up to the hand-back)."""

    scenario: Scenario
    start: Position
    commands: tuple[str, ...]
    """The robot's commands from tick 0, one per tick."""
    source: str = "human"
    """``human``, ``expert:<style>`` or ``correction``."""
    seed: int | None = None
    """The seed that chose the start and the demonstrator's noise, if any."""
    created: str = ""
    """When it was made, ISO 8601 in UTC."""
    instances_from: int = 0
    """Index of the first command that was demonstrated (0 except for corrections): for a
    correction, the take-over tick."""
    handback: int | None = None
    """The tick where the teacher handed back (``None``: drove to the end of ``commands``)."""
    takeover_reason: str | None = None
    """Why a correction started: ``chosen`` (the person's choice) or ``asked:<reason>`` (the
    robot asked for help, with its reason); ``None`` for whole demonstrations."""
    label: str | None = None
    """A person's label: ``good``, ``bad``, ``review`` or ``None``."""

    def __post_init__(self):
        for i, command in enumerate(self.commands):
            if command not in COMMANDS:
                raise ValueError(f"commands[{i}]: unknown command {command!r}")
        if not 0 <= self.instances_from <= len(self.commands):
            raise ValueError(
                f"instances_from={self.instances_from} outside 0..{len(self.commands)}"
            )
        if self.handback is not None and not self.instances_from <= self.handback <= len(self.commands):
            raise ValueError(f"handback={self.handback} outside {self.instances_from}..{len(self.commands)}")

    @property
    def teacher_ticks(self) -> int:
        """The commands the teacher drove (teacher effort, docs/design.md §8): a whole demonstration's
        length, a correction's take-over..hand-back ticks. Watching costs nothing."""
        end = len(self.commands) if self.handback is None else self.handback
        return end - self.instances_from

    def __len__(self) -> int:
        return len(self.commands)

    def worlds(self) -> list[World]:
        """Every world of the episode, ``len(commands) + 1`` of them, replayed exactly."""
        return rollout(initial_world(self.scenario, self.start), self.commands)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Demonstration):
            return NotImplemented
        return (
            self.scenario.content_hash == other.scenario.content_hash
            and self.scenario.name == other.scenario.name
            and self.start == other.start
            and self.commands == other.commands
            and self.source == other.source
            and self.seed == other.seed
            and self.created == other.created
            and self.instances_from == other.instances_from
            and self.handback == other.handback
            and self.takeover_reason == other.takeover_reason
            and self.label == other.label
        )

    __hash__ = None  # type: ignore[assignment]


def trimmed(demo: Demonstration, first: int, last: int, created: str = "") -> Demonstration:
    """The demonstration of ticks ``first..last`` of ``demo`` (commands ``first`` to
    ``last - 1``), as a new record: its worlds at tick ``first`` depend on every tick before,
    so the new record keeps the commands from tick 0 and only ticks ``first..last`` are
    demonstrated (``instances_from``; a correction keeps its take-over tick if later). The
    commands after ``last`` go; a hand-back after ``last`` becomes the end. No label, a new
    ``created`` time (``created``, or none: stamped when saved). ``ValueError`` for ticks
    outside ``0 <= first < last <= len(demo)`` or ticks that leave nothing to trim."""
    length = len(demo.commands)
    if not 0 <= first < last <= length:
        raise ValueError(f"ticks {first}..{last}: expected 0 <= first < last <= {length}")
    if first <= demo.instances_from and last == length:
        raise ValueError(f"ticks {first}..{last} keep the whole demonstration: nothing to trim")
    start = max(first, demo.instances_from)
    if start >= last:
        raise ValueError(f"ticks {first}..{last} end before the demonstrated stretch "
                         f"(from tick {demo.instances_from})")
    handback = demo.handback
    if handback is not None and handback >= last:
        handback = None
    if handback is not None and handback <= start:
        raise ValueError(f"ticks {first}..{last} start after the hand-back (tick {handback})")
    return dataclasses.replace(demo, commands=demo.commands[:last], instances_from=start,
                               handback=handback, created=created, label=None)


def now_iso() -> str:
    """Now, ISO 8601 in UTC to the second (a demonstration's ``created``)."""
    return _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()
