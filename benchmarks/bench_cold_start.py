"""The first map after installing: numba's compile time with an empty cache (prints figures).

Run with ``.venv/bin/python benchmarks/bench_cold_start.py [--repeats N] [--source DIR]``.
Each repeat starts a fresh Python with a fresh ``NUMBA_CACHE_DIR``, imports tetherlib and
computes one default 37 × 37 map with the package's own compiled kernel turned off
(``TETHERLIB_SHIPPED_KERNELS=0``: "compiled", what a CPU unlike the development machine's sees), then
does the same again with that cache (warm), then with that cache from a copy of the package in
another folder, its files newer (a fresh clone or a reinstall on the same machine:
``tetherlib.core._numba.kernel_cache``), then with another empty cache and the shipped kernel on
("shipped": a fresh clone or install on a CPU like the development machine's,
``tetherlib/data/kernels``); wall and CPU seconds (the CPU figure is less disturbed by other jobs on
the machine), and issue 33's targets for the first map (under 2 s of CPU here, under 3 s on any machine of this
kind: both the shipped path's, since machines of a kind share the CPU and Python; the compiled path, a CPU unlike
this one's, is reported beside them).  Then
one cold run records where the compile time goes: the CPU seconds of numba's loading its
implementations (:func:`tetherlib.core._numba.registries_loaded`), of each kernel's own typing
and lowering (callees excluded; :mod:`tetherlib.core.kernel`), of each numba dispatcher's (the
map's, with LLVM optimising and emitting everything in it) and of LLVM.  ``--source`` imports tetherlib from another
checkout (e.g. ``git worktree add /tmp/before <commit>``) to compare.

``--instructions`` counts instead the machine instructions of one cold start (and of numba's own
start: its import and a one-line function), under valgrind's callgrind (about 5 minutes each; valgrind
is a Debian package, not installed by ``make``).  Unlike CPU seconds, the count does not move when
other jobs share the machine, so it compares two versions on a busy or virtual machine.

The figures are added to ``benchmarks/RESULTS.md`` (``--no-record``: not).
"""

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile

from _targets import verdict  # benchmarks/_targets.py (this script's folder is first on sys.path)

TIMED = """
import resource, time
t0 = time.perf_counter()
import tetherlib
t1 = time.perf_counter()
c1 = time.process_time()
tetherlib.deployment_map(1.8332, 2.1891)
t2 = time.perf_counter()
usage = resource.getrusage(resource.RUSAGE_SELF)
print(t1 - t0, t2 - t1, c1, usage.ru_utime + usage.ru_stime)
"""

WHERE = """
import collections, time
from numba.core import event
c0 = time.process_time()
import tetherlib
c1 = time.process_time()
from tetherlib.core import _numba
stack, own, count, llvm = [], collections.Counter(), collections.Counter(), [0.0, None]

def start():
    stack.append([time.process_time(), 0.0])

def end(name):
    begun, children = stack.pop()
    total = time.process_time() - begun
    own[name] += total - children
    count[name] += 1
    if stack:
        stack[-1][1] += total

class Compile(event.Listener):  # a numba dispatcher: the kernel of a map (and any of numba's own it calls)
    def on_start(self, ev):
        start()

    def on_end(self, ev):
        end(ev.data["dispatcher"].py_func.__qualname__)

class Llvm(event.Listener):
    def on_start(self, ev):
        llvm[1] = time.process_time()

    def on_end(self, ev):
        llvm[0] += time.process_time() - llvm[1]

compile_kernel = _numba.compile_into

def timed(context, library, py_func, signature, *options):  # a kernel compiled into the map's dispatcher: deploy, ...
    start()
    try:
        return compile_kernel(context, library, py_func, signature, *options)
    finally:
        end(py_func.__qualname__)

_numba.compile_into = timed
load_registries = getattr(_numba, "registries_loaded", None)  # (not in tetherlib before issue 33)

def registries_timed():  # numba's implementations, loaded before its first compilation (or cache load)
    start()
    try:
        return load_registries()
    finally:
        end("numba's implementations loaded")

if load_registries is not None:
    _numba.registries_loaded = registries_timed
event.register("numba:compile", Compile())
event.register("numba:llvm_lock", Llvm())
c2 = time.process_time()
tetherlib.deployment_map(1.8332, 2.1891)
c3 = time.process_time()
print(f"  import tetherlib: {c1 - c0:.2f} s; first map: {c3 - c2:.2f} s, of which LLVM {llvm[0]:.2f} s")
for name, seconds in own.most_common():
    print(f"    {name:26s} x{count[name]}  {seconds:.2f} s")
"""


