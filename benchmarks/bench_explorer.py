"""Speed of the book explorer's in-page integrator: one 37 × 37 map in headless Chromium (prints figures).

    .venv/bin/python benchmarks/bench_explorer.py [--repeats 30]

Loads ``tetherlib/explorer.js`` (the widget's ES module) into a blank page of Debian's
``/usr/bin/chromium`` through playwright, with the method's constants from
:func:`tetherlib.core.stepper.method_constants`, and times ``deploymentMap`` with the page's
``performance.now`` for a few pairs: at the explorer's tolerances (the library defaults, rtol 1e-8,
atol 1e-10) and at the speed table's rtol 1e-6 / atol 1e-9, and one 181 × 181 map (1° step).
After warm-up runs, it prints the
median and the fastest of ``--repeats`` maps, the mean accepted steps per trajectory, and the median
time of counting the worst and best IP's ties (``mapExtremes``, part of each map).
Asserts nothing.  The figures are added to ``benchmarks/RESULTS.md`` (``--no-record``: not).
"""

import argparse
import os
import platform

from tetherlib.core.constants import INITIAL_LENGTH
from tetherlib.core.stepper import method_constants
from tetherlib.options import DEFAULT_ATOL, DEFAULT_MAX_STEPS, DEFAULT_RTOL
from tetherlib.explorer import ESM

CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]
PAIRS = [(1.8332, 2.1891), (2.02, 2.87), (0.37, 0.55), (15.1, 150.7)]

TIMING = """async ([source, method, settings, pairs, repeats, stepDeg]) => {
  const url = URL.createObjectURL(new Blob([source], { type: "text/javascript" }));
  const { makeKernel, deploymentMap, mapExtremes } = await import(url);
  const kernel = makeKernel(method);
  const rows = [];
  for (const [lp0, tension] of pairs) {
    for (let k = 0; k < 3; k++) deploymentMap(kernel, lp0, tension, stepDeg, settings);   // warm-up (JIT)
    const times = [];
    let map;
    for (let k = 0; k < repeats; k++) {
      const started = performance.now();
      map = deploymentMap(kernel, lp0, tension, stepDeg, settings);
      times.push(performance.now() - started);
    }
    times.sort((a, b) => a - b);
    let steps = 0;
    for (let i = 1; i < map.n; i++) for (let j = (map.n - 1) / 2; j < map.n; j++) steps += map.steps[i * map.n + j];
    const ties = [];   // of it: counting the ties of the worst and best IP (explorer.extremes)
    for (let k = 0; k < repeats; k++) {
      const started = performance.now();
      mapExtremes(map.finalLength, map.outcome, map.angles, kernel.FAILED);
      ties.push(performance.now() - started);
    }
    ties.sort((a, b) => a - b);
    rows.push({ lp0, tension, median: times[Math.floor(repeats / 2)], fastest: times[0],
                trajectories: map.trajectories, steps: steps / map.trajectories, ad: map.ad,
                ties: ties[Math.floor(repeats / 2)] });
  }
  return { rows, userAgent: navigator.userAgent };
}"""


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=30, help="timed maps per pair (default 30)")
    parser.add_argument("--no-record", action="store_true", help="do not add the figures to benchmarks/RESULTS.md")
    args = parser.parse_args(argv)
    figures, browser_name = {}, "Chromium"
    from playwright.sync_api import sync_playwright

    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; load average "
          f"{os.getloadavg()[0]:.1f}")
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        page = browser.new_page()
        page.goto("about:blank")
        runs = [(5.0, DEFAULT_RTOL, DEFAULT_ATOL, PAIRS, args.repeats), (5.0, 1e-6, 1e-9, PAIRS, args.repeats),
                (1.0, DEFAULT_RTOL, DEFAULT_ATOL, PAIRS[1:2], 5)]
        for step_deg, rtol, atol, pairs, repeats in runs:
            settings = {"rtol": rtol, "atol": atol, "initialLength": INITIAL_LENGTH, "maxSteps": DEFAULT_MAX_STEPS,
                        "drag": 0.0}
            result = page.evaluate(TIMING, [ESM.read_text(), method_constants(), settings, pairs, repeats, step_deg])
            n = 2 * round(90 / step_deg) + 1
            browser_name = result["userAgent"].split(")")[-1].strip().split(" ")[0] or "Chromium"
            print(f"\none {n} x {n} map (IP step {step_deg:g} deg) in {browser_name}, "
                  f"rtol {rtol:g} / atol {atol:g} (median / fastest of {repeats}):")
            for row in result["rows"]:
                print(f"  (L'0, T0) = ({row['lp0']:g}, {row['tension']:g}): {row['median']:6.1f} ms / "
                      f"{row['fastest']:5.1f} ms   ({row['trajectories']} trajectories, "
                      f"{row['steps']:.1f} steps each, AD {row['ad']:.2f} %; ties counted in {row['ties']:.2f} ms)")
                figures[f"{n} x {n} map, rtol {rtol:g}, ({row['lp0']:g}, {row['tension']:g}), median / fastest"] = (
                    f"{row['median']:.1f} / {row['fastest']:.1f} ms")
        browser.close()
    if not args.no_record:
        from _record import record  # benchmarks/_record.py (this script's folder is first on sys.path)

        record("bench_explorer", figures, f"{browser_name}, one thread, performance.now; {args.repeats} maps per pair")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
