"""The same deployment map by tetherlib and its peers, heyoka.py and SciPy, in alternating processes (prints figures).

Run with ``.venv/bin/python benchmarks/bench_peers.py [--rounds N] [--engines a,b,...] [--step-deg S]
[--no-record]``.  The peers are the optional extra ``peers`` (``pip install --only-binary=heyoka
'.[peers]'``: heyoka.py and SciPy, neither a dependency of the library; ``--only-binary`` takes the newest
heyoka release with a wheel for this Python, as a source build needs its C++ toolchain).  An engine whose
package is missing is skipped, with a line saying so.

The map: (L̃′₀, T̃₀) = (1.8332, 2.1891) (Table 1, row 3, the pair of ``bench_regression.py``), the paper's
37 × 37 grid of initial attitudes (5°), the paper's model in the Cartesian form of
:func:`tetherlib.core.equations.rhs_cartesian` (linear Hill gravity, constant tension):

    x″ = 2y′ + 3x − T̃ x/L,     y″ = −2x′ − T̃ y/L,     z″ = −z − T̃ z/L,     L = |r|,

from L̃(0) = :data:`~tetherlib.core.constants.INITIAL_LENGTH` along e(θ₀, φ₀) at speed L̃′₀, at rest in the
rotating frame otherwise (the state :func:`tetherlib.core.stepper.deploy` starts from, built here by the
same :func:`~tetherlib.core.equations.cartesian_from_spherical`), until one of two terminal events: the
stop, r·r′ = 0 crossed downwards (L̃′ = 0), or full deployment, |r|² = 1 crossed upwards (L̃ = 1).  Every
engine integrates the same trajectories: the distinct ones of tetherlib's reduced grid
(:meth:`tetherlib.options.Options.reduced_grid`: the φ₀ → −φ₀ mirror and θ₀ = −90° ≡ +90°, 684 of the
1369), and AD and PFD are formed from its weights (how many attitudes each trajectory stands for), so the
work is the same.  tetherlib's figure is the whole public call, ``tetherlib.deployment_map``, symmetry
fill and all.

The engines, each in its own process (this script, ``--engine NAME``), one after the other in every
round (A B C … A B C …), so that the machine's other jobs weigh on all alike:

* ``tetherlib``: numba's threads, one per core (its default); ``tetherlib-1thread``: one thread;
* ``heyoka-batch``: heyoka.py's Taylor integrator in batch mode (``taylor_adaptive_batch``, batch size
  ``heyoka.recommended_simd_size()``: one trajectory per SIMD lane, each lane with its own step size and
  its two terminal events, ``t_event_batch``), one thread, one ``propagate_until`` per map.  A terminal
  event in one lane stops the whole batch unless its callback says go on, so the events have callbacks:
  a lane whose trajectory ends records it and takes the next trajectory of the map (the equations are
  autonomous, so its clock runs on), and once none is left it is parked on a state that meets no event
  (:data:`PARKED`) until the last lane ends;
* ``heyoka-batch-procs``: the same, the map split over one worker process per core, each with its own
  integrator, started once (so the map time is the workers' integration and the pipes' round trip);
  processes, not threads, as the callbacks are Python and hold its GIL;
* ``heyoka-ensemble-thread`` and ``heyoka-ensemble-process``: heyoka.py's own ensemble driver,
  ``ensemble_propagate_until_batch`` with ``algorithm="thread"`` or ``"process"`` and one worker per core,
  one iteration per batch of trajectories (the same callbacks, a lane parked when its trajectory ends).
  The driver deep-copies the integrator for every iteration (threads) or starts a pool of fresh processes
  for every call (processes), which costs more than a batch of these short trajectories takes to
  integrate; both are shown as they are heyoka's documented way to run an ensemble;
* ``scipy-rk45`` and ``scipy-dop853``: ``scipy.integrate.solve_ivp`` with the two terminal events, one
  trajectory at a time, one process (one map per process: seconds).  ``solve_ivp`` sees an event where
  its function has changed sign between the two ends of a step only, so where one step takes L̃ past 1,
  to its stop and back below 1, it reports the stop at L̃ > 1, not full deployment: DOP853's long steps
  can, and the PFD and ΔL columns then show it (tetherlib looks for L̃ = 1 before every stop it finds,
  heyoka for every root of an event on the step).

Tolerances: rtol 1e-6 / atol 1e-9, then the library's defaults (1e-8 / 1e-10), for tetherlib and SciPy as
given.  heyoka has one tolerance, relative and absolute at once (the error it aims at is tol ×
max(1, |state|)); it gets ``tol = rtol`` (``--heyoka-tol atol``: the absolute tolerance).  The last
column, each engine's AD error against a tight reference, shows what a tolerance buys.

heyoka compiles its integrator (LLVM) when it is built, and keeps the compiled code in caches (in memory
and on disk, ``~/.cache/heyoka``), as numba keeps tetherlib's kernels: the set-up column gives the
compilation (the integrator built with heyoka's caches off) and the construction a user sees once the
disk cache holds it (the integrator the map is timed with; the largest of the workers'), apart from the
map time, as tetherlib's first map (its kernels loaded from numba's cache, warmed before the first
round; ``bench_cold_start.py`` times their compilation) is not in its map time.

A fast engine computes one map untimed, then ``--blocks`` blocks of as many maps as take about 0.3 s
(at most ``--maps``), the best block kept; SciPy and the process ensemble time one map.  The table
gives per engine and tolerance the wall time per map (median and range over the rounds) and the CPU
time per map (all threads and worker processes), each with the median and range of its per-round
ratio to tetherlib's; AD and PFD; |ΔAD|, the difference of the PFD counts (in attitudes) and the
largest difference of a final length against tetherlib; and the AD error against a reference map
(tetherlib at rtol 1e-12 / atol 1e-14).  On a loaded machine the CPU times are the fairer comparison
(a process that waits for a core adds wall time, not CPU time).  The figures are added to
``benchmarks/RESULTS.md`` (``--no-record``: not); ``--json PATH`` writes them as JSON too.
"""

