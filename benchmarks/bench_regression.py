"""Map speed of this checkout against a baseline commit, in alternating processes (prints figures).

Run with ``make bench`` or ``.venv/bin/python benchmarks/bench_regression.py [--baseline COMMIT]
[--rounds N] [--maps M] [--threads 1,2]``.  The baseline defaults to the commit named in
``benchmarks/baseline_commit.txt``.  It is checked out with ``git worktree add`` into a temporary
folder (removed at the end, as are both numba caches); the other side is this checkout's working
tree, uncommitted edits included.

Each round starts one fresh Python per checkout and numba thread count, baseline and this checkout
one after the other (the order alternating from round to round, so that the machine's other jobs
weigh on both alike).  Each process computes the user's map,
``tetherlib.deployment_map(1.8332, 2.1891)``, at the library defaults and at rtol 1e-6 / atol 1e-9:
one map to load the kernels, then ``--blocks`` blocks of ``--maps`` maps, the best block kept; CPU
(all threads of the process) and wall time per map.  The table gives each side's range over the
rounds and the median (and range) of the per-round ratio this checkout / baseline; a ratio
above 1 is a slowdown.  Both sides must give the same final lengths, or the script says so.

Then issue 33's targets for this checkout on 2 threads (:mod:`_targets`): the map at rtol 1e-6 ≤ 0.75 ms wall and
≤ 1.2 ms CPU, at the library defaults ≤ 1.4 ms wall, each with its median and range over the rounds and "met" or
"missed" (with ``--threads`` lacking 2, the targets are not judged).
"""

import argparse
import json
import os
import pathlib
import shutil
import statistics
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]
BASELINE_FILE = ROOT / "benchmarks" / "baseline_commit.txt"
SETTINGS = (("defaults", None, None), ("rtol 1e-6", 1e-6, 1e-9))

CHILD = r"""
import hashlib, json, sys, time
import numpy as np
import tetherlib
blocks, maps = int(sys.argv[1]), int(sys.argv[2])
settings = json.loads(sys.argv[3])
out = {}
for label, rtol, atol in settings:
    options = {} if rtol is None else {"rtol": rtol, "atol": atol}
    first = tetherlib.deployment_map(1.8332, 2.1891, **options)  # loads (or compiles) the kernels
    cpu, wall = [], []
    for _ in range(blocks):
        c0, w0 = time.process_time(), time.perf_counter()
        for _ in range(maps):
            tetherlib.deployment_map(1.8332, 2.1891, **options)
        cpu.append((time.process_time() - c0) / maps)
        wall.append((time.perf_counter() - w0) / maps)
    digest = hashlib.sha256(np.ascontiguousarray(first.final_length).tobytes()).hexdigest()[:16]
    out[label] = {"cpu": min(cpu), "wall": min(wall), "digest": digest}
print(json.dumps(out))
"""


def baseline_commit():
    """The commit in ``benchmarks/baseline_commit.txt`` (its first line that is not a ``#`` comment)."""
    for line in BASELINE_FILE.read_text().splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            return line.split()[0]
    raise SystemExit(f"{BASELINE_FILE}: no commit named")


