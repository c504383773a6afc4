"""Standard error as a tool that runs unattended needs it: what cannot be said there is dropped, never the result.

A job started with ``2>&-`` has no standard error (Python's ``sys.stderr`` is None, and ``print(file=None)``
writes to *standard output*, into the JSON a script reads); one whose stderr is a full disk raises ``OSError`` at
every write.  Progress bars, warnings and notices are secondary to the result, so :func:`write_stderr` and
:data:`STDERR` drop a message that cannot be written, as Python's own ``warnings.showwarning`` does, and the
computation goes on to write its result.
"""

import sys


def write_stderr(text):
    """Write ``text`` to ``sys.stderr`` as it is now and flush it; True if that worked, False (and nothing raised)
    if standard error is closed or the write fails."""
    stream = sys.stderr
    if stream is None:
        return False
    try:
        stream.write(text)
        stream.flush()
    except (OSError, ValueError):  # a full disk, a vanished pipe reader; ValueError: a closed file object
        return False
    return True


class _Stderr:
    """A file object that writes to ``sys.stderr`` as it is at each write (so that pytest's and IPython's capture
    see it) through :func:`write_stderr`: a progress bar's ``file`` that can neither fail nor write elsewhere."""

    def write(self, text):
        write_stderr(text)
        return len(text)

    def flush(self):
        stream = sys.stderr
        try:
            if stream is not None:
                stream.flush()
        except (OSError, ValueError):
            pass

    def isatty(self):
        try:
            return bool(sys.stderr is not None and sys.stderr.isatty())
        except (OSError, ValueError, AttributeError):
            return False

    def fileno(self):  # tqdm reads the terminal's width through it, and falls back when this raises
        if sys.stderr is None:
            raise OSError("standard error is closed")
        return sys.stderr.fileno()

    @property
    def encoding(self):
        return getattr(sys.stderr, "encoding", None) or "utf-8"


STDERR = _Stderr()
"""Standard error for progress bars (:class:`_Stderr`)."""
