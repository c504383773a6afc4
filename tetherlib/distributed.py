"""Sweeps on a Dask cluster: where the chunks of :func:`tetherlib.sweep` run when a ``scheduler`` is given.

``scheduler`` is one of

* ``"local:N"`` — a ``distributed.LocalCluster`` of N worker processes on this
  machine (one task at a time each; numba's prange in a worker gets
  ``NUMBA_NUM_THREADS // N`` threads), started for the call and closed after it;
* an address such as ``"tcp://host:8786"`` (any scheme distributed knows) — a
  running scheduler: ``dask scheduler`` plus ``dask worker`` processes, or a
  cluster from dask-jobqueue (SLURM, PBS, ...); see the README;
* a ``distributed.Client`` — used as it is and left open.

Every chunk is one task.  Results come back to the calling process in the order
they finish, and the caller writes each to its cache at once: the workers need
the same tetherlib installed, not a shared file system.  A worker loads the
kernels from numba's on-disk cache (set ``NUMBA_CACHE_DIR`` where the package is
read-only) or compiles them once.

``dask`` and ``distributed`` are imported here only, and only when a scheduler is
given: ``import tetherlib`` neither needs nor loads them.
"""

import contextlib

_FORMS = "None, 'local:N' (N worker processes), an address 'tcp://host:port' or a distributed.Client"
MAX_LOCAL_WORKERS = 1024
LOCAL_QUIET = {"dashboard_address": None, "scheduler_kwargs": {"dashboard_address": "127.0.0.1:0"}}
"""LocalCluster options: no dashboard, and the scheduler's small HTTP server on a free local port
(its default, 8787, clashes with any other cluster on the machine)."""


def _distributed():
    try:
        import distributed
    except ImportError as error:
        raise ImportError("a scheduler needs the packages dask and distributed "
                          "(pip install dask distributed)") from error
    return distributed


def _local_workers(scheduler):
    text = scheduler[len("local:"):]
    count = int(text) if text.isdigit() else 0
    if not 1 <= count <= MAX_LOCAL_WORKERS:
        raise ValueError(f"scheduler 'local:N' needs a whole number of workers N in [1, {MAX_LOCAL_WORKERS}], "
                         f"got {scheduler!r}")
    return count


def check_scheduler(scheduler):
    """Raise a one-line ``ValueError`` unless ``scheduler`` is one of the accepted forms (starts nothing)."""
    if scheduler is None:
        return
    if isinstance(scheduler, str):
        if scheduler.startswith("local:"):
            _local_workers(scheduler)
            return
        scheme, _, rest = scheduler.partition("://")
        if scheme and rest and scheme.isidentifier():
            return
        raise ValueError(f"scheduler must be {_FORMS}, got {scheduler!r}")
    if not isinstance(scheduler, _distributed().Client):
        raise ValueError(f"scheduler must be {_FORMS}, got a {type(scheduler).__name__}")


@contextlib.contextmanager
def connect(scheduler):
    """A ``distributed.Client`` for ``scheduler`` (a LocalCluster started for ``"local:N"``), closed afterwards
    unless it was given."""
    distributed = _distributed()
    if isinstance(scheduler, distributed.Client):
        yield scheduler
        return
    if scheduler.startswith("local:"):
        import numba

        count = _local_workers(scheduler)
        threads = max(1, numba.config.NUMBA_NUM_THREADS // count)
        with distributed.LocalCluster(n_workers=count, threads_per_worker=1, processes=True, env={
                "NUMBA_NUM_THREADS": str(threads)}, **LOCAL_QUIET) as cluster:
            with distributed.Client(cluster) as client:
                yield client
        return
    with distributed.Client(scheduler) as client:
        yield client


def run_tasks(scheduler, function, iterables, on_result, names=None, **kwargs):
    """``function(*args, **kwargs)`` for every ``args`` of ``zip(*iterables)`` on the cluster of ``scheduler``.

    ``on_result(i, value)`` runs in this process as each task finishes (in the order
    they finish, ``i`` the task's index); ``names`` are the tasks' Dask keys (unique).
    A task's exception is raised here; the tasks not yet finished are then cancelled.
    """
    distributed = _distributed()
    with connect(scheduler) as client:
        futures = client.map(function, *iterables, key=names, **kwargs)
        index = {future.key: i for i, future in enumerate(futures)}
        pending = set(futures)
        try:
            for future in distributed.as_completed(futures):
                on_result(index[future.key], future.result())
                pending.discard(future)
                future.release()
        finally:
            if pending:
                client.cancel(list(pending))