import argparse
import json
import math
import os
import pathlib
import platform
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
LP0, TENSION = 1.8332, 2.1891
SETTINGS = (("rtol 1e-6", 1e-6, 1e-9), ("defaults", 1e-8, 1e-10))
REFERENCE = (1e-12, 1e-14)
T_END = 100.0  # far past any terminal event of one trajectory (they come before t̃ = 2)
LANE_T_END = 1e6  # the same for a SIMD lane that carries trajectory after trajectory
BLOCK_SECONDS = 0.3
ENGINES = {  # name: (the package it needs, fast: blocks of maps after an untimed one; else one map)
    "tetherlib": ("tetherlib", True),
    "tetherlib-1thread": ("tetherlib", True),
    "heyoka-batch": ("heyoka", True),
    "heyoka-batch-procs": ("heyoka", True),
    "heyoka-ensemble-thread": ("heyoka", True),
    "heyoka-ensemble-process": ("heyoka", False),
    "scipy-rk45": ("scipy", False),
    "scipy-dop853": ("scipy", False),
}
INSTALL = "pip install --only-binary=heyoka '.[peers]'"


# ---------------------------------------------------------------------------------------------- the tasks


def make_tasks(path, step_deg):
    """Write the map's trajectories to ``path`` (npz): tetherlib's reduced grid, weights and initial states."""
    import numpy as np

    from tetherlib.core.constants import INITIAL_LENGTH
    from tetherlib.core.equations import cartesian_from_spherical
    from tetherlib.options import Options

    grid = Options(step_deg=step_deg).reduced_grid()
    pitch, roll = np.deg2rad(grid.task_pitch_deg), np.deg2rad(grid.task_roll_deg)  # as integrate_tasks does
    states = np.array([cartesian_from_spherical((INITIAL_LENGTH, LP0, p, 0.0, r, 0.0)) for p, r in zip(pitch, roll)])
    np.savez(path, states=states, weight=grid.weight, task_pitch_deg=grid.task_pitch_deg,
             task_roll_deg=grid.task_roll_deg, step_deg=step_deg)
    return grid.weight.size, int(grid.weight.sum())


