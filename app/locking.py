"""One lock per object: viser runs callbacks in a thread pool, and the replay ticker and the
trainer run in threads of their own."""

from __future__ import annotations

import functools


def locked(method):
    """Run a method under the instance's ``_lock`` (a re-entrant lock)."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)

    return wrapper
