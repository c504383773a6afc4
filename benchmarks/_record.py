"""The measurement record: each benchmark adds its figures to ``benchmarks/RESULTS.md``.

``record("bench_deployment", {"one map, rtol 1e-6": "1.56 ms", ...})`` writes a dated entry at the top
of that benchmark's section (newest first): the date (UTC), the commit (``git rev-parse --short HEAD``,
``+ edits`` when tracked files other than the record itself differ from it), the machine (the CPU model
from ``/proc/cpuinfo``, the core count) and the load average, then one table row per figure.  A section
is the text after its marker line ``<!-- record: NAME -->``; a benchmark without one gets a new section
at the end of the file.  The file is rewritten whole, through a temporary file in the same folder and
``os.replace``, so a reader never sees half an entry; a lock serialises benchmarks run side by side.

Every benchmark calls it at the end of ``main()``; ``--no-record`` skips it.  ``TETHERLIB_BENCH_RESULTS``
names another file (for trying a benchmark out without touching the record).
"""

import contextlib
import datetime
import hashlib
import os
import pathlib
import platform
import subprocess
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "RESULTS.md"
MARKER = "<!-- record: {} -->"


def results_path():
    """The results file: ``TETHERLIB_BENCH_RESULTS`` if set, else ``benchmarks/RESULTS.md``."""
    return pathlib.Path(os.environ.get("TETHERLIB_BENCH_RESULTS") or RESULTS)


def _git(*args):
    done = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True)
    return done.stdout.strip() if done.returncode == 0 else None


def commit():
    """``git rev-parse --short HEAD``, with `` + edits`` when tracked files (the record aside) are modified."""
    head = _git("rev-parse", "--short", "HEAD")
    if head is None:
        return "unknown commit"
    record = results_path()
    exclude = []
    if ROOT in record.resolve().parents:
        exclude = [f":(exclude){record.resolve().relative_to(ROOT).as_posix()}"]
    dirty = _git("status", "--porcelain", "--untracked-files=no", "--", ".", *exclude)
    return f"{head} + edits" if dirty else head


def machine():
    """The CPU model and core count, e.g. ``AMD EPYC, 2 cores`` (``platform`` where there is no /proc/cpuinfo)."""
    model = None
    with contextlib.suppress(OSError):
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() in ("model name", "Model", "cpu model") and value.strip():
                model = value.strip()
                break
    model = model or platform.processor() or platform.machine() or "unknown CPU"
    return f"{model}, {os.cpu_count()} cores"


def _cell(value):
    if isinstance(value, float):
        text = f"{value:.4g}"
    else:
        text = str(value)
    return text.replace("|", "\\|").replace("\n", " ")


def entry(figures, note=None, when=None, at=None, on=None):
    """The Markdown of one entry: a heading with date, commit and machine, an optional note, the figures' table."""
    when = when or datetime.datetime.now(datetime.timezone.utc).date().isoformat()
    load = f", load {os.getloadavg()[0]:.1f}" if hasattr(os, "getloadavg") else ""
    lines = [f"### {when} · {at or commit()} · {on or machine() + load}", ""]
    if note:
        lines += [note, ""]
    lines += ["| figure | value |", "| --- | --- |"]
    lines += [f"| {_cell(name)} | {_cell(value)} |" for name, value in figures.items()]
    return "\n".join(lines) + "\n"


@contextlib.contextmanager
def _locked(path):
    """An exclusive lock for read-modify-write of ``path`` (a lock file in the temporary folder; none without fcntl)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        yield
        return
    digest = hashlib.sha1(str(path.resolve()).encode()).hexdigest()[:12]
    with open(os.path.join(tempfile.gettempdir(), f"tetherlib-results-{digest}.lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _write_atomically(path, text):
    mode = path.stat().st_mode & 0o777 if path.exists() else None
    descriptor, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(descriptor, "w", encoding="utf-8") as out:
            out.write(text)
            out.flush()
            os.fsync(out.fileno())
        if mode is None:  # a new file: the usual permissions, 0666 less the umask
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        os.chmod(temporary, mode)
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise


def record(benchmark, figures, note=None, *, commit_label=None, machine_label=None):
    """Add an entry for ``figures`` ({name: value}) at the top of ``benchmark``'s section; return the file's path.

    ``note``: one line above the table (settings, versions, the GPU).  ``commit_label`` and ``machine_label``
    replace what :func:`commit` and :func:`machine` find (a benchmark that measures another checkout says so).
    """
    path = results_path()
    text_entry = entry(figures, note, at=commit_label, on=machine_label)
    marker = MARKER.format(benchmark)
    with _locked(path):
        text = path.read_text(encoding="utf-8") if path.exists() else "# Measurement record\n"
        if marker in text:
            head, tail = text.split(marker, 1)
            text = f"{head}{marker}\n\n{text_entry}\n{tail.lstrip(chr(10))}".rstrip("\n") + "\n"
        else:
            text = f"{text.rstrip()}\n\n## {benchmark}\n\n{marker}\n\n{text_entry}"
        _write_atomically(path, text)
    print(f"recorded in {path}")
    return path