def summary(final_length, full, weight):
    """AD and PFD (%) and the number of attitudes that deploy fully, from the trajectories and their weights."""
    import numpy as np

    total = weight.sum()
    failed = int(np.count_nonzero(~np.isfinite(final_length)))
    ad = 100.0 * float(np.sum(weight * final_length)) / total if not failed else math.nan
    full_count = int(np.sum(weight[full]))
    return dict(ad=ad, pfd=100.0 * full_count / total if not failed else math.nan, full_count=full_count,
                failed=failed)


# ---------------------------------------------------------------------------------------------- the engines


def _tetherlib(tasks, rtol, atol):
    """(set-up seconds, map function): ``tetherlib.deployment_map`` on the same grid, per-trajectory results."""
    import numpy as np

    import tetherlib

    step = float(tasks["step_deg"])
    start = time.perf_counter()
    first = tetherlib.deployment_map(LP0, TENSION, step_deg=step, rtol=rtol, atol=atol)  # loads the kernels
    setup = time.perf_counter() - start
    rows = np.searchsorted(first.pitch_deg, tasks["task_pitch_deg"])
    columns = np.searchsorted(first.roll_deg, tasks["task_roll_deg"])

    def one_map():
        result = tetherlib.deployment_map(LP0, TENSION, step_deg=step, rtol=rtol, atol=atol)
        return (result.final_length[rows, columns], result.outcome[rows, columns] == tetherlib.FULL,
                result.steps[rows, columns])

    return setup, one_map


PARKED = (2.0, 0.0, 0.0, 1.0, 0.0, 0.0)
"""The state an idle SIMD lane is given: it drifts away (|r| ≈ 1300 at t̃ = 20) with r·r′ > 0 and |r| > 1, so
that it meets neither terminal event, nor the singularity at r = 0, while the other lanes finish."""


class _Lanes:
    """Which trajectory each lane of a batch integrator carries, and the results of those that ended.

    A lane whose trajectory ends takes the next one of ``states`` (a trajectory starts at rest in the
    rotating frame at t = 0; the equations are autonomous, so a lane's clock need not be reset), or is
    parked at :data:`PARKED` when none is left; the propagation stops when every lane is parked.
    """

    def __init__(self, states, width):
        self.states = states.tolist()
        self.next = 0
        self.task = [-1] * width
        self.active = 0
        self.final = [math.nan] * len(self.states)
        self.full = [False] * len(self.states)
        self.view = None

    def start(self, integrator):
        self.view = integrator.state  # a view of the integrator's state, written in place
        for lane in range(len(self.task)):
            self.assign(lane)
        integrator.reset_cooldowns()

    def assign(self, lane):
        if self.next < len(self.states):
            self.view[:, lane] = self.states[self.next]
            self.task[lane] = self.next
            self.next += 1
            self.active += 1
        else:
            self.view[:, lane] = PARKED
            self.task[lane] = -1

    def ended(self, lane, full):
        """A terminal event in ``lane`` (``full``: |r| = 1, else r·r′ = 0): record it, refill the lane; whether
        any lane still carries a trajectory (False stops the propagation)."""
        task = self.task[lane]
        if task >= 0:  # the state is the lane's at the event (heyoka propagates it there before the callback)
            self.active -= 1
            self.full[task] = full
            if full:
                self.final[task] = 1.0
            else:
                x, y, z = self.view[:3, lane].tolist()
                self.final[task] = math.sqrt(x * x + y * y + z * z)
        self.assign(lane)  # a parked lane that met an event is parked again
        return self.active > 0


