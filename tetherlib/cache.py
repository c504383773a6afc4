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
missing arrays) is deleted with a one-line :class:`CacheWarning` and counts as
a miss, so the caller recomputes it.
"""

import functools
import hashlib
import json
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np

KERNEL_DIR = Path(__file__).resolve().parent / "core"
"""The folder whose ``*.py`` sources :func:`kernel_hash` digests."""


class CacheWarning(RuntimeWarning):
    """An unreadable cache file was discarded and will be recomputed."""


def cache_dir():
    """The cache folder (created on demand)."""
    folder = Path(os.environ.get("TETHERLIB_CACHE_DIR", Path.home() / ".cache" / "tetherlib"))
    folder.mkdir(parents=True, exist_ok=True)
    return folder


@functools.lru_cache(maxsize=None)
def _digest_sources(folder):
    digest = hashlib.sha256()
    for path in sorted(Path(folder).glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def kernel_hash():
    """SHA-256 (hex) of the kernel sources, the files ``tetherlib/core/*.py`` (read once per process)."""
    return _digest_sources(str(KERNEL_DIR))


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
    path.unlink(missing_ok=True)
    warnings.warn(f"discarded unreadable cache file {path} ({reason}); recomputing it", CacheWarning, stacklevel=3)


def load(key, shapes=None):
    """The cached arrays for ``key`` as a dict, or None when there are none.

    ``shapes`` maps array names to the shapes they must have (None: any shape).  A
    file that cannot be read, lacks one of these arrays or has another shape is
    :func:`discarded <discard>` and None is returned.
    """
    path = path_of(key)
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
    return arrays


def store(key, **arrays):
    """Write ``arrays`` as the cache file of ``key`` (atomically)."""
    save_npz_atomic(path_of(key), **arrays)
