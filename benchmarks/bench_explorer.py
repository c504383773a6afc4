"""The book's explorer, timed in headless Chromium and in a kernel (prints figures).

    .venv/bin/python benchmarks/bench_explorer.py [--repeats 30] [--loads 9] [--requests 15]
                                                  [--parts maps,workers,page,run-all]

Four parts (``--parts``, default all):

* ``maps``: the in-page integrator.  Loads ``tetherlib/explorer.js`` (the widget's ES module) into a blank
  page of Debian's ``/usr/bin/chromium`` through playwright, with the method's constants from
  :func:`tetherlib.core.stepper.method_constants`, and times ``deploymentMap`` with the page's
  ``performance.now`` for a few pairs: at the explorer's tolerances (the library defaults, rtol 1e-8,
  atol 1e-10) and at the speed table's rtol 1e-6 / atol 1e-9, and one 181 × 181 map (1° step).  After
  warm-up runs, it prints the median and the fastest of ``--repeats`` maps, the mean accepted steps per
  trajectory, and the median time of counting the worst and best IP's ties (``mapExtremes``, part of each map).
* ``workers``: the widget's 1° grid (181 × 181 IPs, 16 380 trajectories) from request to results: the
  explorer rendered in a blank page (``tools/explorer_harness.py``: the module from a blob URL, as in
  JupyterLab, no built book needed), its IP step switched between 5° and 1° ``--requests`` times, each
  1° map timed with the page's ``performance.now`` from the select's ``change`` event to the widget's
  ``tetherlib-map`` event (the map integrated over the page's Web Workers, assembled and drawn).  The
  same in a second page whose ``Worker`` is removed (the in-thread fallback, one thread), the two pages
  taking turns request by request, the first a second after the first map is shown (the workers warm up
  then, ``WARM_UP_STEP`` in explorer.js).  The first request of each is shown apart; the median and the
  range of the rest, the workers used and ``navigator.hardwareConcurrency``, and the target (≤ 150 ms).
  On Linux also the CPU time of each renderer thread during the 1° requests (``/proc/*/task/*/schedstat``):
  the page's main thread and each worker per request, and their sum along the critical path (main thread
  plus the busiest worker), which waits for a core do not lengthen: what an idle machine would take.
* ``page``: the built book's explorer page (``_build/html``, served on 127.0.0.1), opened ``--loads`` times,
  each in a fresh browser context (an empty cache), left alone: the first contentful paint (the page's
  text), the page's ``load`` event and when the explorer has drawn its first map (``tetherlibLastMap.drawnAt``),
  all from the start of the navigation, and the first map's delay after ``load``; and the CPU time of the
  page's main thread up to the first map, and from ``load`` to it (Chromium's task durations in thread
  time, read when ``load`` fires and just after the first map): on a shared machine the wall times include
  waiting for a core, the CPU times do not, so they tell what a quiet machine would take.  Medians and ranges.
* ``run-all``: the chapter's first *Run All* on a fresh clone: a ``git clone`` of this checkout's HEAD, its
  bytecode compiled (as ``make lab`` does), then ``book/05_explorer.ipynb`` run by papermill in a fresh
  kernel of this venv importing ``tetherlib`` and ``studies`` from the clone (so numba's cache is empty)
  with an empty sweep cache: the cells' time (what a reader waits for after *Run All*, the kernel started),
  the slowest cell, and papermill's whole run (the kernel's start included) in wall and CPU seconds.

Asserts nothing.  The figures are added to ``benchmarks/RESULTS.md`` (``--no-record``: not), with the
machine's load average: the page and run-all figures are a shared machine's unless it was quiet.
"""

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tetherlib.core.constants import INITIAL_LENGTH
from tetherlib.core.stepper import method_constants
from tetherlib.options import DEFAULT_ATOL, DEFAULT_MAX_STEPS, DEFAULT_RTOL
from tetherlib.explorer import ESM

ROOT = Path(__file__).resolve().parents[1]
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


PAGE_TIMING = """() => new Promise(resolve => {
  const poll = () => {
    const root = document.querySelector('.tetherlib-explorer'), nav = performance.getEntriesByType('navigation')[0];
    if (root && root.tetherlibLastMap && nav && nav.loadEventStart > 0) {
      const paint = performance.getEntriesByType('paint').find(e => e.name === 'first-contentful-paint');
      resolve({ fcp: paint ? paint.startTime : null, dcl: nav.domContentLoadedEventStart, load: nav.loadEventStart,
                drawn: root.tetherlibLastMap.drawnAt, n: root.tetherlibLastMap.n });
    } else setTimeout(poll, 20);
  };
  poll();
})"""


