"""Environment variables that numba reads when it is first imported, checked before it reads them.

numba turns a ``NUMBA_NUM_THREADS`` of 0 or less into a traceback at import, and one that is not a
number into a warning of many lines.  :func:`checked_numba_threads`, called by ``tetherlib/__init__.py``
before anything imports numba, takes such a value out of the environment (numba then uses its default)
and keeps the reason in :data:`PROBLEM`; every entry point raises it as a one-line ``ValueError``
(:func:`check_environment`), and the CLI prints it as one line with exit code 2.
"""

import os

PROBLEM = None
"""Why the environment cannot be used (one line), or None."""


def checked_numba_threads():
    """Check ``NUMBA_NUM_THREADS`` (a whole number ≥ 1 when set); remove a bad value and record why in :data:`PROBLEM`."""
    global PROBLEM
    text = os.environ.get("NUMBA_NUM_THREADS")
    if text is None:
        return
    stripped = text.strip()
    if stripped.isdigit() and int(stripped) >= 1:
        return
    PROBLEM = f"NUMBA_NUM_THREADS must be a whole number of threads >= 1 (or unset), got {text!r}"
    del os.environ["NUMBA_NUM_THREADS"]


def check_environment():
    """Raise :data:`PROBLEM` as a one-line ``ValueError`` if the environment could not be used."""
    if PROBLEM is not None:
        raise ValueError(PROBLEM)
