"""Study results kept in the on-disk cache (:mod:`tetherlib.cache`), so chapters that show the same study share it.

A study's result is a frozen dataclass of arrays and plain numbers or strings; :func:`cached_study` stores
its fields as one ``.npz`` keyed by the study's name, its checked inputs, the library version and the
kernels, and rebuilds the same dataclass from it, bit for bit.
"""

import dataclasses

import numpy as np

from tetherlib import cache as disk_cache

_PLAIN = {"float": float, "int": int, "str": str, "bool": bool}


def _field_kind(field):
    return field.type if isinstance(field.type, str) else getattr(field.type, "__name__", "")


def _restore(result_type, arrays):
    """The ``result_type`` instance whose fields :func:`cached_study` stored as ``arrays``."""
    values = {}
    for field in dataclasses.fields(result_type):
        value, kind = arrays[field.name], _field_kind(field)
        if kind in _PLAIN:
            values[field.name] = _PLAIN[kind](value.item())
        elif kind == "tuple":
            values[field.name] = tuple(value.tolist())
        else:
            values[field.name] = value
    return result_type(**values)


def cached_study(kind, result_type, compute, cache=True, **inputs):
    """``compute()`` (a ``result_type`` dataclass), or its stored copy for the same ``kind`` and ``inputs``.

    Parameters
    ----------
    kind : str
        The study's name in the cache key.
    result_type : type
        The frozen dataclass ``compute`` returns; its fields are arrays, ``float``, ``int``, ``str``,
        ``bool`` or tuples of strings.
    compute : callable
        Computes the result (called only on a miss).
    cache : bool
        False: always compute, read and write nothing.
    **inputs
        Everything the result depends on, already checked (:func:`tetherlib.cache.cache_key`).
    """
    if not cache:
        return compute()
    key = disk_cache.cache_key(kind, **inputs)
    names = [field.name for field in dataclasses.fields(result_type)]
    stored = disk_cache.load(key, shapes=dict.fromkeys(names))
    if stored is not None:
        return _restore(result_type, stored)
    result = compute()
    disk_cache.store(key, **{name: np.asarray(getattr(result, name)) for name in names})
    return result
