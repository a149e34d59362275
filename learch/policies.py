"""Policies by name: one frozen :class:`PolicySpec` and one :func:`build` (as Gymnasium's
``EnvSpec`` and ``make``). docs/design.md §3-§7.

A spec says *which* policy drives; :func:`build` makes it from fitted models (``models``: N ->
model, or a function of N) or by training on ``demos``. Kinds:

* ``learch``: a :class:`learch.learn.learner.Learch` model for ``n`` steps;
* ``adaptive``: N chosen online between the models for ``low`` and ``n``
  (:class:`learch.learn.adaptive.AdaptivePolicy`), by the escape ``rule`` (``progress``, the
  rule chosen on validation data, or ``low``) after ``patience`` ticks without progress (the
  rule's own default when not given);
* ``baseline``: behaviour cloning (:class:`learch.learn.baseline.BehaviourCloning`);
* ``demonstrator``: the scripted expert in a ``style`` (:mod:`learch.expert`).

``safety`` is how learned models act: ``"shield"`` (the cheapest plan among the
fewest-collision ones), ``"off"`` (the paper's plain argmin) or ``None`` (as each model was
trained). It is applied one way: a :class:`LearchPolicy` (or the adaptive policy) passes it
to the model's ``act`` and ``plan`` at every call, never by changing the model (the same
snapshot may drive under the shield in one place and as trained in another); a ``learch``
spec without a safety builds the model itself. ``options`` are learner keywords used when :func:`build` trains
(``cost``, ``feature_set``, ``n_iter``, ``train_safety``, ...).

The text form (:attr:`PolicySpec.label`, read by :meth:`PolicySpec.parse`)::

    learch:5            learch:5,shield          learch:5,off,cost=shared
    adaptive:1/5,shield adaptive,rule=low        adaptive:1/5,shield,rule=progress,patience=8
    baseline            demonstrator             demonstrator:lining

``kind[:argument]`` then comma-separated settings: ``shield`` or ``off``, ``rule=``,
``patience=``, and any learner option ``key=value`` (a number, ``true``/``false``, ``none``
or text). An adaptive spec without ``low/high`` takes the lowest and highest N of the models
it is built from. The label leaves out defaults, so ``parse(spec.label) == spec``. ``parse``
also reads the preset names (:data:`PRESETS`) and ``adaptive:low`` (``adaptive,rule=low``).
A new kind is one :class:`PolicyKind` member and one builder in :data:`_BUILDERS`.
"""

from __future__ import annotations

import dataclasses
import enum
import inspect
from typing import Any, Callable, Mapping, Protocol, runtime_checkable

from learch.core.errors import UserError
from learch.core.world import World
from learch.evaluation.episodes import Policy
from learch.expert.costs import STYLES
from learch.learn.adaptive import DEFAULT_PATIENCE, ESCAPES, PROGRESS_PATIENCE, AdaptivePolicy

SAFETIES = ("shield", "off")
"""How learned models act (``None``: as each was trained)."""
ROUTE_TURN = "window+control+goal-route+turn"
"""The feature set with the route-aware goal sign and the turn group (docs/design.md §7)."""
ADAPTIVE_STEPS = (1, 5)
"""The N of an adaptive policy's models when it is trained with none given."""


class PolicyKind(str, enum.Enum):
    LEARCH = "learch"
    ADAPTIVE = "adaptive"
    BASELINE = "baseline"
    DEMONSTRATOR = "demonstrator"


class SpecError(UserError):
    """A policy name or spec that names no policy; the message says which part."""


class MissingModel(UserError):
    """:func:`build` was given no model for an N the spec needs (and no demonstrations)."""


@runtime_checkable
class Planner(Policy, Protocol):
    """A policy that also shows its N-step plan (:class:`learch.learn.acting.Plan`) under its
    ``safety``: the learned kinds."""

    safety: str | None

    def plan(self, world: World): ...


# --------------------------------------------------------------------------------------------
# The spec


def _rule_patience(rule: str) -> int:
    return {"progress": PROGRESS_PATIENCE, "low": DEFAULT_PATIENCE}[rule]