BASELINE = """
import numba
numba.njit(lambda x: x + 1.0)(1.0)
"""

COLD = """
import tetherlib
tetherlib.deployment_map(1.8332, 2.1891)
"""


def instructions(code, env, cwd):
    """{shared object: instructions} of running ``code`` under callgrind, and the total."""
    with tempfile.TemporaryDirectory(prefix="callgrind-") as folder:
        profile = os.path.join(folder, "callgrind.out")
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={profile}", sys.executable, "-c", code],
                       env=env, cwd=cwd, capture_output=True, text=True, check=True)
        report = subprocess.run(["callgrind_annotate", "--threshold=100", profile], capture_output=True, text=True,
                                check=True).stdout
    total = int(re.search(r"([\d,]+)\s+\(?[\d.%]*\)?\s*PROGRAM TOTALS", report).group(1).replace(",", ""))
    by_object = {}
    for line in report.splitlines():
        if (match := re.match(r"\s*([\d,]+)\s.*\[(.+)\]\s*$", line)):
            name = os.path.basename(match.group(2))
            by_object[name] = by_object.get(name, 0) + int(match.group(1).replace(",", ""))
    return total, by_object


def count_instructions(env, cwd):
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        sys.exit("--instructions needs valgrind (Debian: apt install valgrind)")
    print("instructions (callgrind), 10⁹:", flush=True)
    figures = {}
    for label, code in (("numba's own start (import, one tiny function)", BASELINE),
                        ("cold start: import tetherlib + first default map", COLD)):
        with tempfile.TemporaryDirectory(prefix="numba-cold-") as cache:
            total, by_object = instructions(code, dict(env, NUMBA_CACHE_DIR=cache, TETHERLIB_SHIPPED_KERNELS="0"), cwd)
        python = sum(n for name, n in by_object.items() if name.startswith("libpython"))
        llvm = by_object.get("libllvmlite.so", 0)
        counted = f"{total / 1e9:.2f} (Python {python / 1e9:.2f}, LLVM {llvm / 1e9:.2f})"
        print(f"  {label}: {counted}", flush=True)
        figures[f"{label}, 10⁹ instructions"] = counted
    return figures


def bytecode():
    """Whether numba's modules have their .pyc files (the Makefile's `uv pip install --compile-bytecode`): without
    them every import compiles numba's sources, once, or every time where PYTHONDONTWRITEBYTECODE is set."""
    import importlib.util

    source = importlib.util.find_spec("numba").origin  # found, not imported
    written = os.path.exists(importlib.util.cache_from_source(source))
    never = " (PYTHONDONTWRITEBYTECODE is set: never written)" if sys.flags.dont_write_bytecode else ""
    return f"numba's bytecode {'compiled' if written else 'not compiled' + never}"


