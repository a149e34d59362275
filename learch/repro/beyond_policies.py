"""Named policy configurations of the "Beyond the paper" experiment, and how to build them.

DESIGN §7. A *config* is a plain dict, so a caller (the reproduction, a test) names the
policies it compares without importing the learner:

* ``"policy": "learch"`` (the default): every other key is a keyword of
  :class:`learch.learn.learner.Learch` (``n_steps``, ``feature_set``, ``n_iter``, and whatever
  acting options the installed learner takes, e.g. ``safety`` or ``cost``), passed through
  ``Learch(**kwargs).fit(demos)``. A key the installed ``Learch`` does not take is a
  :class:`ConfigError` naming it, raised before anything is trained.
* ``"policy": "adaptive"``: N chosen online. ``"steps"`` (default ``[1, 5]``) are the N of its
  models, ``"rule"`` (a dict) the keyword arguments of its rule, and the other keys are Learch
  keywords shared by the models: ``AdaptivePolicy({n: Learch(**kwargs, n_steps=n).fit(demos)
  for n in steps}, **rule)``, ``AdaptivePolicy`` imported from :mod:`learch.learn` when such a
  config is built (so this module imports without it).
* ``"policy": "demonstrator"``: the scripted expert (``"style"``, default ``smooth``), the
  reference row; it ignores the demonstrations.

:func:`make_policy` is the extension point: a new kind of policy is one more branch there.
"""

from __future__ import annotations

import inspect
from typing import Any, Mapping, Sequence

from learch.core.errors import UserError

KINDS = ("learch", "adaptive", "demonstrator")
ADAPTIVE_STEPS = (1, 5)
"""The N of an adaptive policy's models when its config names none."""
_OWN_KEYS = {"learch": {"policy"}, "adaptive": {"policy", "steps", "rule"},
             "demonstrator": {"policy", "style"}}


class ConfigError(UserError):
    """A policy config that cannot be built; the message names the config and the key."""


def learch_keywords() -> tuple[str, ...]:
    """The keyword arguments the installed :class:`~learch.learn.learner.Learch` takes."""
    from learch.learn.learner import Learch

    parameters = inspect.signature(Learch).parameters.values()
    return tuple(p.name for p in parameters
                 if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY))


def policy_kind(config: Mapping[str, Any], label: str = "config") -> str:
    kind = config.get("policy", "learch")
    if kind not in KINDS:
        raise ConfigError(f"{label}: policy: unknown kind {kind!r} (use {', '.join(KINDS)})")
    return kind


def check_config(config: Mapping[str, Any], label: str = "config") -> None:
    """Raise :class:`ConfigError` for a config :func:`make_policy` could not build."""
    if not isinstance(config, Mapping):
        raise ConfigError(f"{label}: expected a mapping of settings, got {type(config).__name__}")
    kind = policy_kind(config, label)
    own = _OWN_KEYS[kind]
    if kind == "demonstrator":
        extra = sorted(set(config) - own)
        if extra:
            raise ConfigError(f"{label}: {extra[0]}: unknown key of a demonstrator config "
                              f"(allowed: {', '.join(sorted(own))})")
        return
    known = learch_keywords()
    for key in config:
        if key not in own and key not in known:
            raise ConfigError(
                f"{label}: {key}: not a keyword of the installed Learch "
                f"(it takes {', '.join(known)}; a {kind} config also takes "
                f"{', '.join(sorted(own))})"
            )
    if kind == "adaptive":
        if "n_steps" in config:
            raise ConfigError(f"{label}: n_steps: an adaptive config gives its models' N as "
                              "'steps'")
        if not isinstance(config.get("rule", {}), Mapping):
            raise ConfigError(f"{label}: rule: expected a mapping of the rule's settings")


def config_steps(config: Mapping[str, Any]) -> int | str | None:
    """What the tables show as N: the learner's ``n_steps``, ``adaptive``, or ``None``."""
    kind = config.get("policy", "learch")
    if kind == "adaptive":
        return "adaptive"
    if kind == "demonstrator":
        return None
    return int(config.get("n_steps", 1))


def learner(config: Mapping[str, Any], label: str = "config"):
    """An unfitted ``Learch`` from a ``learch`` config."""
    from learch.learn.learner import Learch

    check_config(config, label)
    return Learch(**{k: v for k, v in config.items() if k != "policy"})


def make_policy(config: Mapping[str, Any], demos: Sequence, label: str = "config") -> Any:
    """A policy (an object with ``act(world)``) from ``config``, trained on ``demos``."""
    check_config(config, label)
    kind = policy_kind(config, label)
    if kind == "demonstrator":
        from learch.expert.demonstrator import Demonstrator

        return Demonstrator(style=config.get("style", "smooth"))
    if kind == "learch":
        return learner(config, label).fit(demos)
    from learch.learn import AdaptivePolicy  # the adaptive-N policy of DESIGN §7

    shared = {k: v for k, v in config.items() if k not in _OWN_KEYS["adaptive"]}
    models = {int(n): learner({**shared, "n_steps": int(n)}, label).fit(demos)
              for n in config.get("steps", ADAPTIVE_STEPS)}
    return AdaptivePolicy(models, **dict(config.get("rule", {})))


__all__ = [
    "ADAPTIVE_STEPS", "KINDS", "ConfigError", "check_config", "config_steps", "learch_keywords",
    "learner", "make_policy", "policy_kind",
]