def _whole(value: Any, what: str, label: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise SpecError(f"policy {label}: {what}: expected a whole number of at least 1, "
                        f"got {value!r}")
    return value


@dataclasses.dataclass(frozen=True)
class PolicySpec:
    """Which policy drives (module docstring); :func:`build` makes it."""

    kind: PolicyKind = PolicyKind.LEARCH
    n: int | None = None
    """``learch``: N; ``adaptive``: the high N (``None``: the highest of the models given)."""
    safety: str | None = None
    low: int | None = None
    """``adaptive``: the low N."""
    rule: str | None = None
    """``adaptive``: the escape once stalled (``progress``, the default, or ``low``)."""
    patience: int | None = None
    """``adaptive``: ticks without progress before the escape (default: the rule's)."""
    style: str | None = None
    """``demonstrator``: its driving style (default ``smooth``)."""
    options: tuple[tuple[str, Any], ...] = ()
    """Learner keywords for training, sorted by name (a mapping is accepted)."""

    def __post_init__(self) -> None:
        try:
            kind = PolicyKind(self.kind)
        except ValueError:
            raise SpecError(f"policy: unknown kind {self.kind!r} (use "
                            f"{', '.join(k.value for k in PolicyKind)})") from None
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        set_("kind", kind)
        options = self.options.items() if isinstance(self.options, Mapping) else self.options
        set_("options", tuple(sorted((str(k), v) for k, v in options)))
        label = kind.value
        if self.safety not in (None, *SAFETIES):
            raise SpecError(f"policy {label}: safety: unknown {self.safety!r} (use shield, off "
                            "or none)")
        learned = kind in (PolicyKind.LEARCH, PolicyKind.ADAPTIVE)
        self._only(learned, "n", "safety", "low", "rule", "patience")
        self._only(kind is PolicyKind.ADAPTIVE, "low", "rule", "patience")
        self._only(kind is PolicyKind.DEMONSTRATOR, "style")
        if kind is PolicyKind.LEARCH:
            if self.n is None:
                raise SpecError("policy learch: N: give the number of steps (learch:5)")
            _whole(self.n, "N", label)
        elif kind is PolicyKind.ADAPTIVE:
            self._adaptive()
        elif kind is PolicyKind.DEMONSTRATOR:
            set_("style", self.style or "smooth")
            if self.style not in STYLES:
                raise SpecError(f"policy demonstrator: style: unknown style {self.style!r} "
                                f"(styles: {', '.join(STYLES)})")
        _check_options(self)

    def _only(self, allowed: bool, *names: str) -> None:
        for name in names:
            if not allowed and getattr(self, name) is not None:
                raise SpecError(f"policy {self.kind.value}: {name}: not a setting of this kind")

    def _adaptive(self) -> None:
        rule = self.rule or "progress"
        if rule not in ESCAPES:
            raise SpecError(f"policy adaptive: rule: unknown rule {rule!r} (use "
                            f"{', '.join(ESCAPES)})")
        object.__setattr__(self, "rule", rule)
        patience = _rule_patience(rule) if self.patience is None else self.patience
        object.__setattr__(self, "patience", _whole(patience, "patience", "adaptive"))
        if (self.low is None) != (self.n is None):
            raise SpecError("policy adaptive: give both N (adaptive:1/5) or neither")
        if self.low is not None:
            _whole(self.low, "low N", "adaptive")
            _whole(self.n, "high N", "adaptive")
            if not self.low < self.n:
                raise SpecError(f"policy adaptive: N: the low N must be below the high one, "
                                f"got {self.low}/{self.n}")

    # ---------------------------------------------------------------------------------------

    @property
    def horizons(self) -> tuple[int, ...]:
        """The N of the LEARCH models this policy drives with (``()``: none, or from models)."""
        if self.kind is PolicyKind.LEARCH:
            return (self.n,)
        if self.kind is PolicyKind.ADAPTIVE and self.low is not None:
            return (self.low, self.n)
        return ()

    @property
    def learned(self) -> bool:
        """A policy of trained LEARCH models (it plans, and can be corrected)."""
        return self.kind in (PolicyKind.LEARCH, PolicyKind.ADAPTIVE)

    def learner_params(self) -> dict:
        """The keywords of the learners this spec trains: its options and its safety."""
        params = dict(self.options)
        if self.safety is not None:
            params["safety"] = self.safety
        return params

    @property
    def label(self) -> str:
        """The text form (module docstring); :meth:`parse` reads it back to this spec."""
        head = self.kind.value
        if self.kind is PolicyKind.LEARCH:
            head += f":{self.n}"
        elif self.kind is PolicyKind.ADAPTIVE and self.low is not None:
            head += f":{self.low}/{self.n}"
        elif self.kind is PolicyKind.DEMONSTRATOR and self.style != "smooth":
            head += f":{self.style}"
        parts = [head] + ([self.safety] if self.safety else [])
        if self.kind is PolicyKind.ADAPTIVE:
            parts += [] if self.rule == "progress" else [f"rule={self.rule}"]
            if self.patience != _rule_patience(self.rule):
                parts.append(f"patience={self.patience}")
        parts += [f"{key}={_text(value)}" for key, value in self.options]
        return ",".join(parts)

    def __str__(self) -> str:
        return self.label

    @classmethod
    def parse(cls, text: str) -> "PolicySpec":
        """The spec named by ``text`` (its :attr:`label`, a preset name, or ``adaptive:low``);
        :class:`SpecError` naming the part that is wrong."""
        if not isinstance(text, str) or not text.strip():
            raise SpecError(f"policy: expected a policy name such as learch:5, got {text!r}")
        text = text.strip()
        if text in PRESETS:
            return PRESETS[text]
        head, *settings = text.split(",")
        kind, _, argument = head.partition(":")
        fields: dict[str, Any] = {"kind": kind}
        try:
            fields.update(_argument(kind, argument))
            options = {}
            for setting in settings:
                key, sep, value = setting.partition("=")
                if not sep and key in SAFETIES and "safety" not in fields:
                    fields["safety"] = key
                elif not sep or not key or key in fields or key in options:
                    raise SpecError(f"{setting!r}: expected shield, off or key=value, once each")
                elif key in ("rule", "patience"):
                    fields[key] = _value(value) if key == "patience" else value
                else:
                    options[key] = _value(value)
            return cls(**fields, options=options)
        except SpecError as error:
            message = str(error).removeprefix("policy: ").removeprefix("policy ")
            raise SpecError(f"policy {text!r}: {message}") from None


def _argument(kind: str, argument: str) -> dict:
    """The fields the ``kind:argument`` head of a name gives."""
    if not argument:
        return {}
    if kind == "learch":
        return {"n": _value(argument)}
    if kind == "demonstrator":
        return {"style": argument}
    if kind == "adaptive":
        low, sep, high = argument.partition("/")
        if not sep:
            return {"rule": argument}  # adaptive:low, the name eval has always taken
        return {"low": _value(low), "n": _value(high)}
    raise SpecError(f"{kind}: takes no argument after ':', got {argument!r}")


def _value(text: str) -> Any:
    """A setting's value: an integer, a number, true/false, none, or the text itself."""
    lowered = text.lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    if lowered == "none":
        return None
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            continue
    return text


def _text(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return str(value).lower()
    return repr(value) if isinstance(value, float) else str(value)


def _learner_class(kind: PolicyKind):
    if kind is PolicyKind.BASELINE:
        from learch.learn.baseline import BehaviourCloning

        return BehaviourCloning
    from learch.learn.learner import Learch

    return Learch


def learner_keywords(kind: PolicyKind = PolicyKind.LEARCH) -> tuple[str, ...]:
    """The options a spec of ``kind`` may set: its learner's keywords but those the spec sets
    itself (N and the safety)."""
    if kind is PolicyKind.DEMONSTRATOR:
        return ()
    parameters = inspect.signature(_learner_class(kind)).parameters.values()
    return tuple(p.name for p in parameters if p.name not in ("n_steps", "safety")
                 and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY))


def _check_options(spec: PolicySpec) -> None:
    if not spec.options:
        return
    known = learner_keywords(spec.kind)
    for key, value in spec.options:
        if key not in known:
            where = f"the {spec.kind.value} policy takes none" if not known else \
                f"it takes {', '.join(known)}"
            raise SpecError(f"policy {spec.kind.value}: {key}: not a learner option ({where}; "
                            "N and the safety are settings of the spec)")
        if not isinstance(value, (str, int, float, bool, type(None))):
            raise SpecError(f"policy {spec.kind.value}: {key}: expected a number or text, "
                            f"got {value!r}")


PAPER = PolicySpec(PolicyKind.LEARCH, n=5, safety="off")
"""The paper's method: N = 5, the step-indexed cost, the default features, the plain argmin."""
SAFE = PolicySpec(PolicyKind.LEARCH, n=5, safety="shield",
                  options={"cost": "shared", "feature_set": ROUTE_TURN})
"""The configuration chosen on validation starts and waypoints of the training worlds for
collision- and freezing-free navigation (:mod:`learch.repro.beyond_run`, docs/results/RESULTS.md,
"Beyond the paper"): the step-shared cost, the route-aware goal sign and the turn feature,
acting under the shield."""
SAFE_ADAPTIVE = PolicySpec(PolicyKind.ADAPTIVE, n=5, low=1, safety="shield", rule="progress",
                           options=SAFE.options)
""":data:`SAFE`'s models for N = 1 and 5 with N chosen online by the ``progress`` escape (its
patience chosen on the same validation data)."""
PRESETS: dict[str, PolicySpec] = {"paper": PAPER, "safe": SAFE, "safe-adaptive": SAFE_ADAPTIVE}
"""The named presets :meth:`PolicySpec.parse` reads."""


# --------------------------------------------------------------------------------------------
# The built policies


@dataclasses.dataclass(frozen=True)
class LearchPolicy:
    """A LEARCH model acting and planning with ``safety`` (``None``: the model's own); equal to
    another over the same model object."""

    model: Any = dataclasses.field(hash=False, compare=False)
    safety: str | None = None
    n: int = 1

    name = "learch"

    def act(self, world: World) -> str:
        return act_with(self.model, world, self.safety)

    def plan(self, world: World):
        return self.model.plan(world, safety=self.safety)

    @property
    def models(self) -> dict[int, Any]:
        return {self.n: self.model}

    def __eq__(self, other) -> bool:
        return (type(other) is LearchPolicy and other.model is self.model
                and (other.safety, other.n) == (self.safety, self.n))

    def __hash__(self) -> int:
        return hash((id(self.model), self.safety, self.n))


class Adaptive(AdaptivePolicy):
    """:class:`~learch.learn.adaptive.AdaptivePolicy` that also shows the plan it carries out
    next; equal to another with the same rule over the same model objects."""

    def plan(self, world: World):
        """The plan of the model that will act at ``world``; a commitment of the escape is
        drawn as the commands it will carry out."""
        n, committed = self.preview(world)
        plan = self.models[n].plan(world, safety=self.safety)
        return dataclasses.replace(plan, commands=committed) if committed else plan

    def _key(self) -> tuple:
        return (self.low, self.high, self.patience, self.safety, self.escape)

    def __eq__(self, other) -> bool:
        return (type(other) is Adaptive and self._key() == other._key()
                and all(self.models[n] is other.models[n] for n in (self.low, self.high)))

    def __hash__(self) -> int:
        return hash((self._key(), id(self.models[self.high])))


Models = Mapping[int, Any] | Callable[[int], Any]


def _model(spec: PolicySpec, n: int, models: Models | None, demos) -> Any:
    """The model for N = ``n``: from ``models``, else trained on ``demos``."""
    if models is not None:
        model = models.get(n) if isinstance(models, Mapping) else models(n)
        if model is not None:
            return model
        if demos is None:
            raise MissingModel(f"policy {spec.label}: no model for N={n}")
    if demos is None:
        raise MissingModel(f"policy {spec.label}: give models or demonstrations to train on")
    params = dict(spec.options)
    if spec.kind is not PolicyKind.BASELINE:
        params["n_steps"] = n
    return _learner_class(spec.kind)(**params).fit(demos)


def act_with(model, world: World, safety: str | None) -> str:
    """``model``'s command at ``world`` acting with ``safety`` (``None``: as trained)."""
    return model.act(world) if safety is None else model.act(world, safety=safety)


def _build_learch(spec: PolicySpec, models, demos):
    model = _model(spec, spec.n, models, demos)
    return model if spec.safety is None else LearchPolicy(model, spec.safety, spec.n)


def _build_adaptive(spec: PolicySpec, models, demos):
    if spec.low is not None:
        steps = spec.horizons
    elif isinstance(models, Mapping):
        steps = tuple(sorted(models))
        if len(steps) < 2:
            raise MissingModel(f"policy {spec.label}: needs LEARCH models for at least two "
                               f"values of N (got N={list(steps) or 'none'})")
    elif models is None and demos is not None:
        steps = ADAPTIVE_STEPS
    else:
        raise MissingModel(f"policy {spec.label}: name its N (adaptive:1/5) or give a mapping "
                           "of models")
    chosen = {n: _model(spec, n, models, demos) for n in steps}
    if spec.low is None and isinstance(models, Mapping):
        chosen = {**models, **chosen}
    return Adaptive(chosen, low=min(steps), high=max(steps), patience=spec.patience,
                            safety=spec.safety, escape=spec.rule)


def _build_baseline(spec: PolicySpec, models, demos):
    return _model(spec, 1, models, demos)


def _build_demonstrator(spec: PolicySpec, models, demos):
    from learch.expert.demonstrator import Demonstrator

    return Demonstrator(spec.style)


_BUILDERS: dict[PolicyKind, Callable] = {
    PolicyKind.LEARCH: _build_learch,
    PolicyKind.ADAPTIVE: _build_adaptive,
    PolicyKind.BASELINE: _build_baseline,
    PolicyKind.DEMONSTRATOR: _build_demonstrator,
}


def build(spec: PolicySpec | str, models: Models | None = None, demos=None) -> Policy:
    """The policy ``spec`` names (a spec or its text), from ``models`` (N -> fitted model, or a
    function of N giving ``None`` for an N not trained) or trained on ``demos`` (the
    demonstrator needs neither). :class:`MissingModel` when a model is missing."""
    if not isinstance(spec, PolicySpec):
        spec = PolicySpec.parse(spec)
    return _BUILDERS[spec.kind](spec, models, demos)


__all__ = [
    "ADAPTIVE_STEPS", "Adaptive", "PAPER", "PRESETS", "ROUTE_TURN", "SAFE", "SAFE_ADAPTIVE", "SAFETIES",
    "LearchPolicy", "MissingModel", "act_with", "Planner", "Policy", "PolicyKind", "PolicySpec", "SpecError",
    "build", "learner_keywords",
]
