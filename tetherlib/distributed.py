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

``dask`` and ``distributed`` (the ``distributed`` extra: ``pip install 'tetherlib[distributed]'``) are
imported here only, and only when a scheduler is given: ``import tetherlib`` neither needs nor loads
them, and without them a sweep given a scheduler fails with a one-line ``ImportError`` that says so.
"""

import contextlib
import os
import sys

_FORMS = "None, 'local:N' (N worker processes), an address 'tcp://host:port' or a distributed.Client"
MAX_LOCAL_WORKERS = 1024
LOCAL_QUIET = {"dashboard_address": None, "scheduler_kwargs": {"dashboard_address": "127.0.0.1:0"}}
"""LocalCluster options: no dashboard, and the scheduler's small HTTP server on a free local port
(its default, 8787, clashes with any other cluster on the machine)."""


def _distributed():
    try:
        import distributed
    except ImportError as error:
        raise ImportError("a scheduler needs dask and distributed: pip install 'tetherlib[distributed]'") from error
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
            check_spawnable()
            return
        scheme, _, rest = scheduler.partition("://")
        if scheme and rest and scheme.isidentifier():
            return
        raise ValueError(f"scheduler must be {_FORMS}, got {scheduler!r}")
    if not isinstance(scheduler, _distributed().Client):
        raise ValueError(f"scheduler must be {_FORMS}, got a {type(scheduler).__name__}")


SPAWN_HINT = ("scheduler 'local:N' starts worker processes, which import the main script again: run it from "
              "a script file whose work is under `if __name__ == \"__main__\":` (not from standard input)")


def check_spawnable():
    """A one-line ``ValueError`` if worker processes cannot be spawned from this program (checked before work).

    ``multiprocessing``'s spawn start method (which Dask's nanny uses) runs the main module again in
    every worker: a program read from standard input (``python - <<EOF``) has no file to run, and a script
    without a ``__main__`` guard would start a cluster inside each worker.
    """
    import multiprocessing

    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    spec_name = getattr(getattr(main, "__spec__", None), "name", None) or ""
    if spec_name == "__main__" or spec_name.endswith(".__main__"):
        return  # `python -m package`: spawn does not run a package's __main__ again (multiprocessing.spawn)
    if path is not None and (path.startswith("<") or not os.path.exists(path)):
        raise ValueError(SPAWN_HINT)
    if multiprocessing.parent_process() is not None and getattr(main, "__name__", "") == "__mp_main__":
        raise ValueError(SPAWN_HINT)
    if path is not None and _outside_main_guard(path):
        raise ValueError(SPAWN_HINT)


def _outside_main_guard(path):
    """Whether the main script's module-level code calls us outside an ``if __name__ == "__main__":`` block."""
    import ast
    import inspect

    frame = inspect.currentframe()
    # The module-level frame of the main script itself (not a notebook cell, whose code has another file name).
    while frame is not None and not (frame.f_code.co_name == "<module>" and frame.f_globals.get("__name__") == "__main__"
                                     and os.path.abspath(frame.f_code.co_filename) == os.path.abspath(path)):
        frame = frame.f_back
    if frame is None:
        return False
    try:
        with open(path, encoding="utf-8") as source:
            tree = ast.parse(source.read())
    except (OSError, SyntaxError, ValueError, UnicodeDecodeError):
        return False

    def is_main_test(test):
        if not (isinstance(test, ast.Compare) and len(test.comparators) == 1 and isinstance(test.ops[0], ast.Eq)):
            return False
        sides = [test.left, test.comparators[0]]
        names = [side.id for side in sides if isinstance(side, ast.Name)]
        constants = [side.value for side in sides if isinstance(side, ast.Constant)]
        return names == ["__name__"] and constants == ["__main__"]

    line = frame.f_lineno
    return not any(isinstance(node, ast.If) and is_main_test(node.test) and node.lineno <= line <= node.end_lineno
                   for node in tree.body)


@contextlib.contextmanager
def _workers_ignore_ctrl_c():
    """Spawn the workers with SIGINT ignored (inherited through exec): Ctrl-C reaches the whole process group,
    and the workers would each print a ``KeyboardInterrupt`` traceback; this process shuts them down instead."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _stop_quietly(cluster):
    """After Ctrl-C: kill the worker processes (busy in a kernel, they would not answer for seconds, and log
    the closed connections) and silence Dask's shutdown logging; the caller then closes the cluster."""
    import logging
    import signal

    for name in ("distributed", "tornado"):
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    for nanny in list(getattr(cluster, "workers", {}).values()):
        pid = getattr(nanny, "pid", None)
        if pid:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)


@contextlib.contextmanager
def connect(scheduler, timeout=3.0):
    """A ``distributed.Client`` for ``scheduler`` (a LocalCluster started for ``"local:N"``), closed afterwards
    unless it was given.  An address that does not answer within ``timeout`` seconds is a one-line
    ``ConnectionError``."""
    distributed = _distributed()
    if isinstance(scheduler, distributed.Client):
        yield scheduler
        return
    if scheduler.startswith("local:"):
        import numba

        check_spawnable()
        count = _local_workers(scheduler)
        threads = max(1, numba.config.NUMBA_NUM_THREADS // count)
        try:
            with _workers_ignore_ctrl_c():
                cluster = distributed.LocalCluster(n_workers=count, threads_per_worker=1, processes=True, env={
                    "NUMBA_NUM_THREADS": str(threads)}, **LOCAL_QUIET)
        except RuntimeError as error:  # "Nanny failed to start" and the like
            raise ValueError(f"{SPAWN_HINT} ({' '.join(str(error).split())[:120]})") from None
        with cluster, distributed.Client(cluster) as client:
            try:
                yield client
            except KeyboardInterrupt:
                _stop_quietly(cluster)
                raise
        return
    try:
        client = distributed.Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError) as error:
        reason = " ".join(str(error).split())[:160]
        detail = "" if not reason or "Timed out" in reason else f" ({reason})"
        raise ConnectionError(f"scheduler {scheduler!r} did not answer within scheduler_timeout={timeout:g} s"
                              f"{detail}") from None
    with client:
        yield client


def _drop_cancel_noise(record):
    """False for the error distributed's ``sync`` logs when Ctrl-C interrupts it (its ``cancel`` callback reads an
    unbound variable: a known wart, harmless since the interrupt goes on to close the client)."""
    return "sync.<locals>.cancel" not in record.getMessage()


def run_tasks(scheduler, function, iterables, on_result, names=None, timeout=3.0, **kwargs):
    """``function(*args, **kwargs)`` for every ``args`` of ``zip(*iterables)`` on the cluster of ``scheduler``.

    ``on_result(i, value)`` runs in this process as each task finishes (in the order
    they finish, ``i`` the task's index); ``names`` are the tasks' Dask keys (unique).
    A task's exception is raised here; the tasks not yet finished are then cancelled.  ``timeout``:
    seconds to wait for a scheduler address (:func:`connect`).
    """
    import logging

    distributed = _distributed()
    logging.getLogger("tornado.application").addFilter(_drop_cancel_noise)
    with connect(scheduler, timeout) as client:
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