class _Terminal:
    """The callback of a terminal event of the batch integrator: hands the event to the lanes' :class:`_Lanes`."""

    def __init__(self, full):
        self.full = full
        self.lanes = None

    def __call__(self, integrator, direction, lane):
        return self.lanes.ended(lane, self.full)


def _heyoka_integrator(tol, width):
    """A compiled batch integrator of the map's equations and events; (integrator, compile seconds)."""
    import heyoka as hy
    import numpy as np

    start = time.perf_counter()
    x, y, z, vx, vy, vz = hy.make_vars("x", "y", "z", "vx", "vy", "vz")
    squared = x * x + y * y + z * z
    pull = hy.par[0] / hy.sqrt(squared)
    equations = [(x, vx), (y, vy), (z, vz), (vx, 2.0 * vy + 3.0 * x - pull * x), (vy, -2.0 * vx - pull * y),
                 (vz, -z - pull * z)]
    events = [hy.t_event_batch(x * vx + y * vy + z * vz, direction=hy.event_direction.negative,  # stop
                               callback=_Terminal(False)),
              hy.t_event_batch(squared - 1.0, direction=hy.event_direction.positive,             # full
                               callback=_Terminal(True))]
    integrator = hy.taylor_adaptive_batch(equations, np.zeros((6, width)), tol=tol, t_events=events,
                                          pars=np.full((1, width), TENSION))
    return integrator, time.perf_counter() - start


def _heyoka_compile_seconds(tol, width):
    """The integrator's construction time with heyoka's caches of compiled code off: its LLVM compilation."""
    import heyoka as hy

    enabled = hy.llvm_state.get_diskcache_enabled()
    hy.llvm_state.set_diskcache_enabled(False)
    hy.llvm_state.clear_memcache()
    try:
        return _heyoka_integrator(tol, width)[1]
    finally:
        hy.llvm_state.set_diskcache_enabled(enabled)
        hy.llvm_state.clear_memcache()


def _heyoka_start(integrator, states):
    """Set ``integrator`` up to carry ``states`` through its lanes (t = 0, fresh :class:`_Lanes` for its callbacks)."""
    import numpy as np

    lanes = _Lanes(states, integrator.batch_size)
    for event in integrator.t_events:
        event.callback.lanes = lanes
    integrator.set_time(np.zeros(integrator.batch_size))
    lanes.start(integrator)
    return integrator


def _heyoka_result(integrator):
    """(final lengths, full, steps per trajectory) of a propagation set up by :func:`_heyoka_start`."""
    import numpy as np

    lanes = integrator.t_events[0].callback.lanes
    steps = sum(result[3] for result in integrator.propagate_res) / len(lanes.states)  # parked lanes' too
    return np.array(lanes.final), np.array(lanes.full), np.full(len(lanes.states), steps)


def _heyoka_propagate(integrator, states):
    """The trajectories ``states`` through the lanes of ``integrator``, each lane refilled as it ends."""
    _heyoka_start(integrator, states)
    integrator.propagate_until(LANE_T_END)
    return _heyoka_result(integrator)


def _heyoka_worker(connection, tol, width):
    """A worker process of ``heyoka-batch-procs``: compile once, then integrate each array of states sent."""
    integrator, compile_seconds = _heyoka_integrator(tol, width)
    connection.send(compile_seconds)
    while (states := connection.recv()) is not None:
        start = time.process_time()
        result = _heyoka_propagate(integrator, states)
        connection.send((result, time.process_time() - start))


def _heyoka_generator(integrator, i, batches):
    """The ensemble's generator: the ``i``-th batch of trajectories in the integrator's copy."""
    return _heyoka_start(integrator, batches[i])


