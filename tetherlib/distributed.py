"""Sweeps on a Dask cluster: where the chunks of :func:`tetherlib.sweep` run when a ``scheduler`` is given.

``scheduler`` is one of

* ``"local:N"`` — a ``distributed.LocalCluster`` of N worker processes on this
  machine (one task at a time each; numba's prange in a worker gets
  ``NUMBA_NUM_THREADS // N`` threads), started for the call and closed after it;
* an address ``"scheme://host:port"`` such as ``"tcp://host:8786"`` — a running
  scheduler: ``dask scheduler`` plus ``dask worker`` processes, or a cluster from
  dask-jobqueue (SLURM, PBS, ...); see docs/distributed.md.  Schemes: tcp, tls (with Dask's
  TLS settings), ws, wss, and ucx with the package distributed-ucxx; checked whole
  before any work (:func:`parse_address`), even when every chunk is in the cache;
* a ``distributed.Client`` — used as it is and left open.

Nothing waits forever, and the cluster's failures are one line each: an address
must complete Dask's handshake within ``scheduler_timeout`` (an HTTP server, such
as Dask's dashboard, or a port that accepts and says nothing, is a
``ConnectionError``); a scheduler lost mid-sweep, a cluster without a worker for
:data:`NO_WORKERS_TIMEOUT` seconds, and a chunk whose workers keep dying are a
``ConnectionError`` that says how many chunks had finished (with the cache on,
those are kept: the same call resumes).  SIGTERM during a ``"local:N"`` sweep closes the
cluster, then ends the process by SIGTERM as before.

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
import re
import sys

_FORMS = "None, 'local:N' (N worker processes), an address 'tcp://host:port' or a distributed.Client"
ADDRESS_FORMS = "'local:N' (N worker processes here) or an address tcp://host:port (or tls://, ws://, wss://)"
"""The string forms ``scheduler`` takes (no bare word 'scheduler' in it: the CLI turns that into ``--scheduler``)."""
TCP_SCHEMES = ("tcp", "tls", "ws", "wss")
"""Dask's protocols over TCP that are supported here: ``scheme://host:port``."""
UCX_SCHEMES = ("ucx", "ucxx")
"""UCX (``ucx://host:port``): supported when the package distributed-ucxx is installed."""
MAX_LOCAL_WORKERS = 1024
LOCAL_QUIET = {"dashboard_address": None, "scheduler_kwargs": {"dashboard_address": "127.0.0.1:0"}}
"""LocalCluster options: no dashboard, and the scheduler's small HTTP server on a free local port
(its default, 8787, clashes with any other cluster on the machine)."""
NO_WORKERS_TIMEOUT = 60.0
"""Seconds a sweep waits while its cluster has no worker before it stops with one line (the chunks
finished so far are kept).  Dask's own setting ``distributed.scheduler.no-workers-timeout``
(``DASK_DISTRIBUTED__SCHEDULER__NO_WORKERS_TIMEOUT``), when set, takes its place; with a
``distributed.Client`` passed in (a cluster that may scale from zero) only that setting applies."""
POLL_INTERVAL = 1.0
"""Seconds between two looks at the cluster's workers while no chunk finishes."""
_HOST = re.compile(r"[A-Za-z0-9_.-]+|\[[0-9A-Fa-f:.]+(%[A-Za-z0-9_.-]+)?\]")
_PORT = re.compile(r"[0-9]+")
_ORIGIN = {}
"""id(client) → the ``scheduler`` string it was connected for (the clients :func:`connect` made)."""


def _distributed():
    try:
        import distributed
    except ImportError as error:
        raise ImportError("a scheduler needs dask and distributed: pip install 'tetherlib[distributed]'") from error
    return distributed


def _shown(text, limit=80):
    """``repr(text)``, shortened for a one-line message."""
    shown = repr(text)
    return shown if len(shown) <= limit else f"{shown[:limit - 20]}...' ({len(text)} characters)"


