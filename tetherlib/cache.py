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
import json
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np

from .core.kernel import SOURCES, digest_sources

KERNEL_DIR = SOURCES
"""The folder whose ``*.py`` sources :func:`kernel_hash` digests."""


class CacheWarning(RuntimeWarning):
    """An unreadable cache file was discarded and will be recomputed, or the cache cannot be used."""


class CacheUnusable(OSError):
    """The cache folder cannot be used (why, in one line)."""


def _configured_dir():
    text = os.environ.get("TETHERLIB_CACHE_DIR")
    if text is None:
        return Path.home() / ".cache" / "tetherlib"
    if not text.strip():
        raise CacheUnusable("TETHERLIB_CACHE_DIR is set but empty")
    return Path(text)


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


def save_npz_atomic(path, **arrays):
    """Write ``arrays`` to ``path`` (.npz) atomically: temp file in the same folder, then rename.

    The file ends with the permissions a newly created file gets (0666 less the umask).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".npz.tmp")
    try:
        os.fchmod(handle, 0o666 & ~_umask())
        with os.fdopen(handle, "wb") as stream:
            np.savez(stream, **arrays)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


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


def load(key, shapes=None, dtypes=None):
    """The cached arrays for ``key`` as a dict, or None when there are none.

    ``shapes`` maps array names to the shapes they must have (None: any shape), ``dtypes``
    to the dtypes they must have.  A file that cannot be read, lacks one of these arrays or
    has another shape or dtype is :func:`discarded <discard>` and None is returned.
    """
    try:
        path = path_of(key)
    except CacheUnusable as error:
        _warn_unusable(str(error), once=True)
        return None
    try:
        with open(path, "rb") as stream, np.load(stream) as data:
            arrays = {name: data[name] for name in data.files}
    except FileNotFoundError:
        return None
    except Exception as error:  # noqa: BLE001 — any unreadable file (BadZipFile, EOFError, ValueError, ...) is a miss
        first_sentence = str(error).split(". ")[0].strip()
        discard(key, f"{type(error).__name__}: {first_sentence}" if first_sentence else type(error).__name__)
        return None
    for name, shape in (shapes or {}).items():
        if name not in arrays or (shape is not None and arrays[name].shape != tuple(shape)):
            found = arrays[name].shape if name in arrays else "missing"
            discard(key, f"array {name!r}: expected shape {tuple(shape) if shape else 'any'}, found {found}")
            return None
    for name, dtype in (dtypes or {}).items():
        if name not in arrays or arrays[name].dtype != np.dtype(dtype):
            found = arrays[name].dtype if name in arrays else "missing"
            discard(key, f"array {name!r}: expected dtype {np.dtype(dtype)}, found {found}")
            return None
    return arrays


def store(key, strict=False, **arrays):
    """Write ``arrays`` as the cache file of ``key`` (atomically).

    A cache that cannot be written is one :class:`CacheWarning` per reason, and the result is not
    cached; ``strict=True`` raises the ``OSError`` instead (for callers that say it their own way).
    """
    try:
        save_npz_atomic(path_of(key), **arrays)
    except OSError as error:
        if strict:
            raise
        reason = error.strerror or str(error) or type(error).__name__
        _warn_unusable(f"cannot write the cache file {key}.npz ({reason})", "the result is not cached", once=True)
