"""Models published to every browser tab, safe to act with from several threads at once
(docs/design.md §6).

The trainer publishes one snapshot per model (:meth:`learch_app.trainer.Trainer.snapshot`); every
tab's Compare and Correct, their help checks and the trainer's own correction goal act with
it, each on its own thread. ``Learch.act`` and ``Learch.plan`` fill caches inside the model
(featurizers, memoised agent layers) as they go: :func:`shared` gives the snapshot a lock of
its own that every ``act`` and ``plan`` runs under. The snapshot stays an instance of its
class (``isinstance(snapshot, Learch)`` holds, its files and parameters are the model's), and
a deep copy of it (to train on) is a plain model again, with no lock.
"""

from __future__ import annotations

import copy
import threading
from typing import TypeVar

T = TypeVar("T")
LOCKED = ("act", "plan")
"""The methods that run under the snapshot's lock (those its class has)."""
_LOCK = "_share_lock"
_CLASSES: dict[type, type] = {}
_CLASSES_LOCK = threading.Lock()


def _lock_of(model) -> threading.RLock:
    # setdefault is one step for the interpreter: two threads get the same lock
    return model.__dict__.setdefault(_LOCK, threading.RLock())


def _locked(name: str):
    def method(self, *args, **kwargs):
        with _lock_of(self):
            return getattr(_BASE_OF[type(self)], name)(self, *args, **kwargs)

    method.__name__ = name
    method.__doc__ = f"``{name}`` under the snapshot's lock (:mod:`learch_app.sharing`)."
    return method


def _deepcopy(self, memo):
    """A copy to train on: the model's own class, its state copied, no lock."""
    base = _BASE_OF[type(self)]
    twin = base.__new__(base)
    memo[id(self)] = twin
    for key, value in self.__dict__.items():
        if key != _LOCK:
            twin.__dict__[key] = copy.deepcopy(value, memo)
    return twin


_BASE_OF: dict[type, type] = {}
"""The class each shared class was made from."""


def _shared_class(base: type) -> type:
    with _CLASSES_LOCK:
        cls = _CLASSES.get(base)
        if cls is None:
            body = {name: _locked(name) for name in LOCKED if callable(getattr(base, name, None))}
            body.update(__deepcopy__=_deepcopy, __module__=base.__module__,
                        __qualname__=base.__qualname__, __doc__=base.__doc__)
            cls = type(base.__name__, (base,), body)
            _BASE_OF[cls] = base
            _CLASSES[base] = cls
        return cls


def is_shared(model) -> bool:
    return type(model) in _BASE_OF


def shared(model: T) -> T:
    """``model`` itself, made safe to share: its ``act`` and ``plan`` run under its own lock
    from now on (``None`` stays ``None``). Give it to other threads only after this call."""
    if model is None or is_shared(model):
        return model
    _lock_of(model)
    model.__class__ = _shared_class(type(model))
    return model