def _local_workers(scheduler):
    text = scheduler[len("local:"):]
    count = int(text) if text.isascii() and text.isdigit() else 0
    if not 1 <= count <= MAX_LOCAL_WORKERS:
        raise ValueError(f"scheduler 'local:N' needs a whole number of workers N in [1, {MAX_LOCAL_WORKERS}], "
                         f"got {_shown(scheduler)}")
    return count


def _ucx_installed():
    import importlib.util

    return importlib.util.find_spec("distributed_ucxx") is not None


def parse_address(scheduler):
    """``(scheme, host, port)`` of a scheduler address ``scheme://host:port``, or a one-line ``ValueError``
    that names ``scheduler``, says what was wrong with it and which forms are accepted.

    Schemes: tcp, tls, ws and wss (Dask's protocols over TCP), ucx and ucxx when the package
    distributed-ucxx is installed, and inproc only for an address of this very process
    (``inproc://IP/PID/N``: Dask's addresses inside one process; the port is then None).  ``host`` is a
    name, an IPv4 address or an IPv6 address in brackets; ``port`` a whole number in [1, 65535].
    """
    shown = _shown(scheduler)
    scheme, separator, location = scheduler.partition("://")
    if not separator:
        hint = f": did you mean 'tcp://{scheduler}'?" if re.fullmatch(r"[A-Za-z0-9_.-]+:[0-9]+", scheduler) else ""
        raise ValueError(f"scheduler must be {ADDRESS_FORMS}, got {shown}{hint}")
    scheme = scheme.lower()
    if scheme == "inproc":
        parts = location.split("/")
        if len(parts) == 3 and parts[1] == str(os.getpid()) and parts[2].isascii() and parts[2].isdigit():
            return scheme, parts[0], None
        raise ValueError(f"scheduler {shown}: an inproc:// address exists only inside the Python process that made "
                         f"it (inproc://IP/PID/N, and this process is {os.getpid()}): give that cluster's "
                         "distributed.Client, or an address tcp://host:port")
    if scheme in UCX_SCHEMES and not _ucx_installed():
        raise ValueError(f"scheduler {shown}: the {scheme}:// protocol needs the package distributed-ucxx, "
                         "which is not installed (or use an address tcp://host:port)")
    if scheme not in TCP_SCHEMES + UCX_SCHEMES:
        hint = (" (an http:// address is a web page, such as Dask's dashboard on port 8787; Dask's own "
                "addresses are tcp://host:port, port 8786 by default)" if scheme in ("http", "https") else "")
        raise ValueError(f"scheduler must be {ADDRESS_FORMS}, got {shown}: unknown scheme {scheme[:20]!r}{hint}")
    if location.startswith("["):
        close = location.find("]")
        host, port = location[:close + 1], location[close + 1:]
        port = port[1:] if port.startswith(":") and close > 0 else None
    else:
        host, colon, port = location.rpartition(":")
        if not colon:
            host, port = location, None
        elif ":" in host:
            raise ValueError(f"scheduler {shown}: an IPv6 address goes in brackets, as in '{scheme}://[::1]:8786'")
    if not _HOST.fullmatch(host):
        raise ValueError(f"scheduler {shown}: the host must be a name or an IP address, got {_shown(host, 40)}")
    if port is None or port == "":
        raise ValueError(f"scheduler {shown} has no port: add one, as in '{scheme}://{host}:8786' "
                         "(Dask's default port)")
    if not (_PORT.fullmatch(port) and 1 <= int(port) <= 65535):
        raise ValueError(f"scheduler {shown}: the port must be a whole number in [1, 65535], got {_shown(port, 40)}")
    return scheme, host.strip("[]"), int(port)


def _tls_configured():
    """Whether Dask's configuration names the CA file and client certificate that a tls:// connection needs."""
    try:
        import dask.config
    except ImportError:
        _distributed()  # the one-line ImportError
        raise
    return bool(dask.config.get("distributed.comm.tls.ca-file", None)
                and dask.config.get("distributed.comm.tls.client.cert", None))


