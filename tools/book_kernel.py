"""The chapters' Jupyter kernel in the book's build: ipykernel's launcher, with one import deferred.

myst-nb's ``glue`` imports nbformat, nbformat jsonschema, and jsonschema ``rfc3987_syntax``, which builds
an Earley parser of RFC 3987 when it is imported: seconds of CPU in every chapter's kernel, for a format
check (``iri``) no chapter makes.  Here ``rfc3987_syntax`` is a stand-in that imports the real module the
first time anything of it is used, so the check, when something makes it, is the same.

tools/build_book.py starts kernels with ``python tools/book_kernel.py -f CONNECTION_FILE`` in place of
``python -m ipykernel_launcher -f CONNECTION_FILE``.
"""

import importlib
import importlib.util
import sys
import types
from pathlib import Path

DEFERRED = "rfc3987_syntax"


def _real():
    """Import the real module in place of the stand-in (once) and return it."""
    module = sys.modules.get(DEFERRED)
    if module is None or getattr(module, "_deferred_stand_in", False):
        sys.modules.pop(DEFERRED, None)
        module = importlib.import_module(DEFERRED)
    return module


def defer():
    """Put the stand-in for :data:`DEFERRED` into ``sys.modules`` (if the real module is installed)."""
    if DEFERRED in sys.modules or importlib.util.find_spec(DEFERRED) is None:
        return
    stand_in = types.ModuleType(DEFERRED, "Stand-in: imports the real module when first used (tools/book_kernel.py).")
    stand_in._deferred_stand_in = True

    def is_valid_syntax(term, value):
        return _real().is_valid_syntax(term, value)

    def attribute(name):
        if name.startswith("__"):  # what the import system and inspect probe for: not a use
            raise AttributeError(f"module {DEFERRED!r} (stand-in) has no attribute {name!r}")
        return getattr(_real(), name)

    stand_in.is_valid_syntax = is_valid_syntax
    stand_in.__getattr__ = attribute
    sys.modules[DEFERRED] = stand_in


if __name__ == "__main__":
    # as ipykernel_launcher does: the launcher's own folder is not the chapter's import path
    if sys.path and sys.path[0] in ("", str(Path(__file__).resolve().parent)):
        del sys.path[0]
    defer()
    from ipykernel import kernelapp

    kernelapp.launch_new_instance()