def measure(source, cache, threads, blocks, maps):
    env = dict(os.environ, PYTHONPATH=str(source), NUMBA_CACHE_DIR=str(cache), NUMBA_NUM_THREADS=str(threads))
    env.pop("NUMBA_DISABLE_JIT", None)
    out = subprocess.run([sys.executable, "-c", CHILD, str(blocks), str(maps), json.dumps(SETTINGS)], cwd=source,
                         env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"timing run in {source} failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.splitlines()[-1])


def span(values, scale=1e3):
    low, high = min(values) * scale, max(values) * scale
    return f"{low:.2f}–{high:.2f} ms" if f"{low:.2f}" != f"{high:.2f}" else f"{low:.2f} ms"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", help="commit to compare with (default: benchmarks/baseline_commit.txt)")
    parser.add_argument("--rounds", type=int, default=10, help="alternating rounds (default 10)")
    parser.add_argument("--maps", type=int, default=40, help="maps per block (default 40)")
    parser.add_argument("--blocks", type=int, default=3, help="blocks per process, best kept (default 3)")
    parser.add_argument("--threads", default="1,2", help="numba thread counts, comma-separated (default 1,2)")
    parser.add_argument("--no-record", action="store_true", help="do not add the figures to benchmarks/RESULTS.md")
    args = parser.parse_args()
    commit = args.baseline or baseline_commit()
    threads = [int(t) for t in args.threads.split(",")]
    resolved = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", commit], capture_output=True,
                              text=True, check=True).stdout.strip()
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                          check=True).stdout.strip()
    dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True, check=True).stdout.strip()
    here = f"{head}{' + edits' if dirty else ''}"
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}; baseline {resolved} against this "
          f"checkout ({here}); {args.rounds} rounds x {args.blocks} blocks of {args.maps} maps, best block per process",
          flush=True)
    temporary = pathlib.Path(tempfile.mkdtemp(prefix="tetherlib-bench-"))
    baseline = temporary / "baseline"
    try:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "--quiet", str(baseline), commit],
                       check=True)
        sides = {"baseline": (baseline, temporary / "numba-baseline"), "head": (ROOT, temporary / "numba-head")}
        results = {(side, t): [] for side in sides for t in threads}
        for side, (source, cache) in sides.items():  # compile once into each cache, untimed
            measure(source, cache, threads[0], 1, 1)
        for round_ in range(args.rounds):
            order = ("baseline", "head") if round_ % 2 == 0 else ("head", "baseline")
            for t in threads:
                for side in order:
                    results[side, t].append(measure(*sides[side], t, args.blocks, args.maps))
            print(f"  round {round_ + 1}/{args.rounds} done (load {os.getloadavg()[0]:.1f})", flush=True)
    finally:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(baseline)], capture_output=True)
        subprocess.run(["git", "-C", str(ROOT), "worktree", "prune"], capture_output=True)
        shutil.rmtree(temporary, ignore_errors=True)
    print()
    print(f"| per 37 x 37 map | {resolved} | {here} | {here} / {resolved}: median (range) |")
    print("|---|---|---|---|")
    same = True
    figures = {}
    for t in threads:
        for label, _, _ in SETTINGS:
            for measure_name, what in (("cpu", "CPU (all threads)"), ("wall", "wall")):
                old = [r[label][measure_name] for r in results["baseline", t]]
                new = [r[label][measure_name] for r in results["head", t]]
                ratios = [n / o for n, o in zip(new, old)]
                row = f"{what}, {t} numba thread{'s' if t > 1 else ''}, {label}"
                ratio = f"{statistics.median(ratios):.2f} ({min(ratios):.2f}–{max(ratios):.2f})"
                print(f"| {row} | {span(old)} | {span(new)} | {ratio} |")
                figures[row] = f"{resolved} {span(old)}, this checkout {span(new)}, ratio {ratio}"
            digests = {r[label]["digest"] for side in sides for r in results[side, t]}
            same = same and len(digests) == 1
    print()
    print("final lengths identical on both sides (bit for bit):" if same else "final lengths DIFFER between the sides:",
          same)
    if 2 in threads:
        from _targets import MAP_TARGETS, verdict  # benchmarks/_targets.py

        print(f"\nissue 33's targets, this checkout ({here}), 2 numba threads, load average {os.getloadavg()[0]:.1f}:")
        for (label, measure_name), limit in MAP_TARGETS.items():
            row = f"target: map, {label}, {measure_name}, 2 numba threads"
            figures[row] = verdict([r[label][measure_name] for r in results["head", 2]], limit)
            print(f"  {row}: {figures[row]}")
    if not args.no_record:
        from _record import record  # benchmarks/_record.py (this script's folder is first on sys.path)

        figures["final lengths bit for bit equal"] = same
        record("bench_regression", figures, f"per 37 x 37 map, this checkout against {resolved}; {args.rounds} "
               f"alternating rounds x {args.blocks} blocks of {args.maps} maps, best block per process")
    return 0


if __name__ == "__main__":
    sys.exit(main())
