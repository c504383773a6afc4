"""A newcomer's first hour, timed: clone the repository and run the README's commands on empty caches.

    python benchmarks/bench_fresh_clone.py              # everything below (about 25 min on 2 cores)
    python benchmarks/bench_fresh_clone.py --skip-ci    # the first clone only (about 12 min)
    python benchmarks/bench_fresh_clone.py --keep       # keep the clones (printed) for a look afterwards

In a fresh ``git clone`` of this repository (its committed HEAD) in a temporary folder, with no
sweep cache, no numba cache and no build (``TETHERLIB_CACHE_DIR`` and ``NUMBA_CACHE_DIR`` unset, so
the Makefile's defaults inside the clone apply), one after the other:

1. ``make venv node_modules``: the virtual environment from requirements.txt and the book's npm packages;
2. ``make book``: every chapter and the HTML;
3. ``make test``: every test, checking the book step 2 built (so it is not built again);

then, in a second fresh clone, the whole ``.ci/run`` (venv, npm, book, tests).  uv's, pip's and npm's
download caches may stay (what a machine that has installed Python packages before has).  Each
figure is printed as soon as it is measured, then all of them beside the targets of issue 15;
the output of each command goes to a log file in the clone (its last lines are shown if it fails,
and the clones are then kept); ``make test``'s 15 slowest tests are shown.  Exit status 1 if a
command fails.  The figures are added to ``benchmarks/RESULTS.md`` (``--no-record``: not), under the
commit the clones were made from.
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGETS_MIN = {"make book": 6, "make test": 8, ".ci/run": 12}
"""Issue 15's limits, minutes, on the project's 2-core machine."""


def environment():
    """The caller's environment without anything that would point the clone at existing caches or venvs."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("TETHERLIB_CACHE_DIR", "NUMBA_CACHE_DIR", "VIRTUAL_ENV", "PYTHONPATH",
                        "TETHERLIB_REUSE_BOOK")}
    if "VIRTUAL_ENV" in os.environ:  # drop the caller's venv from PATH: the clone makes its own
        bin_dir = str(Path(os.environ["VIRTUAL_ENV"]) / "bin")
        env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep) if p != bin_dir)
    return env


def clone(parent, name):
    target = Path(parent) / name
    subprocess.run(["git", "clone", "--quiet", "--no-local", str(ROOT), str(target)], check=True)
    return target


def timed(label, command, cwd, log_name):
    """Run ``command`` in ``cwd``, output to ``cwd/log_name``; print and return the wall time in seconds."""
    log = cwd / log_name
    started = time.perf_counter()
    with open(log, "w") as out:
        done = subprocess.run(command, cwd=cwd, env=environment(), stdout=out, stderr=subprocess.STDOUT)
    seconds = time.perf_counter() - started
    if done.returncode:
        tail = log.read_text().splitlines()[-30:]
        print(f"{label}: FAILED (exit {done.returncode}) after {seconds:.0f} s; last lines of {log}:", flush=True)
        print("\n".join("    " + line for line in tail), flush=True)
        raise SystemExit(1)
    print(f"{label}: {seconds:.0f} s ({seconds / 60:.1f} min)   [log: {log}]", flush=True)
    return seconds


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--skip-ci", action="store_true", help="do not time .ci/run in a second clone")
    parser.add_argument("--keep", action="store_true", help="keep the clones")
    parser.add_argument("--no-record", action="store_true", help="do not add the figures to benchmarks/RESULTS.md")
    args = parser.parse_args(argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                          text=True).stdout.strip()
    print(f"fresh clones of {ROOT} (HEAD {head}), "
          f"{os.cpu_count()} cores, load {load:.1f} at the start", flush=True)
    parent = tempfile.mkdtemp(prefix="tetherlib-fresh-")
    figures = {}
    keep = args.keep
    try:
        first = clone(parent, "first")
        figures["venv + npm"] = timed("venv + npm (make venv node_modules)", ["make", "venv", "node_modules"], first,
                                      "setup.log")
        figures["make book"] = timed("make book", ["make", "book"], first, "book.log")
        figures["make test"] = timed("make test (book reused)", ["make", "test"], first, "test.log")
        lines = (first / "test.log").read_text().splitlines()
        slowest = next((k for k, line in enumerate(lines) if "slowest" in line and "durations" in line), None)
        if slowest is not None:
            print("\n".join("    " + line for line in lines[slowest:slowest + 18]), flush=True)
        if not args.skip_ci:
            second = clone(parent, "second")
            figures[".ci/run"] = timed(".ci/run (venv, npm, book, tests)", [".ci/run"], second, "ci.log")
    except SystemExit:
        keep = True  # a failed step's clone and log stay for a look
        raise
    finally:
        if keep:
            print(f"clones kept in {parent}")
        else:
            shutil.rmtree(parent, ignore_errors=True)
    print("\n| step | time | target |\n|---|---|---|")
    for label, seconds in figures.items():
        target = f"≤ {TARGETS_MIN[label]} min" if label in TARGETS_MIN else ""
        print(f"| {label} | {seconds / 60:.1f} min ({seconds:.0f} s) | {target} |")
    end_load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"\nload average {load:.1f} at the start, {end_load:.1f} at the end (other jobs on the machine slow every figure)")
    if not args.no_record:
        from _record import record  # benchmarks/_record.py (this script's folder is first on sys.path)

        times = {label: f"{seconds / 60:.1f} min ({seconds:.0f} s)" for label, seconds in figures.items()}
        record("bench_fresh_clone", times, f"clean clones, empty sweep and numba caches, download caches kept; "
               f"load {load:.1f} at the start, {end_load:.1f} at the end", commit_label=head or None)
    return 0


if __name__ == "__main__":
    sys.exit(main())