def time_maps(page, repeats, figures):
    """The ``maps`` part: one map's time in the page, for each pair and setting."""
    browser_name = "Chromium"
    runs = [(5.0, DEFAULT_RTOL, DEFAULT_ATOL, PAIRS, repeats), (5.0, 1e-6, 1e-9, PAIRS, repeats),
            (1.0, DEFAULT_RTOL, DEFAULT_ATOL, PAIRS[1:2], 5)]
    for step_deg, rtol, atol, pairs, count in runs:
        settings = {"rtol": rtol, "atol": atol, "initialLength": INITIAL_LENGTH, "maxSteps": DEFAULT_MAX_STEPS,
                    "drag": 0.0}
        result = page.evaluate(TIMING, [ESM.read_text(), method_constants(), settings, pairs, count, step_deg])
        n = 2 * round(90 / step_deg) + 1
        browser_name = result["userAgent"].split(")")[-1].strip().split(" ")[0] or "Chromium"
        print(f"\none {n} x {n} map (IP step {step_deg:g} deg) in {browser_name}, "
              f"rtol {rtol:g} / atol {atol:g} (median / fastest of {count}):")
        for row in result["rows"]:
            print(f"  (L'0, T0) = ({row['lp0']:g}, {row['tension']:g}): {row['median']:6.1f} ms / "
                  f"{row['fastest']:5.1f} ms   ({row['trajectories']} trajectories, "
                  f"{row['steps']:.1f} steps each, AD {row['ad']:.2f} %; ties counted in {row['ties']:.2f} ms)")
            figures[f"{n} x {n} map, rtol {rtol:g}, ({row['lp0']:g}, {row['tension']:g}), median / fastest"] = (
                f"{row['median']:.1f} / {row['fastest']:.1f} ms")
    return browser_name


REQUEST = """() => new Promise(resolve => {
  const root = window.explorerRoot, select = root.querySelector('.tl-step');
  const step = root.tetherlibLastMap.stepDeg === 1 ? '5' : '1';
  root.addEventListener('tetherlib-map', e => resolve({ ms: performance.now() - started, n: e.detail.n,
                                                        workers: e.detail.workers }), { once: true });
  const started = performance.now();
  select.value = step;
  select.dispatchEvent(new Event('change'));
})"""


def renderer_threads():
    """{(pid, tid, name): CPU seconds} of every thread of Chromium's renderer processes (Linux ``schedstat``,
    nanoseconds on a core; ``{}`` elsewhere): what each worker and the page's main thread ran, waits excluded."""
    out = {}
    for task in Path("/proc").glob("[0-9]*/task/[0-9]*"):
        try:
            if b"--type=renderer" not in (task.parents[1] / "cmdline").read_bytes():
                continue
            out[(task.parents[1].name, task.name, (task / "comm").read_text().strip())] = (
                int((task / "schedstat").read_text().split()[0]) * 1e-9)
        except (OSError, ValueError, IndexError):
            continue
    return out