TLS_HINT = ("a tls:// address needs Dask's TLS settings, a CA file and a client certificate "
            "(DASK_DISTRIBUTED__COMM__TLS__CA_FILE, DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT and, if the key is "
            "a file of its own, DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY, or the same in Dask's configuration)")


def check_scheduler(scheduler):
    """Raise a one-line ``ValueError`` unless ``scheduler`` is one of the accepted forms (starts nothing).

    Strings are parsed whole (:func:`parse_address`): the check is the same whether the sweep then
    connects or finds every chunk in its cache.
    """
    if scheduler is None:
        return
    if isinstance(scheduler, str):
        if scheduler.startswith("local:"):
            _local_workers(scheduler)
            check_spawnable()
            return
        scheme, _, _ = parse_address(scheduler)
        if scheme == "tls" and not _tls_configured():
            raise ValueError(f"scheduler {_shown(scheduler)}: {TLS_HINT}; they are not set")
        return
    distributed = sys.modules.get("distributed")  # a Client means distributed is imported already
    client_type = getattr(distributed, "Client", None)
    if client_type is None or not isinstance(scheduler, client_type):
        raise ValueError(f"scheduler must be {_FORMS}, got a {type(scheduler).__name__}")
    if scheduler.status in ("closing", "closed"):
        raise ValueError(f"scheduler is a distributed.Client that is {scheduler.status}: give an open one")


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


class _Terminated(BaseException):
    """SIGTERM arrived while a local cluster ran (:func:`_terminate_cleanly`)."""


class _TermGuard:
    """What :func:`_terminate_cleanly` yields: ``arm()`` once the cluster runs, ``disarm()`` before it closes."""

    def __init__(self):
        self.armed = self.received = False

    def handle(self, signum, frame):
        if self.received:
            return
        self.received = True
        if self.armed:
            self.armed = False
            raise _Terminated

    def arm(self):
        self.armed = True
        if self.received:
            self.armed = False
            raise _Terminated

    def disarm(self):
        self.armed = False


@contextlib.contextmanager
def _terminate_cleanly():
    """SIGTERM (a batch system's time limit or ``scancel``, ``timeout``, ``kill``) while a local cluster runs:
    unwind, so that the cluster is closed and its worker processes stopped, then end by SIGTERM as before
    (exit status 143 in a shell).  Killed outright, this process would leave the worker processes'
    semaphores to multiprocessing's resource tracker, which reports them on stderr ("leaked semaphore
    objects") after this process is gone.  A SIGTERM during the cluster's start or close is held until
    it has started or closed.  Left alone outside the main thread, and where the program has a SIGTERM
    handler of its own."""
    import signal
    import threading

    guard = _TermGuard()
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL):
        yield guard  # never receives: arm() and disarm() do nothing
        return
    signal.signal(signal.SIGTERM, guard.handle)
    try:
        yield guard
    except _Terminated:
        pass
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        if guard.received:
            signal.raise_signal(signal.SIGTERM)


def _bounded_client(distributed, address, timeout, **kwargs):
    """``distributed.Client(address, timeout=timeout)`` whose whole start, the Dask handshake and the
    registration included, ends within ``timeout`` seconds (distributed's own ``timeout`` bounds the
    TCP connection and each later step, not the handshake: a server that accepts and never answers as
    Dask does, an HTTP server or a silent listener, would hold it forever)."""

    class Client(distributed.Client):
        def start(self, **start_kwargs):
            if self.status == "newly-created" and not self.asynchronous:
                start_kwargs.setdefault("callback_timeout", timeout)
            try:
                super().start(**start_kwargs)
            except BaseException:
                with contextlib.suppress(Exception):
                    self.close(timeout=min(timeout, 2.0))
                raise

    return Client(address, timeout=timeout, **kwargs)


def _accepts_tcp(host, port, seconds):
    """``(True, '')`` if something accepts a TCP connection at ``host:port`` within ``seconds``, else ``(False,
    why)`` ("Connection refused"): for the message only, once the connection has failed."""
    import socket

    try:
        with socket.create_connection((host, port), timeout=seconds):
            return True, ""
    except TimeoutError:
        return False, "no answer"
    except OSError as error:
        return False, error.strerror or type(error).__name__
    except ValueError:
        return False, ""