def _heyoka(engine, tasks, rtol, atol, heyoka_tol):
    """(set-up seconds, map function, closer or None, the workers' CPU seconds so far, facts) of a heyoka engine."""
    import functools

    import heyoka as hy
    import numpy as np

    width = hy.recommended_simd_size()
    tol = atol if heyoka_tol == "atol" else rtol
    states = tasks["states"]
    workers = os.cpu_count() or 1
    extra_cpu = [0.0]
    info = dict(simd_width=width, tol=tol, workers=workers, compile=_heyoka_compile_seconds(tol, width))
    if engine == "heyoka-batch-procs":
        import multiprocessing

        context = multiprocessing.get_context("spawn")
        pipes, processes = [], []
        for _ in range(workers):
            mine, theirs = context.Pipe()
            process = context.Process(target=_heyoka_worker, args=(theirs, tol, width), daemon=True)
            process.start()
            pipes.append(mine)
            processes.append(process)
        setup = max(pipe.recv() for pipe in pipes)
        shares = np.array_split(np.arange(len(states)), workers)

        def one_map():
            for pipe, share in zip(pipes, shares):
                pipe.send(states[share])
            parts = [pipe.recv() for pipe in pipes]
            extra_cpu[0] += sum(cpu for _, cpu in parts)
            return tuple(np.concatenate([part[k] for part, _ in parts]) for k in range(3))

        def close():
            for pipe in pipes:
                pipe.send(None)
            for process in processes:
                process.join()

        return setup, one_map, close, extra_cpu, info
    integrator, setup = _heyoka_integrator(tol, width)
    if engine == "heyoka-batch":
        def one_map():
            return _heyoka_propagate(integrator, states)
    else:
        algorithm = engine.rsplit("-", 1)[1]
        batches = [states[i:i + width] for i in range(0, len(states), width)]
        generator = functools.partial(_heyoka_generator, batches=batches)

        def one_map():
            done = hy.ensemble_propagate_until_batch(integrator, LANE_T_END, len(batches), generator,
                                                     algorithm=algorithm, max_workers=workers)
            parts = [_heyoka_result(result[0]) for result in done]
            return tuple(np.concatenate([part[k] for part in parts]) for k in range(3))

    return setup, one_map, None, extra_cpu, info


def _scipy(engine, tasks, rtol, atol):
    """(0, map function) of a SciPy engine: ``solve_ivp`` on each trajectory, the model as in the docstring."""
    import numpy as np
    from scipy.integrate import solve_ivp

    method = {"scipy-rk45": "RK45", "scipy-dop853": "DOP853"}[engine]

    def rhs(t, s, tension):
        x, y, z, vx, vy, vz = s
        pull = tension / math.sqrt(x * x + y * y + z * z)
        return [vx, vy, vz, 2.0 * vy + 3.0 * x - pull * x, -2.0 * vx - pull * y, -z - pull * z]

    def stopped(t, s, tension):
        return s[0] * s[3] + s[1] * s[4] + s[2] * s[5]

    def full(t, s, tension):
        return s[0] * s[0] + s[1] * s[1] + s[2] * s[2] - 1.0

    stopped.terminal, stopped.direction = True, -1
    full.terminal, full.direction = True, 1

    def one_map():
        final, deployed, steps = [], [], []
        for start in tasks["states"]:
            solution = solve_ivp(rhs, (0.0, T_END), start, method=method, rtol=rtol, atol=atol,
                                 events=(stopped, full), args=(TENSION,))
            if solution.t_events[1].size:
                final.append(1.0)
            elif solution.t_events[0].size:
                final.append(math.sqrt(float(np.sum(solution.y_events[0][0][:3] ** 2))))
            else:
                final.append(math.nan)
            deployed.append(bool(solution.t_events[1].size))
            steps.append(solution.t.size - 1)
        return np.array(final), np.array(deployed), np.array(steps)

    return 0.0, one_map


