"""On-disk cache for results that take more than seconds, keyed by inputs, library version and kernels.

Files live in ``$TETHERLIB_CACHE_DIR`` (default ``~/.cache/tetherlib``), one
``.npz`` per key, named by the SHA-256 of a canonical JSON of the inputs,
``tetherlib.__version__`` and a hash of the kernel sources (every
``tetherlib/core/*.py``, :func:`kernel_hash`): a new version, an edited kernel
or any changed input is a new key, so a stale result is never served.

Writes go to a temporary file in the same folder and are renamed into place,
so a reader never sees half a file, even after a ``kill -9``; the file gets
the usual permissions of a new file (0666 less the umask), not the 0600 of
:func:`tempfile.mkstemp`.  A file that cannot be read back (truncated, corrupt,
missing arrays, another shape or dtype) is deleted with a one-line
:class:`CacheWarning` and counts as a miss, so the caller recomputes it.

A cache folder that cannot be used (``TETHERLIB_CACHE_DIR`` empty, a file, under a
file, not writable) is one :class:`CacheWarning` from :func:`usable_dir`, and the
caller runs without the cache; a read-only folder is still read.
"""

import hashlib
import contextlib
import json
import math
import os
import signal
import stat
import tempfile
import threading
import warnings
import zipfile
from pathlib import Path

import numpy as np

from .core.kernel import SOURCES, digest_sources

KERNEL_DIR = SOURCES
"""The folder whose ``*.py`` sources :func:`kernel_hash` digests."""


class CacheWarning(RuntimeWarning):
    """An unreadable cache file was discarded and will be recomputed, or the cache cannot be used."""


class CacheUnusable(OSError):
    """The cache folder cannot be used (why, in one line)."""


def _home():
    """The user's home folder; :class:`CacheUnusable` where ``HOME`` is set to something that is not one."""
    home = os.environ.get("HOME")
    if home is not None and not os.path.isabs(home):
        raise CacheUnusable(f"HOME = {home!r} is not an absolute path (set TETHERLIB_CACHE_DIR)")
    return Path.home()


def _configured_dir():
    """``$TETHERLIB_CACHE_DIR`` (``~`` expanded), else ``$XDG_CACHE_HOME/tetherlib``, else ``~/.cache/tetherlib``."""
    text = os.environ.get("TETHERLIB_CACHE_DIR")
    if text is not None:
        if not text.strip():
            raise CacheUnusable("TETHERLIB_CACHE_DIR is set but empty")
        if text == "~" or text.startswith("~/"):
            return _home() / text[2:]
        try:
            return Path(text).expanduser()  # ~user/...
        except RuntimeError:
            raise CacheUnusable(f"TETHERLIB_CACHE_DIR = {text!r} names a home folder that does not exist") from None
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    if os.path.isabs(xdg):
        return Path(xdg) / "tetherlib"
    return _home() / ".cache" / "tetherlib"


def cache_dir():
    """The cache folder (created on demand); :class:`CacheUnusable` if it cannot be a folder."""
    folder = _configured_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise CacheUnusable(f"the cache folder {folder} is a file") from None
    except NotADirectoryError:
        raise CacheUnusable(f"the cache folder {folder} is under a file") from None
    except OSError as error:
        raise CacheUnusable(f"the cache folder {folder} cannot be created ({error.strerror})") from None
    return folder


def usable_dir():
    """``(folder, writable)`` of the cache, or ``(None, False)``; one :class:`CacheWarning` when it is not usable.

    Checked before any work: a folder that exists but cannot be written is still read.
    """
    try:
        folder = cache_dir()
    except CacheUnusable as error:
        _warn_unusable(f"{error}")
        return None, False
    if not os.access(folder, os.R_OK | os.X_OK):
        _warn_unusable(f"the cache folder {folder} cannot be read")
        return None, False
    try:
        handle, probe = tempfile.mkstemp(dir=folder, prefix=".probe.", suffix=".tmp")
    except OSError as error:
        _warn_unusable(f"the cache folder {folder} cannot be written ({error.strerror}); reading it only",
                       "results are not cached")
        return folder, False
    os.close(handle)
    os.unlink(probe)
    return folder, True


_WARNED = set()


def _warn_unusable(reason, consequence="running without the cache", once=False):
    if once:  # the studies' load/store: one warning per reason and process, not one per file
        if reason in _WARNED:
            return
        _WARNED.add(reason)
    warnings.warn(f"{reason}; {consequence}", CacheWarning, stacklevel=3)


def kernel_hash():
    """SHA-256 (hex) of the kernel sources, the files ``tetherlib/core/*.py`` (read once per process; the very
    digest that names numba's cache files, :func:`~tetherlib.core.kernel.source_hash`)."""
    return digest_sources(str(KERNEL_DIR))