def copy_of_package(source, folder):
    """A copy of the package that ``source`` (or this checkout) imports, in ``folder``, as a fresh clone has it (its
    files written now, no ``__pycache__``); the folder to put on ``PYTHONPATH``."""
    import importlib.util

    if source:
        package = os.path.join(os.path.abspath(source), "tetherlib")
    else:
        package = os.path.dirname(importlib.util.find_spec("tetherlib").origin)
    shutil.copytree(package, os.path.join(folder, "tetherlib"),
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    return folder


def own_bytecode():
    """Whether Python writes tetherlib's own .pyc files (not where PYTHONDONTWRITEBYTECODE is set: then every import
    compiles the package's sources, about 0.05–0.1 s)."""
    return "tetherlib's bytecode " + ("never written (PYTHONDONTWRITEBYTECODE)" if sys.flags.dont_write_bytecode
                                      else "written on first import")


def run(code, env, cwd):
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=cwd, capture_output=True, text=True,
                         check=True)
    return out.stdout


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--source", help="a checkout whose tetherlib to import instead of this one")
    parser.add_argument("--instructions", action="store_true",
                        help="count the instructions of one cold start under valgrind instead (about 10 min)")
    parser.add_argument("--no-record", action="store_true", help="do not add the figures to benchmarks/RESULTS.md")
    args = parser.parse_args()
    env = dict(os.environ)
    cwd = None
    if args.source:  # first on sys.path: `python -c` puts the working folder there
        cwd = env["PYTHONPATH"] = os.path.abspath(args.source)
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}; tetherlib from "
          f"{args.source or 'this checkout'}; {bytecode()}; {own_bytecode()}")
    note = f"tetherlib from {args.source or 'this checkout'}; {bytecode()}; {own_bytecode()}"
    if args.instructions:
        figures = count_instructions(env, cwd)
        if not args.no_record:
            save(figures, note, args.source)
        return
    figures = {}
    first_map_cpu = {label: [] for label in ("compiled", "warm", "fresh clone", "shipped")}
    for repeat in range(args.repeats):
        with tempfile.TemporaryDirectory(prefix="numba-cold-") as cache, \
                tempfile.TemporaryDirectory(prefix="tetherlib-clone-") as clone:
            compiling = dict(env, NUMBA_CACHE_DIR=cache, TETHERLIB_SHIPPED_KERNELS="0")
            rows = []
            for label in ("compiled", "warm", "fresh clone", "shipped"):
                run_env, run_cwd = compiling, cwd
                if label == "fresh clone":
                    run_env, run_cwd = dict(compiling, PYTHONPATH=copy_of_package(args.source, clone)), clone
                elif label == "shipped":
                    run_env = dict(env, NUMBA_CACHE_DIR=os.path.join(cache, "shipped"))
                imported, mapped, import_cpu, cpu = (float(x) for x in run(TIMED, run_env, run_cwd).split())
                first_map_cpu[label].append(cpu)
                rows.append(f"{label}: import {imported:.2f} s + first map {mapped:.2f} s wall, "
                            f"{cpu:.2f} s CPU ({import_cpu:.2f} s of it importing)")
        print("  " + " | ".join(rows), flush=True)
        figures[f"run {repeat + 1}"] = " | ".join(rows)
    # Issue 33: under 2 s of CPU on the development machine, under 3 s on any machine of its kind.  Machines of a
    # kind share the CPU and Python, so the shipped kernel loads on each of them: both targets are the shipped path's.
    for key, limit, where in (("target, first map here", 2.0, "this machine (the shipped kernel)"),
                              ("target, first map on this kind", 3.0, "any machine of this kind (the shipped kernel)")):
        line = f"first map, CPU seconds, {where}: " + verdict(first_map_cpu["shipped"], limit, scale=1.0, unit="s")
        print(line)
        figures[key] = line
    compiled = first_map_cpu["compiled"]
    line = (f"first map, CPU seconds, on a CPU unlike the shipped kernel's (numba compiles it; no target of issue 33): "
            f"median {statistics.median(compiled):.2f} s (range {min(compiled):.2f}–{max(compiled):.2f})")
    print(line)
    figures["first map compiled"] = line
    with tempfile.TemporaryDirectory(prefix="numba-cold-") as cache:
        env["NUMBA_CACHE_DIR"] = cache
        env["TETHERLIB_SHIPPED_KERNELS"] = "0"  # where a compilation's time goes
        print("where a cold start's CPU time goes:")
        where = run(WHERE, env, cwd)
        print(where, end="")
    figures["where the CPU time goes"] = "; ".join(line.strip() for line in where.splitlines())
    if not args.no_record:
        save(figures, note, args.source)


def save(figures, note, source):
    """The figures into benchmarks/RESULTS.md; measured on another checkout (``--source``), its commit."""
    from _record import record  # benchmarks/_record.py (this script's folder is first on sys.path)

    label = None
    if source:
        head = subprocess.run(["git", "-C", source, "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
        label = f"{head.stdout.strip() or 'unknown commit'} (--source {source})"
    record("bench_cold_start", figures, note, commit_label=label)


if __name__ == "__main__":
    main()
