"""Run a task over many keys, in this process, in local processes (joblib) or on a Dask cluster.

A task is a module-level function ``task(job, key)`` of plain data: ``job`` holds what every
key shares (dicts, lists, strings, numbers), a key is a tuple of strings and integers naming one
unit of work, and the result is plain data again. Every executor gets the same arguments for a
key and hands back ``(key, result)`` in whatever order the tasks finish; :meth:`Runner.run`
collects the results by key and returns them in the order of the keys given, so the outcome
never depends on that order. What travels to a worker is the task function by name (the worker
imports it from its own installed learch-nav) and plain data; a worker first checks that it
runs the same versions of learch-nav, numpy and scikit-learn as the process that started the
run (:func:`check_environment`), because the numbers are reproducible for one set of versions.

joblib and ``dask.distributed`` are imported only when local processes or a cluster are asked
for. Tasks that need the results of others are added while a batch runs, ahead of those still
waiting (:meth:`Runner.run`'s ``then``); one :class:`Runner` can also run several batches on
the same processes or cluster (``with Runner(jobs=2) as runner: ...``).
"""

from __future__ import annotations

import collections
import logging
import threading
from typing import Any, Callable, Hashable, Iterable, Iterator

from learch.core.errors import UserError

logger = logging.getLogger(__name__)

CONNECT_TIMEOUT = "10s"
"""How long to wait for a cluster's scheduler to answer."""

INSTALL_HINT = "pip install 'learch-nav[cluster]' (or: pip install \"dask[distributed]\")"

Task = Callable[[Any, Any], Any]
"""``task(job, key) -> result``, a module-level function of plain data."""

Then = Callable[[Hashable, dict], Iterable[Hashable]]
"""``then(key, results) -> keys``: the keys to run once the task ``key`` is done."""


def environment() -> dict[str, str]:
    """The versions a task's numbers depend on; every worker must run the same."""
    import numpy
    import sklearn

    import learch

    return {"learch-nav": learch.__version__, "numpy": numpy.__version__,
            "scikit-learn": sklearn.__version__}


def check_environment(expected: dict[str, str], whose: str = "the run's") -> None:
    """Refuse to run a task where the versions differ from those the run started with
    (``whose``: how the message names the run, e.g. ``the sweep's``)."""
    here = environment()
    differ = [f"{name} {here.get(name)} ({whose}: {version})"
              for name, version in expected.items() if here.get(name) != version]
    if differ:
        raise UserError(f"this worker runs {', '.join(differ)}: install the same versions on "
                        "every worker")


def keyed(task: Task, expected: dict[str, str], job: Any, key: Hashable) -> tuple[Hashable, Any]:
    """What a worker runs for one key: check the versions, run the task, return its key too."""
    check_environment(expected)
    return key, task(job, key)


def parse_cluster(text: str) -> tuple[str, int | str]:
    """``("local", K)`` for ``local:K``; otherwise ``("address", text)``."""
    if text.startswith("local:") or text == "local":
        count = text.partition(":")[2]
        if not count.isdigit() or int(count) < 1:
            raise UserError(f"--cluster: expected local:K with K a number of workers >= 1, "
                            f"got {text!r}")
        return "local", int(count)
    if not text.strip():
        raise UserError("--cluster: expected a scheduler address (tcp://HOST:8786) or local:K")
    return "address", text


def describe(jobs: int | None, cluster: str | None) -> str:
    """Where the tasks run, for a command's first line."""
    if cluster is not None:
        kind, value = parse_cluster(cluster)
        if kind == "local":
            return f"a local Dask cluster of {value} worker processes"
        return f"the Dask cluster at {value}"
    if jobs is not None:
        return f"{jobs} local processes"
    return "this process"