def cache_key(kind, **inputs):
    """Hex digest naming a result of ``kind`` computed from ``inputs`` by this library version and kernels."""
    from . import __version__

    def canonical(value):
        if isinstance(value, np.ndarray):
            return [canonical(v) for v in value.tolist()]
        if isinstance(value, (list, tuple)):
            return [canonical(v) for v in value]
        if isinstance(value, (np.floating, float)):
            return float(value).hex()
        if isinstance(value, (np.integer, int)) and not isinstance(value, bool):
            return int(value)
        return value

    payload = json.dumps({"kind": kind, "version": __version__, "kernels": kernel_hash(),
                          "inputs": {k: canonical(v) for k, v in sorted(inputs.items())}}, sort_keys=True)
    return hashlib.sha256(payload.encode()).hexdigest()[:32]


def _umask():
    """The process umask, read without changing it where Linux allows (/proc), else by setting it back."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


INTERRUPTS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))
"""The signals :func:`interrupts_deferred` holds back while a file is written."""


@contextlib.contextmanager
def interrupts_deferred():
    """Ctrl-C and termination signals held back for the duration, then acted on as they would have been.

    So that a file being written is whole or absent, never half-written with an exception raised inside the
    writer's clean-up.  Only the main thread receives Python's signal handlers; elsewhere this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received = []
    previous = {}
    for number in INTERRUPTS:
        try:
            previous[number] = signal.signal(number, lambda number, frame: received.append(number))
        except (ValueError, OSError):  # not settable here
            pass
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
        for number in dict.fromkeys(received):
            handler = previous.get(number)
            if callable(handler):
                handler(number, None)
            elif handler == signal.SIG_DFL:
                signal.raise_signal(number)


def temporary_affixes(path):
    """The ``(prefix, suffix)`` of the temporary file :func:`save_npz_atomic` writes ``path`` through (in its folder;
    :func:`tempfile.mkstemp` puts 8 random characters between them)."""
    return f".{Path(path).stem}.", ".npz.tmp"


def save_npz_atomic(path, **arrays):
    """Write ``arrays`` to ``path`` (.npz) atomically: temp file in the same folder, then rename.

    The file ends with the permissions a newly created file gets (0666 less the umask).  Ctrl-C and
    termination signals arriving meanwhile take effect once the file is in place (:func:`interrupts_deferred`).
    An ``OSError`` (a full disk, a name too long) names ``path``: the write of a stream names no file, and the
    temporary file's name is not one the caller knows.
    """
    path = Path(path)
    prefix, suffix = temporary_affixes(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with interrupts_deferred():
            handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=prefix, suffix=suffix)
            try:
                os.fchmod(handle, 0o666 & ~_umask())
                with os.fdopen(handle, "wb") as stream:
                    np.savez(stream, **arrays)
                os.replace(temporary, path)
            except BaseException:
                Path(temporary).unlink(missing_ok=True)
                raise
    except OSError as error:
        named = error.filename is not None and not os.path.basename(str(error.filename)).startswith(prefix)
        if named:  # a file of the caller's own (the folder above, say)
            raise
        raise OSError(error.errno, error.strerror or str(error), str(path)) from error


def path_of(key):
    """The cache file of ``key``."""
    return cache_dir() / f"{key}.npz"


def discard(key, reason):
    """Delete the cache file of ``key`` with a one-line :class:`CacheWarning` saying why."""
    path = path_of(key)
    try:
        path.unlink(missing_ok=True)
    except OSError as error:  # a directory in its place, or a read-only folder: leave it
        reason += f"; could not delete it: {error.strerror}"
    warnings.warn(f"discarded unreadable cache file {path} ({reason}); recomputing it", CacheWarning, stacklevel=3)


KEY = "__key__"
"""The array in every cache file that holds the key it was written under."""


class _Refused(Exception):
    """A cache file that is not to be read (why, in one line)."""


def _open_regular(path):
    """``path`` opened for reading, or None if absent; :class:`_Refused` if it is not a regular file (a FIFO, a
    device: opening or reading those could block or never end)."""
    try:
        handle = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        return None
    except IsADirectoryError:
        raise _Refused("a folder, not a file") from None
    stream = os.fdopen(handle, "rb")
    mode = os.fstat(handle).st_mode
    if not stat.S_ISREG(mode):
        stream.close()
        raise _Refused("not a regular file")
    return stream


def _header(archive, info):
    """(shape, dtype) of the ``.npy`` member ``info``, read from its header alone."""
    with archive.open(info) as member:
        version = np.lib.format.read_magic(member)
        read = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}.get(version)
        if read is None:
            raise ValueError(f".npy format version {version}")
        shape, _, dtype = read(member)
    return shape, dtype