def _cpu_seconds():
    """CPU seconds of this process (all its threads) and of its children that have ended (a process pool's)."""
    import resource

    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def child(engine, tasks_path, blocks, maps, heyoka_tol):
    """Run one engine on the map at each tolerance setting; print its figures as one JSON line."""
    import numpy as np

    tasks = dict(np.load(tasks_path))
    weight = tasks["weight"]
    fast = ENGINES[engine][1]
    out = {"versions": {}}
    for label, rtol, atol in SETTINGS:
        close, extra_cpu, info = None, [0.0], {}
        if engine.startswith("tetherlib"):
            import tetherlib

            out["versions"]["tetherlib"] = tetherlib.__version__
            setup, one_map = _tetherlib(tasks, rtol, atol)
        elif engine.startswith("heyoka"):
            import heyoka

            out["versions"]["heyoka"] = heyoka.__version__
            setup, one_map, close, extra_cpu, info = _heyoka(engine, tasks, rtol, atol, heyoka_tol)
        else:
            import scipy

            out["versions"]["scipy"] = scipy.__version__
            setup, one_map = _scipy(engine, tasks, rtol, atol)
        try:
            if fast:
                result = one_map()  # untimed: the first call of a driver
                start = time.perf_counter()
                one_map()
                per_block = max(1, min(maps, int(BLOCK_SECONDS / max(time.perf_counter() - start, 1e-9))))
                block_count = blocks
            else:
                per_block, block_count = 1, 1
            wall, cpu = [], []
            for _ in range(block_count):
                c0, extra, w0 = _cpu_seconds(), extra_cpu[0], time.perf_counter()
                for _ in range(per_block):
                    result = one_map()
                w1 = time.perf_counter()
                wall.append((w1 - w0) / per_block)
                cpu.append((_cpu_seconds() - c0 + extra_cpu[0] - extra) / per_block)
        finally:
            if close is not None:
                close()
        final, full, steps = result
        figures = summary(final, full.astype(bool), weight)
        best = int(np.argmin(wall))
        figures.update(wall=wall[best], cpu=cpu[best], setup=setup, maps=per_block, blocks=block_count,
                       steps=float(np.mean(steps)), final_length=[float(v) for v in final], **info)
        if engine == "tetherlib":
            reference = _tetherlib(tasks, *REFERENCE)[1]()
            figures["reference"] = summary(reference[0], reference[1], weight)
        out[label] = figures
    print(json.dumps(out))


# ---------------------------------------------------------------------------------------------- the parent


def _record():
    """``benchmarks/_record.py``, imported from beside this script (which a test may load by its path)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("_record", pathlib.Path(__file__).with_name("_record.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def available(engine):
    """Whether the package ``engine`` needs can be imported here."""
    import importlib.util

    return importlib.util.find_spec(ENGINES[engine][0]) is not None


def run_engine(engine, tasks_path, args):
    """Run ``engine`` in a fresh Python (this script with ``--engine``); its figures, from its last line of output."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    env.pop("NUMBA_DISABLE_JIT", None)
    if engine == "tetherlib-1thread":
        env["NUMBA_NUM_THREADS"] = "1"
    command = [sys.executable, str(pathlib.Path(__file__).resolve()), "--engine", engine, "--tasks", str(tasks_path),
               "--blocks", str(args.blocks), "--maps", str(args.maps), "--heyoka-tol", args.heyoka_tol]
    done = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{engine} failed:\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.splitlines()[-1])


def milliseconds(seconds):
    """A time for the table: ``1.23 s`` from a second up, else ``4.56 ms`` (three digits)."""
    if seconds >= 1.0:
        return f"{seconds:.2f} s"
    return f"{1e3 * seconds:.3g} ms"


def span(values):
    """The range of ``values`` (seconds) as text, one time where both ends read the same."""
    low, high = milliseconds(min(values)), milliseconds(max(values))
    return low if low == high else f"{low}–{high}"


