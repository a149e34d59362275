"""The policies of the "Beyond the paper" experiment, named by :class:`learch.policies.PolicySpec`.

docs/design.md §7. A caller (the reproduction, a test) names the policies it compares as specs (or
their labels, e.g. ``"learch:5,shield,cost=shared"``) and :func:`learch.policies.build` trains
each on a world's demonstrations: a ``learch`` spec one :class:`learch.learn.learner.Learch`
(its ``options`` are the learner's keywords), an ``adaptive`` one a model per N of its
``low/high`` (default 1 and 5) with the same options, a ``demonstrator`` one the scripted
expert, the reference row, which ignores the demonstrations. A spec that names no policy (an
unknown kind, a keyword the installed ``Learch`` does not take) is a :class:`ConfigError`
naming the row and the part, raised before anything is trained.
"""

from __future__ import annotations

from typing import Any, Sequence

from learch.policies import PolicyKind, PolicySpec, SpecError, build

ConfigError = SpecError
"""A row's policy that cannot be built; the message names the row and the part."""


def as_spec(config: PolicySpec | str, label: str = "config") -> PolicySpec:
    """``config`` as a spec (a label is parsed), :class:`ConfigError` naming ``label``."""
    if isinstance(config, PolicySpec):
        return config
    if not isinstance(config, str):
        raise ConfigError(f"{label}: expected a policy spec or its label, got "
                          f"{type(config).__name__}")
    try:
        return PolicySpec.parse(config)
    except SpecError as error:
        raise ConfigError(f"{label}: {error}") from None


def config_steps(spec: PolicySpec) -> int | str | None:
    """What the tables show as N: the learner's N, ``adaptive``, or ``None``."""
    if spec.kind is PolicyKind.ADAPTIVE:
        return "adaptive"
    if spec.kind is PolicyKind.DEMONSTRATOR:
        return None
    return spec.n or 1


def make_policy(spec: PolicySpec | str, demos: Sequence, label: str = "config") -> Any:
    """The policy of ``spec`` (an object with ``act(world)``), trained on ``demos``."""
    return build(as_spec(spec, label), demos=demos)


__all__ = ["ConfigError", "as_spec", "config_steps", "make_policy"]