def _reason(error):
    """The innermost system error message of ``error`` and its causes ("Connection refused"), or ''."""
    reason = ""
    while error is not None:
        if isinstance(error, OSError) and error.strerror:
            reason = error.strerror
        error = error.__cause__ or error.__context__
    return reason


def _connect_address(distributed, scheduler, timeout):
    """A connected client for the address ``scheduler`` (checked by :func:`check_scheduler`)."""
    scheme, host, port = parse_address(scheduler)
    shown = _shown(scheduler)
    address = scheme + scheduler[scheduler.index("://"):]  # TCP:// as tcp://: distributed knows lower case only
    kwargs = {}
    if scheme in ("tls", "wss"):
        security = distributed.Security()
        try:
            security.get_connection_args("client")
        except (OSError, ValueError) as error:  # a CA file or certificate that is missing or not one
            reason = error.strerror or " ".join(str(error).split())[:120]
            raise ValueError(f"scheduler {shown}: Dask's TLS settings cannot be used ({reason}"
                             f"{': ' + error.filename if getattr(error, 'filename', None) else ''})") from None
        kwargs["security"] = security
    try:
        return _bounded_client(distributed, address, timeout, **kwargs)
    except ImportError as error:  # the scheduler refused this client (versions)
        raise ImportError(f"scheduler {shown}: {' '.join(str(error).split())[:200]}") from None
    except Exception as error:  # noqa: BLE001 -- whatever distributed raises, one line
        failure = error
    within = f"within scheduler_timeout={timeout:g} s"
    accepted, why = (_accepts_tcp(host, port, min(timeout, 1.0)) if port is not None and scheme in TCP_SCHEMES
                     else (False, ""))
    if accepted:
        raise ConnectionError(
            f"scheduler {shown} accepted the connection but did not complete Dask's handshake {within}: give the "
            "address that clients connect to (port 8786 by default), not a worker's or the dashboard's (a web "
            "page, port 8787)") from None
    if isinstance(failure, (OSError, TimeoutError)):
        reason = why or _reason(failure)
        raise ConnectionError(f"scheduler {shown} did not answer {within}" + (f" ({reason})" if reason else "")
                              ) from None
    reason = " ".join(str(failure).split())[:160]
    raise ConnectionError(f"scheduler {shown}: cannot connect ({type(failure).__name__}: {reason})") from failure


class _QuietReconnects:
    """A logging filter while a sweep holds a client: drops what distributed logs when the cluster goes away
    (reconnecting, giving up, a result that could not be fetched, their tracebacks), which the sweep
    reports in one line."""

    LOGGERS = ("distributed.client", "distributed.batched", "distributed.core", "distributed.utils",
               "tornado.application")
    WORDS = ("reconnect", "connection", "stream closed", "scheduler-connection-lost", "couldn't gather",
             "comm closed", "_track_future")

    def filter(self, record):
        import asyncio

        text = record.getMessage().lower()
        if any(word in text for word in self.WORDS):
            return False
        error = record.exc_info[1] if record.exc_info else None
        return not isinstance(error, (asyncio.CancelledError, OSError))


@contextlib.contextmanager
def _quiet_losses():
    """:class:`_QuietReconnects` on distributed's loggers while the block runs."""
    import logging

    quiet = _QuietReconnects()
    loggers = [logging.getLogger(name) for name in _QuietReconnects.LOGGERS]
    for logger in loggers:
        logger.addFilter(quiet)
    try:
        yield
    finally:
        for logger in loggers:
            logger.removeFilter(quiet)


@contextlib.contextmanager
def _origin(client, scheduler):
    """Remember, while the block runs, which ``scheduler`` string ``client`` was made for."""
    _ORIGIN[id(client)] = scheduler
    try:
        yield client
    finally:
        _ORIGIN.pop(id(client), None)