class Runner:
    """Runs tasks serially (neither argument), in ``jobs`` local processes (joblib) or on the
    Dask ``cluster`` (a scheduler address, or ``local:K`` for a cluster of K worker processes
    started here and closed on leaving the ``with`` block)."""

    def __init__(self, *, jobs: int | None = None, cluster: str | None = None):
        if jobs is not None and cluster is not None:
            raise ValueError("give jobs or cluster, not both")
        if jobs is not None and jobs < 1:
            raise UserError(f"--jobs: must be at least 1, got {jobs}")
        if cluster is not None:
            parse_cluster(cluster)
        self.jobs, self.cluster = jobs, cluster
        self._parallel = self._client = self._local = None
        self._open = False

    def __enter__(self) -> "Runner":
        if self.cluster is not None:
            self._connect()
        elif self.jobs is not None:
            try:
                from joblib import Parallel
            except ImportError:
                raise UserError(f"--jobs needs joblib: {INSTALL_HINT}") from None
            self._parallel = Parallel(n_jobs=self.jobs, return_as="generator_unordered",
                                      pre_dispatch="n_jobs", batch_size=1)
            self._parallel.__enter__()
        self._open = True
        return self

    def __exit__(self, *exc) -> None:
        try:
            if self._parallel is not None:
                self._parallel.__exit__(*exc)
            if self._client is not None:
                self._client.close()
        finally:
            if self._local is not None:
                self._local.close()
            self._parallel = self._client = self._local = None
            self._open = False

    def run(self, task: Task, job: Any, keys: Iterable[Hashable], *,
            done: Callable[[Hashable], None] | None = None,
            then: Then | None = None) -> dict[Hashable, Any]:
        """``task(job, key)`` for every key; the results by key.

        Tasks start in the order of ``keys``. ``done(key)`` is called as each task finishes
        (in the order they finish). ``then(key, results)``, called next with the results so
        far, returns further keys to run (none: an empty list): they go before the keys still
        waiting, so tasks that need others start as soon as those are done. The results come
        in the order of ``keys``, then the added keys in the order ``then`` returned them.
        """
        if not self._open:
            raise RuntimeError("open the Runner first: with Runner(...) as runner: runner.run(...)")
        order = list(keys)
        seen = set(order)
        if len(seen) != len(order):
            raise ValueError("keys must be distinct")
        waiting, lock = collections.deque(order), threading.Lock()
        results: dict[Hashable, Any] = {}
        for key, result in self._finished(task, job, waiting, lock):
            results[key] = result
            if done is not None:
                done(key)
            added = list(then(key, results)) if then is not None else []
            for new in added:
                if new in seen:
                    raise ValueError(f"key {new!r} was given already")
                seen.add(new)
            order += added
            with lock:
                waiting.extendleft(reversed(added))
        missing = [key for key in order if key not in results]
        if missing:
            raise RuntimeError(f"{len(missing)} tasks returned no result, e.g. {missing[0]}")
        return {key: results[key] for key in order}

    def _finished(self, task: Task, job: Any, waiting: collections.deque,
                  lock: threading.Lock) -> Iterator[tuple[Hashable, Any]]:
        """``(key, result)`` as tasks finish, taking keys from the front of ``waiting``, which
        the caller may extend at the front while this runs (under ``lock``)."""
        expected = environment()

        def take() -> Iterator[Hashable]:
            while True:
                with lock:
                    if not waiting:
                        return
                    key = waiting.popleft()
                yield key

        if self._client is not None:
            yield from self._dask(task, job, take, expected)
        elif self._parallel is not None:
            from joblib import delayed

            # joblib reads the tasks lazily, one as each finishes; a key added after the
            # reader found none waiting starts with the next call.
            while waiting:
                yield from self._parallel(delayed(keyed)(task, expected, job, key)
                                          for key in take())
        else:
            for key in take():
                yield keyed(task, expected, job, key)

    def _dask(self, task: Task, job: Any, take: Callable[[], Iterator[Hashable]],
              expected: dict[str, str]) -> Iterator[tuple[Hashable, Any]]:
        from distributed import as_completed

        finished = as_completed(loop=self._client.loop)
        generation = 0
        while True:
            # The scheduler runs higher priorities first: added keys before waiting ones.
            for key in take():
                finished.add(self._client.submit(keyed, task, expected, job, key, pure=False,
                                                 priority=generation))
            generation += 1
            if finished.is_empty():
                return
            yield next(finished).result()

    def _connect(self) -> None:
        kind, value = parse_cluster(self.cluster)
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise UserError(f"--cluster needs dask.distributed: {INSTALL_HINT}") from None
        if kind == "local":
            self._local = LocalCluster(n_workers=value, processes=True, threads_per_worker=1,
                                       host="127.0.0.1", dashboard_address=None,
                                       silence_logs=logging.ERROR)
        try:
            self._client = Client(self._local or value, timeout=CONNECT_TIMEOUT)
        except (OSError, ValueError) as error:
            if self._local is not None:
                self._local.close()
                self._local = None
            first = str(error).splitlines()[0] if str(error) else type(error).__name__
            raise UserError(f"--cluster: cannot reach the scheduler at {value}: {first}") from None
        logger.info("running on %s (%d workers)", self._client.scheduler.address,
                    len(self._client.scheduler_info().get("workers", {})))


def run_tasks(task: Task, job: Any, keys: Iterable[Hashable], *, jobs: int | None = None,
              cluster: str | None = None, done: Callable[[Hashable], None] | None = None,
              then: Then | None = None) -> dict[Hashable, Any]:
    """One batch of tasks (:meth:`Runner.run`) on a :class:`Runner` opened and closed for it."""
    with Runner(jobs=jobs, cluster=cluster) as runner:
        return runner.run(task, job, keys, done=done, then=then)