def _checked_members(key, archive, shapes, dtypes, optional):
    """The ``.npy`` members of ``archive`` by array name, each checked from its header before any data is read:
    only the arrays expected (where ``shapes`` is given), of the shapes and dtypes expected, all of them within the
    memory budget; :class:`_Refused` otherwise."""
    from ._validation import memory_budget

    members = {}
    for info in archive.infolist():
        if not info.filename.endswith(".npy"):
            raise _Refused(f"unexpected member {info.filename!r}")
        members[info.filename[:-4]] = info
    if KEY not in members:
        raise _Refused("it records no key")
    expected = None if shapes is None else {KEY: (), **shapes, **(optional or {})}
    total = 0
    for name, info in members.items():
        if expected is not None and name not in expected:
            raise _Refused(f"unexpected array {name!r}")
        try:
            shape, dtype = _header(archive, info)
        except Exception as error:  # noqa: BLE001 — a damaged header of any kind
            raise _Refused(f"array {name!r}: unreadable header ({type(error).__name__})") from None
        want = (expected or {}).get(name)
        if want is not None and shape != tuple(want):
            raise _Refused(f"array {name!r}: expected shape {tuple(want)}, found {shape}")
        if name in (dtypes or {}) and dtype != np.dtype(dtypes[name]):
            raise _Refused(f"array {name!r}: expected dtype {np.dtype(dtypes[name])}, found {dtype}")
        if dtype.hasobject:
            raise _Refused(f"array {name!r}: Python objects")
        total += math.prod(shape) * dtype.itemsize
    if total > memory_budget():
        raise _Refused(f"its arrays would take {total} bytes, over the memory budget")
    for name, shape in (shapes or {}).items():
        if name not in members:
            raise _Refused(f"array {name!r}: expected shape {tuple(shape) if shape else 'any'}, found missing")
    for name, dtype in (dtypes or {}).items():
        if name not in members and name not in (optional or {}):
            raise _Refused(f"array {name!r}: expected dtype {np.dtype(dtype)}, found missing")
    return members


def load(key, shapes=None, dtypes=None, optional=None, check=None):
    """The cached arrays for ``key`` as a dict, or None when there are none.

    ``shapes`` maps the names of the arrays the file must hold to their shapes (None: any shape), ``optional``
    the names it may hold besides; ``dtypes`` maps names to the dtypes they must have.  Everything is checked
    from the file's headers before an array is read: a file with another array, shape or dtype, arrays over the
    memory budget, or no record of ``key`` (a file of another key copied or linked into this one's name) is
    :func:`discarded <discard>` and None is returned.  So is one that cannot be read, and one whose arrays
    ``check(arrays)`` finds wrong (it returns why, in a few words, or None).  Something that is not a regular
    file (a FIFO, a device) is left where it is, with a warning, and not read.
    """
    try:
        path = path_of(key)
    except CacheUnusable as error:
        _warn_unusable(str(error), once=True)
        return None
    try:
        stream = _open_regular(path)
        if stream is None:
            return None
        with stream, zipfile.ZipFile(stream) as archive:
            members = _checked_members(key, archive, shapes, dtypes, optional)
            arrays = {}
            for name, info in members.items():
                with archive.open(info) as member:
                    arrays[name] = np.lib.format.read_array(member, allow_pickle=False)
    except _Refused as why:
        if "regular file" in str(why) or "a folder" in str(why):
            warnings.warn(f"skipped the cache file {path} ({why}); recomputing it", CacheWarning, stacklevel=2)
            return None
        discard(key, str(why))
        return None
    except Exception as error:  # noqa: BLE001 — any unreadable file (BadZipFile, EOFError, ValueError, ...) is a miss
        first_sentence = str(error).split(". ")[0].strip()
        discard(key, f"{type(error).__name__}: {first_sentence}" if first_sentence else type(error).__name__)
        return None
    recorded = arrays.pop(KEY)
    if recorded.dtype.kind != "U" or str(recorded) != key:
        discard(key, "it was written under another key")
        return None
    why = check(arrays) if check is not None else None
    if why:
        discard(key, why)
        return None
    return arrays


def store(key, strict=False, **arrays):
    """Write ``arrays`` as the cache file of ``key`` (atomically).

    A cache that cannot be written is one :class:`CacheWarning` per reason, and the result is not
    cached; ``strict=True`` raises the ``OSError`` instead (for callers that say it their own way).
    """
    try:
        save_npz_atomic(path_of(key), **{KEY: np.array(key)}, **arrays)
    except OSError as error:
        if strict:
            raise
        reason = error.strerror or str(error) or type(error).__name__
        _warn_unusable(f"cannot write the cache file {key}.npz ({reason})", "the result is not cached", once=True)
