"""Sweep specifications: the YAML file naming an experiment grid (format in docs/sweep.md).

A spec names training and test scenarios, demonstrations per training scenario, the horizons
N (paper section 4.2 compares N = 1..5), seeds, episodes per test scenario, the scripted
expert (docs/design.md §4) and named sets of learner options (keywords of :class:`learch.Learch`).
:func:`load_spec` checks every key and value and raises :class:`SpecError`, one line naming the
spec file and the key (``sweep.yaml: steps[1]: 7 is outside 1..5``).

A checked :class:`SweepSpec` turns into plain data (:meth:`SweepSpec.to_data`: dicts, lists,
strings and numbers) for the workers: a bundled scenario travels by name and content hash, a
scenario file by its text; nothing else is shipped.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from learch import Demonstrator, Learch, UserError, bundled_names, load_scenario, parse_scenario
from learch import parallel
from learch.core.errors import short
from learch.core.fields import FieldReader
from learch.core.parsing import load_yaml, read_limited

MAX_STEPS = 5
"""The largest horizon N a spec may ask for (paper section 4.2 goes up to 5)."""

REQUIRED_KEYS = ("train", "test", "demos", "steps")
OPTIONAL_KEYS = ("seeds", "episodes", "options", "expert")
SPEC_KEYS = REQUIRED_KEYS + OPTIONAL_KEYS

FIXED_BY_SPEC = {"n_steps": "steps", "random_state": "seeds"}
"""Learner keywords a spec sets through its own keys, not through ``options``."""

DEFAULT_OPTIONS = "default"
"""The name of the one option set of a spec whose ``options`` is a flat mapping (or absent)."""

DATA_FORMAT = 1
"""Version of the plain data shipped to workers (:meth:`SweepSpec.to_data`)."""

Cell = tuple[int, str, int]
"""One cell of the grid: (seed, option-set name, N)."""


def check_environment(expected: dict[str, str]) -> None:
    """Refuse to run a cell where the versions differ from those the sweep started with."""
    parallel.check_environment(expected, whose="the sweep's")


class SpecError(UserError):
    """A sweep spec that cannot be run; the message is one line naming the file and the key."""


@dataclasses.dataclass(frozen=True)
class ScenarioRef:
    """A scenario as a worker rebuilds it: a bundled name, or a scenario file's text."""

    label: str
    """As written in the spec; names the scenario in results.csv."""
    bundled: str | None
    text: str | None
    source: str
    content_hash: str

    def to_data(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_data(cls, data: dict) -> "ScenarioRef":
        return cls(**data)

    def load(self):
        """The scenario, rebuilt here; refuses a bundled file that differs from the spec's."""
        if self.bundled is None:
            return parse_scenario(self.text, source=self.source,
                                  default_name=Path(self.source).stem)
        scenario = load_scenario(self.bundled)
        if scenario.content_hash != self.content_hash:
            raise UserError(
                f"{self.label}: the bundled scenario here differs from the one the sweep was "
                "started with (install the same learch-nav on every worker)"
            )
        return scenario


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A checked sweep spec (see the module docstring and docs/sweep.md)."""

    source: str
    train: tuple[ScenarioRef, ...]
    test: tuple[ScenarioRef, ...]
    demos: int
    """Demonstrations per training scenario (and seed)."""
    steps: tuple[int, ...]
    """Horizons N, ascending."""
    seeds: tuple[int, ...]
    """Ascending."""
    episodes: int | None
    """Episodes per test scenario; ``None``: one per start of the scenario."""
    options: dict[str, dict[str, Any]]
    """Named learner option sets, in the spec's order."""
    expert_style: str = "smooth"
    expert_noise: float = 0.0

    def cells(self) -> list[Cell]:
        """Every cell, in the canonical order: seed, then option set (spec order), then N."""
        return [(seed, name, n) for seed in self.seeds for name in self.options
                for n in self.steps]

    def to_data(self) -> dict:
        """What a worker needs to run any cell: plain data only."""
        return {
            "format": DATA_FORMAT,
            "environment": parallel.environment(),
            "train": [ref.to_data() for ref in self.train],
            "test": [ref.to_data() for ref in self.test],
            "demos": self.demos,
            "episodes": self.episodes,
            "expert": {"style": self.expert_style, "noise": self.expert_noise},
            "options": {name: dict(params) for name, params in self.options.items()},
        }


# --------------------------------------------------------------------------------------------
# Reading a spec file


def load_spec(path: str | Path) -> SweepSpec:
    """Read and check the spec file ``path``; scenario files are found relative to it. The
    file goes through the bounded YAML reader every user file goes through
    (:mod:`learch.core.parsing`: size, nesting and value limits, no aliases or tags)."""
    path = Path(path)
    raw = read_limited(path, SpecError, what="spec file")
    data = load_yaml(raw, str(path), SpecError)
    return parse_spec(data, source=str(path), base=path.parent)


def parse_spec(data: Any, source: str = "<spec>", base: str | Path = ".") -> SweepSpec:
    """Check a spec already read from YAML; ``source`` names it in errors, ``base`` is the
    folder scenario files are relative to."""
    return _SpecReader(source, Path(base)).spec(data)


class _SpecReader(FieldReader):
    error = SpecError

    def __init__(self, where: str, base: Path):
        super().__init__(where)
        self.base = base

    def spec(self, data: Any) -> SweepSpec:
        if not isinstance(data, dict):
            raise self.fail(None, f"expected a mapping of keys ({', '.join(SPEC_KEYS)}), "
                                  f"got {type(data).__name__}")
        for key in data:
            if key not in SPEC_KEYS:
                raise self.fail(_name(key), f"unknown key (known: {', '.join(SPEC_KEYS)})")
        for key in REQUIRED_KEYS:
            if key not in data:
                raise self.fail(key, "missing key")
        train = self.scenarios(data["train"], "train")
        test = self.scenarios(data["test"], "test")
        episodes = data.get("episodes")
        style, noise = self.expert(data.get("expert"))
        return SweepSpec(
            source=self.where,
            train=train,
            test=test,
            demos=self.integer(data["demos"], "demos", minimum=1),
            steps=self.integers(data["steps"], "steps", 1, MAX_STEPS),
            seeds=self.integers(data.get("seeds", [0]), "seeds", 0, None),
            episodes=None if episodes is None else self.integer(episodes, "episodes", minimum=1),
            options=self.options(data.get("options")),
            expert_style=style,
            expert_noise=noise,
        )

    def items(self, value: Any, key: str) -> list:
        """A non-empty list (a single value reads as a list of one)."""
        if value is None:
            raise self.fail(key, "expected a value or a list, got nothing")
        items = value if isinstance(value, list) else [value]
        if not items:
            raise self.fail(key, "empty list")
        return items

    def integers(self, value: Any, key: str, low: int, high: int | None) -> tuple[int, ...]:
        items = self.items(value, key)
        seen: set[int] = set()
        for i, item in enumerate(items):
            field = f"{key}[{i}]" if isinstance(value, list) else key
            self.integer(item, field)
            if high is not None and not low <= item <= high:
                raise self.fail(field, f"{item} is outside {low}..{high}")
            if item < low:
                raise self.fail(field, f"must be at least {low}, got {item}")
            if item in seen:
                raise self.fail(field, f"{item} is given twice")
            seen.add(item)
        return tuple(sorted(seen))

    def scenarios(self, value: Any, key: str) -> tuple[ScenarioRef, ...]:
        items = self.items(value, key)
        refs: list[ScenarioRef] = []
        for i, item in enumerate(items):
            field = f"{key}[{i}]" if isinstance(value, list) else key
            label = self.string(item, field)
            if label in (ref.label for ref in refs):
                raise self.fail(field, f"{short(label)} is given twice")
            refs.append(self.scenario(label, field))
        return tuple(refs)

    def scenario(self, label: str, field: str) -> ScenarioRef:
        if label in bundled_names():
            scenario = load_scenario(label)
            return ScenarioRef(label=label, bundled=label, text=None, source=scenario.source,
                               content_hash=scenario.content_hash)
        path = Path(label) if Path(label).is_absolute() else self.base / label
        try:
            found = path.is_file()
        except (OSError, ValueError):  # a name too long, a NUL
            found = False
        if not found:
            raise self.fail(field, f"unknown scenario {short(label)} (bundled: "
                                   f"{', '.join(bundled_names())}; or a scenario file "
                                   "relative to the spec)")
        try:
            text = read_limited(path, SpecError).decode("utf-8")
            scenario = parse_scenario(text, source=str(path), default_name=path.stem)
        except UnicodeDecodeError:
            raise self.fail(field, f"{path}: not a UTF-8 text file") from None
        except UserError as error:
            raise self.fail(field, str(error)) from None
        return ScenarioRef(label=label, bundled=None, text=text, source=str(path),
                           content_hash=scenario.content_hash)

    def options(self, value: Any) -> dict[str, dict[str, Any]]:
        """Named option sets; a flat mapping of learner keywords is the one set ``default``."""
        if value is None:
            return {DEFAULT_OPTIONS: {}}
        if not isinstance(value, dict):
            raise self.fail("options", "expected a mapping of option sets "
                                       f"(name: {{keyword: value}}), got {short(value)}")
        if not value:
            return {DEFAULT_OPTIONS: {}}
        if not any(isinstance(v, dict) for v in value.values()):
            return {DEFAULT_OPTIONS: self.option_set(value, "options")}
        sets: dict[str, dict[str, Any]] = {}
        for name, params in value.items():
            field = f"options.{_name(name)}"
            if not isinstance(name, str) or not name.strip():
                raise self.fail(field, "an option set's name must be a non-empty string")
            if params is not None and not isinstance(params, dict):
                raise self.fail(field, f"expected a mapping of learner options, got {short(params)}")
            sets[name] = self.option_set(params or {}, field)
        return sets

    def option_set(self, params: dict, field: str) -> dict[str, Any]:
        known = [name for name in Learch().get_params() if name not in FIXED_BY_SPEC]
        checked: dict[str, Any] = {}
        for name, value in params.items():
            key = f"{field}.{_name(name)}"
            if name in FIXED_BY_SPEC:
                raise self.fail(key, f"set by the spec's '{FIXED_BY_SPEC[name]}', not an option")
            if name not in known:
                raise self.fail(key, f"unknown learner option (known: {', '.join(known)})")
            problem = _learner_value_problem(name, value)
            if problem is not None:
                raise self.fail(key, problem)
            checked[name] = value
        return checked

    def expert(self, value: Any) -> tuple[str, float]:
        if value is None:
            return "smooth", 0.0
        if not isinstance(value, dict):
            raise self.fail("expert", f"expected a mapping (style, noise), got {short(value)}")
        for key in value:
            if key not in ("style", "noise"):
                raise self.fail(f"expert.{_name(key)}", "unknown key (known: style, noise)")
        style, noise = value.get("style", "smooth"), value.get("noise", 0.0)
        if not isinstance(style, str) or len(style) > 40:  # the demonstrator quotes it whole
            raise self.fail("expert.style", f"unknown style {short(style)}")
        if isinstance(noise, bool) or not isinstance(noise, (int, float)):
            raise self.fail("expert.noise", f"must be a number in [0, 1], got {short(noise)}")
        try:
            expert = Demonstrator(style, noise)
        except UserError as error:  # "style: ..." or "noise: ..."
            raise self.fail(None, f"expert.{error}") from None
        return expert.style, expert.noise


def _name(key: Any) -> str:
    """A key as a field name: as written when short and printable, else cut short."""
    return key if isinstance(key, str) and len(key) <= 40 and key.isprintable() else short(key, 40)


def _learner_value_problem(name: str, value: Any) -> str | None:
    """The learner's own complaint about ``name=value`` (the value cut short), or ``None``
    when it accepts it: scikit-learn's parameter validation, which the learner runs when it
    starts fitting ("The 'n_iter' parameter of Learch must be ..." becomes "n_iter must be
    ...")."""
    from learch.learn.validation import parameter_problem  # noqa: PLC0415

    problem = parameter_problem(Learch, name, value)
    prefix = f"The '{name}' parameter of Learch "
    if problem is not None and problem.startswith(prefix):
        return name + " " + problem[len(prefix):]
    return problem