def time_workers(browser, requests, figures, target_ms=150.0):
    """The ``workers`` part: the widget's 181 x 181 map from request to results, over workers and in one thread."""
    sys.path.insert(0, str(ROOT / "tools"))
    from explorer_harness import open_explorer, widget_state

    state = widget_state(step_deg=5.0)
    pages = {}
    for name in ("workers", "one thread"):
        context = browser.new_context()
        page = context.new_page()
        if name == "one thread":
            page.add_init_script("delete window.Worker;")
        open_explorer(page, state)
        pages[name] = page
    pages["workers"].wait_for_timeout(1000)   # a reader's first request comes after the first map is shown
    cores = pages["workers"].evaluate("navigator.hardwareConcurrency")
    times = {name: [] for name in pages}
    cpu = {name: {} for name in pages}   # thread -> CPU seconds during the timed 1-deg requests
    used = {}
    for _ in range(requests):
        for name, page in pages.items():
            for _ in range(2):   # 5 deg -> 1 deg (timed) or 1 deg -> 5 deg, then the other
                before = renderer_threads()
                row = page.evaluate(REQUEST)
                after = renderer_threads()
                if row["n"] == 181:
                    times[name].append(row["ms"])
                    used[name] = row["workers"]
                    for thread, seconds in after.items():
                        cpu[name][thread] = cpu[name].get(thread, 0.0) + seconds - before.get(thread, 0.0)
    print(f"\nthe widget's 181 x 181 map (16 380 trajectories, library defaults), request to results drawn, "
          f"{requests} requests (navigator.hardwareConcurrency {cores}; the pages take turns):")
    for name, values in times.items():
        rest = values[1:]
        how = f"{used[name]} workers" if used[name] else "this thread"
        print(f"  {name:10s} ({how}): first {values[0]:.0f} ms, then {spread(rest)}")
        figures[f"181 x 181 widget map, request to results, {name} ({how})"] = (
            f"{spread(rest)}; first request {values[0]:.0f} ms")
        # CPU per request (all requests, the first included): the page's main thread and each worker
        per = {thread: 1e3 * seconds / len(values) for thread, seconds in cpu[name].items() if seconds > 0}
        workers = sorted((ms for (_, _, comm), ms in per.items() if comm.startswith("DedicatedWorker")), reverse=True)
        main = max((ms for (pid, tid, _), ms in per.items() if pid == tid), default=None)
        if main is not None:
            path = main + (workers[0] if workers else 0.0)
            text = (f"main thread {main:.0f} ms" + (f", workers {' / '.join(f'{ms:.0f}' for ms in workers)} ms"
                                                     if workers else "") + f"; main + busiest worker {path:.0f} ms")
            print(f"  {'':10s} CPU per request: {text}")
            figures[f"181 x 181 widget map, CPU per request, {name}"] = text
    median = statistics.median(times["workers"][1:])
    verdict = "met" if median <= target_ms else "not met"
    print(f"  target <= {target_ms:.0f} ms over workers: {verdict} (median {median:.0f} ms, load average "
          f"{os.getloadavg()[0]:.1f}); speed-up over one thread "
          f"{statistics.median(times['one thread'][1:]) / median:.2f}x")
    figures[f"181 x 181 widget map over workers: target <= {target_ms:.0f} ms"] = (
        f"{verdict} (median {median:.0f} ms, {cores} cores reported, load average {os.getloadavg()[0]:.1f})")
    for page in pages.values():
        page.context.close()


def cpu_seconds(session):
    """The page's main-thread CPU seconds so far: Chromium's TaskDuration measured in thread time
    (``Performance.enable`` with ``timeDomain="threadTicks"``), which waits for a core do not count."""
    return next(m["value"] for m in session.send("Performance.getMetrics")["metrics"] if m["name"] == "TaskDuration")


def spread(values, unit="ms", digits=0):
    """``median (fastest–slowest) unit`` of ``values``."""
    return (f"{statistics.median(values):.{digits}f} ({min(values):.{digits}f}–{max(values):.{digits}f}) {unit}")


def time_page(browser, loads, figures, html=ROOT / "_build" / "html"):
    """The ``page`` part: the explorer page opened ``loads`` times, each in a fresh context."""
    sys.path.insert(0, str(ROOT / "tests"))
    from conftest import serve_directory   # tests/conftest.py: the browser tests' server

    if not (html / "book" / "05_explorer.html").exists():
        print(f"\npage: no built book in {html} (make book, or tools/build_book.py --fast): skipped")
        return
    rows = []
    with serve_directory(html) as url:
        for _ in range(loads):
            context = browser.new_context(viewport={"width": 1280, "height": 900})
            page = context.new_page()
            session = context.new_cdp_session(page)
            session.send("Performance.enable", {"timeDomain": "threadTicks"})
            at_load = []
            page.on("load", lambda: at_load.append(cpu_seconds(session)))
            page.goto(url + "book/05_explorer.html", wait_until="commit")
            row = page.evaluate(PAGE_TIMING)
            row["cpu"] = 1e3 * cpu_seconds(session)   # read just after the first map (that reply's time is in it)
            row["cpu_load"] = 1e3 * at_load[0] if at_load else None
            rows.append(row)
            context.close()
    after = [r["drawn"] - r["load"] for r in rows]
    print(f"\nthe explorer page opened {loads} times (fresh contexts; a {rows[0]['n']} x {rows[0]['n']} first map), "
          "ms from the start of the navigation, median (fastest-slowest):")
    for name, key in (("first contentful paint (the text)", "fcp"), ("DOMContentLoaded", "dcl"),
                      ("load event", "load"), ("first map drawn", "drawn")):
        values = [r[key] for r in rows if r[key] is not None]
        print(f"  {name:36s} {spread(values)}")
        figures[f"explorer page: {name}, from navigation"] = spread(values)
    print(f"  {'first map drawn after the load event':36s} {spread(after)}")
    figures["explorer page: first map drawn after the load event"] = spread(after)
    whole = [r["cpu"] for r in rows]
    tail = [r["cpu"] - r["cpu_load"] for r in rows if r["cpu_load"] is not None]
    print(f"  main-thread CPU (thread time), from the start to the first map: {spread(whole)}")
    figures["explorer page: main-thread CPU, start to first map"] = spread(whole)
    if tail:
        print(f"  main-thread CPU (thread time), from the load event to the first map: {spread(tail)}")
        figures["explorer page: main-thread CPU, load event to first map"] = spread(tail)