def ratio_text(ratios):
    """The median of per-round ratios, with their range when there are several rounds."""
    text = f"{statistics.median(ratios):.3g}"
    return text + (f" ({min(ratios):.3g}–{max(ratios):.3g})" if len(ratios) > 1 else "")


def tabulate(engines, results, counts):
    """The table per setting (Markdown lines), the figures to record and the same as data.

    Times: median and range over the rounds; ratios: the median and range of the per-round ratio to
    tetherlib's figure of the same round.  AD, PFD and the final lengths: the last round's (every round
    gives the same bits), compared with tetherlib's and with the tight reference map.
    """
    import numpy as np

    lines, figures, data = [], {}, {}
    for label, rtol, atol in SETTINGS:
        ours = [r[label] for r in results["tetherlib"]]
        reference = ours[0]["reference"]
        lines += ["", f"{label} (rtol {rtol:g}, atol {atol:g}): {counts[0]} trajectories integrated by every engine "
                  f"(tetherlib's reduced grid), AD and PFD over all {counts[1]} attitudes by its weights", "",
                  "| engine | wall per map: median (range) | × tetherlib | CPU per map | × tetherlib | set-up "
                  "| steps | AD % | PFD % | \\|ΔAD\\| pp | ΔPFD (attitudes) | max \\|ΔL\\| | AD error pp |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        data[label] = {"reference": reference}
        for engine in engines:
            runs = [r[label] for r in results[engine]]
            wall, cpu = [r["wall"] for r in runs], [r["cpu"] for r in runs]
            wall_ratio = ratio_text([r["wall"] / o["wall"] for r, o in zip(runs, ours)])
            cpu_ratio = ratio_text([r["cpu"] / o["cpu"] for r, o in zip(runs, ours)])
            last = runs[-1]
            delta_ad = abs(last["ad"] - ours[-1]["ad"])
            delta_full = last["full_count"] - ours[-1]["full_count"]
            delta_length = float(np.max(np.abs(np.array(last["final_length"]) - np.array(ours[-1]["final_length"]))))
            error = abs(last["ad"] - reference["ad"])
            setup = "—"
            if engine.startswith("heyoka"):
                setup = f"{last['compile']:.2f} s compile, {last['setup']:.2f} s cached"
            elif engine.startswith("tetherlib"):
                setup = f"{last['setup']:.2f} s first map"
            time_text = f"{milliseconds(statistics.median(wall))} ({span(wall)})"
            lines.append(f"| {engine} | {time_text} | {wall_ratio} | {milliseconds(statistics.median(cpu))} | "
                         f"{cpu_ratio} | {setup} | {last['steps']:.1f} | {last['ad']:.6f} | {last['pfd']:.4f} | "
                         f"{delta_ad:.1e} | {delta_full:+d} | {delta_length:.1e} | {error:.1e} |")
            figures[f"{engine}, {label}"] = (
                f"wall {time_text}, {wall_ratio}× tetherlib; CPU {milliseconds(statistics.median(cpu))}, "
                f"{cpu_ratio}×; set-up {setup}; AD {last['ad']:.6f} %, PFD {last['pfd']:.4f} %, "
                f"|ΔAD| {delta_ad:.1e} pp, ΔPFD {delta_full:+d} attitudes, max |ΔL| {delta_length:.1e}, "
                f"AD error {error:.1e} pp")
            data[label][engine] = dict(wall=wall, cpu=cpu, setup=last["setup"], ad=last["ad"], pfd=last["pfd"],
                                       full_count=last["full_count"], failed=last["failed"], delta_ad=delta_ad,
                                       delta_full_count=delta_full, max_delta_length=delta_length,
                                       reference_error=error, steps=last["steps"])
        lines += ["", f"AD error: against tetherlib at rtol {REFERENCE[0]:g}, atol {REFERENCE[1]:g} (AD "
                  f"{reference['ad']:.6f} %, PFD {reference['pfd']:.4f} %)"]
    return lines, figures, data


def main(argv=None):
    """The benchmark (``argv``: its command line); with ``--engine``, one engine's process. The exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--engines", default=",".join(ENGINES),
                        help=f"comma-separated, from {', '.join(ENGINES)} (default: all; tetherlib always runs)")
    parser.add_argument("--rounds", type=int, default=3, help="alternating rounds (default 3)")
    parser.add_argument("--blocks", type=int, default=3, help="blocks per process of a fast engine, best kept")
    parser.add_argument("--maps", type=int, default=200, help="most maps per block (default 200)")
    parser.add_argument("--step-deg", type=float, default=5.0, help="the grid step (default 5: 37 x 37)")
    parser.add_argument("--heyoka-tol", choices=("rtol", "atol"), default="rtol",
                        help="which of the two tolerances heyoka's one tolerance is (default rtol)")
    parser.add_argument("--json", type=pathlib.Path, help="also write the figures to this JSON file")
    parser.add_argument("--no-record", action="store_true", help="do not add the figures to benchmarks/RESULTS.md")
    parser.add_argument("--engine", help=argparse.SUPPRESS)
    parser.add_argument("--tasks", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.engine:
        child(args.engine, args.tasks, args.blocks, args.maps, args.heyoka_tol)
        return 0
    wanted = [name.strip() for name in args.engines.split(",") if name.strip()]
    unknown = sorted(set(wanted) - set(ENGINES))
    if unknown:
        parser.error(f"unknown engine(s) {', '.join(unknown)}: choose from {', '.join(ENGINES)}")
    engines = ["tetherlib"] + [name for name in ENGINES if name in wanted and name != "tetherlib"]
    for name in list(engines):
        if not available(name):
            print(f"{name}: skipped ({ENGINES[name][0]} is not installed: {INSTALL})")
            engines.remove(name)
    print(f"{_record().machine()}, load average "
          f"{os.getloadavg()[0]:.1f}; Python {platform.python_version()}; (L'0, T0) = ({LP0}, {TENSION}); "
          f"{args.rounds} alternating rounds of {', '.join(engines)}", flush=True)
    with tempfile.TemporaryDirectory(prefix="tetherlib-peers-") as folder:
        tasks_path = pathlib.Path(folder) / "tasks.npz"
        counts = make_tasks(tasks_path, args.step_deg)
        run_engine("tetherlib", tasks_path, argparse.Namespace(**{**vars(args), "blocks": 1, "maps": 1}))  # warm
        results = {engine: [] for engine in engines}
        loads = [os.getloadavg()[0]]
        for round_ in range(args.rounds):
            for engine in engines:
                results[engine].append(run_engine(engine, tasks_path, args))
            loads.append(os.getloadavg()[0])
            print(f"  round {round_ + 1}/{args.rounds} done (load {loads[-1]:.1f})", flush=True)
    lines, figures, data = tabulate(engines, results, counts)
    versions = {}
    for engine in engines:
        versions.update(results[engine][0]["versions"])
    heyoka_info = next((results[e][0]["rtol 1e-6"] for e in engines if e.startswith("heyoka")), None)
    note = (f"versions: {', '.join(f'{k} {v}' for k, v in sorted(versions.items()))}"
            + (f"; heyoka SIMD width {heyoka_info['simd_width']}, tol = {args.heyoka_tol}, "
               f"{heyoka_info['workers']} workers for the parallel drivers" if heyoka_info else "")
            + f"; load average {min(loads):.1f}–{max(loads):.1f} over the rounds")
    print("\n".join(lines))
    print()
    print(note)
    if args.json:
        args.json.write_text(json.dumps({"counts": counts, "engines": engines, "settings": data, "note": note},
                                        indent=1))
    if not args.no_record:
        _record().record("bench_peers", figures, f"one map, (L'0, T0) = ({LP0}, {TENSION}), {counts[0]} of {counts[1]} "
               f"trajectories integrated by every engine; {args.rounds} alternating rounds; {note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