@contextlib.contextmanager
def connect(scheduler, timeout=3.0):
    """A ``distributed.Client`` for ``scheduler`` (a LocalCluster started for ``"local:N"``), closed afterwards
    unless it was given.  An address that does not answer, the Dask handshake included, within ``timeout``
    seconds is a one-line ``ConnectionError``; one that cannot be used (see :func:`parse_address`) a
    one-line ``ValueError``.  SIGTERM while a local cluster runs closes it first (:func:`_terminate_cleanly`)."""
    distributed = _distributed()
    if isinstance(scheduler, distributed.Client):
        yield scheduler
        return
    check_scheduler(scheduler)
    if scheduler.startswith("local:"):
        import numba

        count = _local_workers(scheduler)
        threads = max(1, numba.config.NUMBA_NUM_THREADS // count)
        with _terminate_cleanly() as guard:
            try:
                with _workers_ignore_ctrl_c():
                    cluster = distributed.LocalCluster(n_workers=count, threads_per_worker=1, processes=True, env={
                        "NUMBA_NUM_THREADS": str(threads)}, **LOCAL_QUIET)
            except RuntimeError as error:  # "Nanny failed to start" and the like
                raise ValueError(f"{SPAWN_HINT} ({' '.join(str(error).split())[:120]})") from None
            # The filters outlive the client and the cluster: their close logs the losses too.
            with _quiet_losses(), cluster, distributed.Client(cluster) as client, _origin(client, scheduler):
                try:
                    guard.arm()
                    yield client
                except (KeyboardInterrupt, _Terminated):
                    guard.disarm()
                    _stop_quietly(cluster)
                    raise
                finally:
                    guard.disarm()
        return
    client = _connect_address(distributed, scheduler, timeout)
    with _quiet_losses(), client, _origin(client, scheduler):
        yield client


def _drop_cancel_noise(record):
    """False for the error distributed's ``sync`` logs when Ctrl-C interrupts it (its ``cancel`` callback reads an
    unbound variable: a known wart, harmless since the interrupt goes on to close the client)."""
    return "sync.<locals>.cancel" not in record.getMessage()


def _no_workers_timeout(client):
    """Seconds without a worker after which a sweep on ``client`` stops, or None (it waits)."""
    import dask.config
    from dask.utils import parse_timedelta

    configured = dask.config.get("distributed.scheduler.no-workers-timeout", None)
    if configured is not None:
        return parse_timedelta(configured, default="s")
    return NO_WORKERS_TIMEOUT if id(client) in _ORIGIN else None


def _where(client):
    """``scheduler`` as the user gave it, for messages."""
    origin = _ORIGIN.get(id(client))
    if origin is not None:
        return f"scheduler {_shown(origin)}"
    address = getattr(getattr(client, "scheduler", None), "address", None)
    return f"scheduler (a distributed.Client of {address!r})" if address else "scheduler (a distributed.Client)"


def _worker_count(client, timeout):
    """How many workers the scheduler has, or None if it does not say within ``timeout`` seconds."""
    try:
        return len(client.nthreads(callback_timeout=timeout))
    except Exception:  # noqa: BLE001 -- closed, timed out, lost: no answer
        return None


def run_tasks(scheduler, function, iterables, on_result, names=None, timeout=3.0, **kwargs):
    """``function(*args, **kwargs)`` for every ``args`` of ``zip(*iterables)`` on the cluster of ``scheduler``.

    ``on_result(i, value)`` runs in this process as each task finishes (in the order
    they finish, ``i`` the task's index); ``names`` are the tasks' Dask keys (unique).
    A task's exception is raised here; the tasks not yet finished are then cancelled.  ``timeout``:
    seconds to wait for a scheduler address (:func:`connect`).

    The cluster going away is a one-line ``ConnectionError`` that says how many tasks had finished
    (``on_result`` has had each of them): the scheduler lost, a task whose workers kept dying
    (Dask's ``allowed-failures``), or no worker for :data:`NO_WORKERS_TIMEOUT` seconds.
    """
    import logging

    distributed = _distributed()
    logging.getLogger("tornado.application").addFilter(_drop_cancel_noise)
    iterables = [list(values) for values in iterables]
    with _quiet_losses(), connect(scheduler, timeout) as client:
        where = _where(client)
        try:
            futures = client.map(function, *iterables, key=names, **kwargs)
        except OSError as error:  # the connection, while submitting
            raise _lost(where, 0, min(map(len, iterables), default=0), error) from None
        index = {future.key: i for i, future in enumerate(futures)}
        pending = set(futures)
        try:
            _collect(distributed, client, futures, index, pending, on_result, where, timeout)
        finally:
            if pending and client.status == "running":
                with contextlib.suppress(Exception):
                    client.cancel(list(pending))


def _lost(where, done, total, error=None):
    reason = _reason(error) or "the connection closed"
    return ConnectionError(f"{where} went away after {done} of {total} chunks had finished ({reason})")


def _no_workers(where, seconds, state, done, total):
    return ConnectionError(
        f"{where} has {state} for {seconds:g} s, after {done} of {total} chunks had finished: start workers "
        "(dask worker ADDRESS), or wait longer with DASK_DISTRIBUTED__SCHEDULER__NO_WORKERS_TIMEOUT")


def _collect(distributed, client, futures, index, pending, on_result, where, timeout):
    """The loop of :func:`run_tasks`: each result to ``on_result`` as it comes, the cluster watched meanwhile.

    The results are fetched by distributed's own loop (``as_completed(..., with_results=True)``), never
    by this thread: a result whose worker died before it was fetched is computed again, and this loop
    keeps watching the workers while it is."""
    import asyncio
    import concurrent.futures
    import time

    total = len(futures)
    grace = _no_workers_timeout(client)
    finished = distributed.as_completed(futures, with_results=True)
    seen = time.monotonic()  # when a worker was last known to be there (a result, or the scheduler said so)
    look = seen + POLL_INTERVAL
    while not finished.is_empty():
        batch = finished.next_batch(block=False)
        for future, value in batch:
            if isinstance(value, (asyncio.CancelledError, concurrent.futures.CancelledError)):
                reason = getattr(value, "reason", "")
                if client.status == "running" and reason != "scheduler-connection-lost":
                    raise ConnectionError(f"{where}: chunk {index[future.key]} was cancelled on the cluster "
                                          f"({reason or 'unknown reason'}); {total - len(pending)} of {total} "
                                          "chunks had finished") from None
                raise _lost(where, total - len(pending), total) from None
            if future.status == "error":
                _raise_task_error(distributed, value, index[future.key], where, total - len(pending), total, grace)
            on_result(index[future.key], value)
            pending.discard(future)
            future.release()
        now = time.monotonic()
        if batch:
            seen = now
            continue
        if client.status in ("closing", "closed"):
            raise _lost(where, total - len(pending), total)
        if grace is not None and now >= look:
            count = _worker_count(client, timeout)
            look = time.monotonic() + POLL_INTERVAL
            if count:
                seen = now
            elif now - seen >= grace:
                if client.status in ("closing", "closed"):
                    raise _lost(where, total - len(pending), total)
                raise _no_workers(where, grace, "had no worker" if count == 0 else "not answered",
                                  total - len(pending), total)
        with finished.thread_condition:
            finished.thread_condition.wait(timeout=0.1)


def _raise_task_error(distributed, error_info, chunk, where, done, total, grace):
    """Raise a failed task's error: the task's own as it is, the cluster's (its workers died, or there were
    none) as one line."""
    _, error, traceback = error_info
    if isinstance(error, distributed.KilledWorker):
        deaths = error.allowed_failures + 1
        raise ConnectionError(
            f"{where}: chunk {chunk} was given up after the worker running it died {deaths} "
            f"time{'s' if deaths > 1 else ''} (out of memory? killed?; DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES"
            f"={error.allowed_failures}); {done} of {total} chunks had finished") from None
    if type(error).__name__ in ("NoWorkerError", "NoValidWorkerError"):
        raise _no_workers(where, getattr(error, "timeout", grace or 0.0), "had no worker", done, total) from None
    raise error.with_traceback(traceback)