def time_run_all(figures):
    """The ``run-all`` part: chapter 05 run whole on a fresh clone of HEAD (empty numba and sweep caches)."""
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    with tempfile.TemporaryDirectory(prefix="tetherlib-run-all-") as folder:
        clone = Path(folder) / "clone"
        subprocess.run(["git", "clone", "--quiet", "--no-local", str(ROOT), str(clone)], check=True)
        subprocess.run([sys.executable, "-m", "compileall", "-q", "tetherlib", "book/studies"], cwd=clone, check=True,
                       stdout=subprocess.DEVNULL)
        env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "TETHERLIB_PROGRESS", "TQDM_DISABLE")}
        env.update(PYTHONPATH=os.pathsep.join([str(clone), str(clone / "book")]),
                   TETHERLIB_CACHE_DIR=str(Path(folder) / "sweep-cache"),
                   PATH=os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")]))
        out = Path(folder) / "out.ipynb"
        started, children = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run([str(Path(sys.executable).with_name("papermill")), "-k", "python3", "--cwd", str(clone / "book"),
                        str(clone / "book" / "05_explorer.ipynb"), str(out), "--no-progress-bar"], env=env, check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        wall = time.perf_counter() - started
        usage = resource.getrusage(resource.RUSAGE_CHILDREN)   # papermill and its kernel, both waited for
        cpu = usage.ru_utime + usage.ru_stime - children.ru_utime - children.ru_stime
        cells = [c for c in json.loads(out.read_text())["cells"] if c["cell_type"] == "code"]
        durations = [c["metadata"]["papermill"]["duration"] or 0.0 for c in cells]
        run_all = sum(durations)
        slowest = max(range(len(cells)), key=lambda i: durations[i])
        lines = [line for line in "".join(cells[slowest]["source"]).splitlines()
                 if line.strip() and not line.lstrip().startswith(("#", "import ", "from "))]
        first_line = (lines or ["(imports only)"])[0].strip()   # what the cell does, past its imports
        print(f"\nfirst Run All of book/05_explorer.ipynb on a fresh clone of {head} (empty numba and sweep caches):")
        print(f"  the cells: {run_all:.1f} s; the slowest, {durations[slowest]:.1f} s: {first_line!r}")
        print(f"  papermill's whole run (kernel start included): {wall:.1f} s, {cpu:.1f} s of CPU (papermill and the kernel;"
              " less disturbed by other jobs than the wall time)")
        figures["first Run All of 05_explorer on a fresh clone (cells)"] = f"{run_all:.1f} s"
        figures["its slowest cell"] = f"{durations[slowest]:.1f} s ({first_line})"
        figures["papermill's whole run, kernel start included"] = f"{wall:.1f} s wall, {cpu:.1f} s CPU"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=30, help="timed maps per pair (default 30)")
    parser.add_argument("--loads", type=int, default=9, help="times the explorer page is opened (default 9)")
    parser.add_argument("--requests", type=int, default=15, help="timed 1-deg requests per page (default 15)")
    parser.add_argument("--parts", default="maps,workers,page,run-all",
                        help="which parts (default: maps,workers,page,run-all)")
    parser.add_argument("--no-record", action="store_true", help="do not add the figures to benchmarks/RESULTS.md")
    args = parser.parse_args(argv)
    parts = {part.strip() for part in args.parts.split(",") if part.strip()}
    unknown = parts - {"maps", "workers", "page", "run-all"}
    if unknown:
        parser.error(f"unknown parts: {', '.join(sorted(unknown))}")
    figures, browser_name = {}, "Chromium"
    from playwright.sync_api import sync_playwright

    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; load average "
          f"{os.getloadavg()[0]:.1f}")
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        if "maps" in parts:
            page = browser.new_page()
            page.goto("about:blank")
            browser_name = time_maps(page, args.repeats, figures)
            page.close()
        if "workers" in parts:
            time_workers(browser, args.requests, figures)
        if "page" in parts:
            time_page(browser, args.loads, figures)
        browser.close()
    if "run-all" in parts:
        time_run_all(figures)
    print(f"load average at the end: {os.getloadavg()[0]:.1f}")
    if not args.no_record and figures:
        from _record import record  # benchmarks/_record.py (this script's folder is first on sys.path)

        record("bench_explorer", figures, f"{browser_name}, performance.now; maps: one thread, {args.repeats} maps per "
                                          f"pair; workers: {args.requests} requests; the page opened {args.loads} "
                                          f"times; parts: {', '.join(sorted(parts))}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
