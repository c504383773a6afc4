"""Speed of an eccentric map against a circular one, in alternating processes (prints figures; asserts nothing).

Run with ``.venv/bin/python benchmarks/bench_eccentric.py [--rounds N] [--maps M]``.  Each round starts one
fresh Python per case, the order alternating from round to round, each computing the user's map
``tetherlib.deployment_map(1.8332, 2.1891)`` (Table 1, row 3; rtol 1e-6 / atol 1e-9, one numba thread): one map to
load the kernels, then ``--blocks`` blocks of ``--maps`` maps, the best block kept.  The cases: the circular orbit,
and the same pair released at perigee and a quarter orbit later of orbits of e = 0.05 and 0.1; linear and exact
gravity (ε = 3.76e-4, f = 0.3).  The table gives each case's CPU time per map and the median (range) of its
per-round ratio to the circular map of the same gravity.  The figures are added to ``benchmarks/RESULTS.md``
(``--no-record``: not).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys

CHILD = r"""
import json, sys, time
import tetherlib
blocks, maps = int(sys.argv[1]), int(sys.argv[2])
options = dict(json.loads(sys.argv[3]), rtol=1e-6, atol=1e-9)
tetherlib.deployment_map(1.8332, 2.1891, **options)  # loads (or compiles) the kernels
best = []
for _ in range(blocks):
    start = time.process_time()
    for _ in range(maps):
        tetherlib.deployment_map(1.8332, 2.1891, **options)
    best.append((time.process_time() - start) / maps)
print(json.dumps(min(best)))
"""

EXACT = {"gravity": "exact", "length_ratio": 3.76e-4, "mass_fraction": 0.3}
CASES = {
    "circular, linear": {},
    "e = 0.05 at 90°, linear": {"eccentricity": 0.05, "true_anomaly_deg": 90.0},
    "e = 0.1 at perigee, linear": {"eccentricity": 0.1, "true_anomaly_deg": 0.0},
    "circular, exact": EXACT,
    "e = 0.1 at perigee, exact": dict(EXACT, eccentricity=0.1, true_anomaly_deg=0.0),
}


def measure(options, blocks, maps):
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    done = subprocess.run([sys.executable, "-c", CHILD, str(blocks), str(maps), json.dumps(options)],
                          capture_output=True, text=True, env=env, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=6, help="alternating rounds (default 6)")
    parser.add_argument("--maps", type=int, default=20, help="maps per block (default 20)")
    parser.add_argument("--blocks", type=int, default=3, help="blocks per process, best kept (default 3)")
    parser.add_argument("--no-record", action="store_true", help="do not add the figures to benchmarks/RESULTS.md")
    args = parser.parse_args()
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}; {args.rounds} rounds x {args.blocks} "
          f"blocks of {args.maps} maps, one numba thread", flush=True)
    times = {name: [] for name in CASES}
    for round_ in range(args.rounds):
        names = list(CASES) if round_ % 2 == 0 else list(reversed(CASES))
        for name in names:
            times[name].append(measure(CASES[name], args.blocks, args.maps))
        print(f"  round {round_ + 1}/{args.rounds} done (load {os.getloadavg()[0]:.1f})", flush=True)
    print()
    print("| per 37 x 37 map, CPU | time | ratio to the circular map: median (range) |")
    print("|---|---|---|")
    figures = {}
    for name, values in times.items():
        circle = times["circular, exact" if "exact" in name else "circular, linear"]
        ratios = [v / c for v, c in zip(values, circle)]
        span = f"{min(values) * 1e3:.2f}–{max(values) * 1e3:.2f} ms"
        ratio = f"{statistics.median(ratios):.2f} ({min(ratios):.2f}–{max(ratios):.2f})"
        print(f"| {name} | {span} | {ratio} |")
        figures[name] = f"{span}, ratio {ratio}"
    if not args.no_record:
        from _record import record  # benchmarks/_record.py (this script's folder is first on sys.path)

        record("bench_eccentric", figures)


if __name__ == "__main__":
    main()
