"""Explore (L̃′₀, T̃₀): one explorer that integrates in the page and, with a kernel, talks to Python.

:func:`explore` returns a :class:`MapView`, an anywidget whose JavaScript (``explorer.js``) draws
the six-shade deployment map over the initial positions (IPs), AD, PFD, the worst and best IP and
where the pair sits on the 101 × 101 AD log map:

* ``engine="page"`` (the default) integrates the model **in the page**, with no kernel:
  ``explorer.js`` is a port of :func:`tetherlib.core.stepper.deploy` (Dormand–Prince 5(4), its
  step control, initial step and event location, the rotating-frame Cartesian form, the
  speed-squared friction ``drag``), of the grid symmetries and of the AD's summation order
  (NumPy's pairwise sum, so that equal final lengths give an equal AD), fed with the method's
  constants from :func:`tetherlib.core.stepper.method_constants` and the physical constants of
  :mod:`tetherlib.core.constants` (never typed twice).  It works the same in the static book and
  in JupyterLab;
* ``engine="kernel"`` lets the page draw the maps Python computes, for what the page does not
  port: exact inverse-square gravity, grids finer than 1°.

With a kernel the traits are the explorer's state: ``lp0`` and ``tension`` follow the page (typed,
dragged, from the mission panel) and setting them from Python redraws the page.  Whichever engine
draws, the kernel computes every pair with :func:`tetherlib.deployment_map` the moment it is set
(from Python or from the page), so ``current_ad``, ``current_pfd``, :attr:`MapView.final_length`,
:attr:`MapView.outcome`, ``current_extremes`` and ``computed_for`` describe the pair just set, in
the same cell and under *Run All*, bit for bit the library's; ``page_map`` is what the page drew
(its AD and PFD), once it has answered.  The pair is never rounded on the way.

The background log map (101 × 101 pairs, 5° IP grids, the library's tolerances) ships with the
package (:data:`BACKGROUND_FILE`, written by ``tools/explorer_background.py``), so the explorer
opens without computing 10 201 maps; other settings compute it once with :func:`tetherlib.sweep`
(cached, with a progress bar).

In a notebook: ``from tetherlib.explorer import explore; explore()``.  The widget needs the
``widgets`` extra (``pip install 'tetherlib[widgets]'``: anywidget, ipywidgets); without it this
module's import fails with a one-line ``ImportError`` that says so.  ``import tetherlib`` never
imports this module.
"""

import base64
import threading
from pathlib import Path
from typing import NamedTuple

import numpy as np

try:  # the [widgets] extra (anywidget brings ipywidgets and traitlets)
    import anywidget
    import traitlets
except ImportError:
    raise ImportError("tetherlib.explorer needs anywidget and ipywidgets: pip install 'tetherlib[widgets]'") from None

from ._validation import check_number, check_step_deg, check_tolerances, check_whole
from .core.constants import EARTH_MU_M3PS2, EARTH_RADIUS_M, INITIAL_LENGTH, STANDARD_GRAVITY_MPS2
from .core.kernel import source_hash
from .core.stepper import FAILED, method_constants
from .maps import DEFAULT_ATOL, DEFAULT_MAX_STEPS, DEFAULT_RTOL, deployment_map
from .parameters import to_nondimensional
from .plotting import deployment_shade
from .sweeps import log_values, show_progress, sweep

ESM = Path(__file__).with_name("explorer.js")
"""The widget's JavaScript (an ES module, package data of tetherlib; also read by the browser tests and the benchmark)."""

LP0_RANGE = (0.2, 22.0)
"""The L̃′₀ the explorer takes, and the L̃′₀ axis of its background log map: the paper's range (Figs. 14–15)."""

TENSION_RANGE = (0.1, 220.0)
"""The T̃₀ the explorer takes, and the T̃₀ axis of its background log map: the paper's range (Figs. 14–15)."""

LOG_STEP_DEG = 5.0
"""The IP step of the background log map's deployment maps, degrees (the paper's, as the book's Figs. 14–15)."""

BACKGROUND_POINTS = 101
"""Points per axis of the background log map shipped in :data:`BACKGROUND_FILE` (the paper's Figs. 14–15)."""

BACKGROUND_FILE = Path(__file__).with_name("data") / "explorer_background.npz"
"""The background log map at :data:`BACKGROUND_POINTS` points per axis, :data:`LOG_STEP_DEG` and the library's
tolerances: AD, PFD, axes, the sweep's settings and the kernel sources' hash it was computed with
(``tools/explorer_background.py`` writes it from :func:`background_sweep`; a test checks it against a fresh sweep)."""

STEP_CHOICES = (5.0, 2.5, 1.0)
"""IP steps the page integrates, degrees (any other ``step_deg`` given is added)."""

KERNEL_STEP_CHOICES = (0.5,)
"""Finer IP steps offered when the kernel computes (``engine="kernel"``), degrees."""

TIE_TOLERANCE = 1e-9
"""Final lengths within this of the best (worst) one tie with it (the page's agreement with the library)."""

REFERENCE_TOLERANCE = 5e-4
"""A pair within this relative distance of a reference's pair in both L̃′₀ and T̃₀ (four significant digits)
is shown with that reference's printed AD and PFD (the page's rule; see :func:`explore`'s ``references``)."""

PROGRESS_DELAY = 1.0
"""Seconds :func:`explore` works before it shows a progress bar (none for a quicker start)."""

MISSION = {"altitude_km": 1200.0, "length_km": 2.85, "tension_mN": 100.0, "mass_kg": 17.5, "speed_mps": 5.0}
"""The dimensional panel's starting mission: Table 1, row 3 of the paper (the book passes its own, the same)."""

PHYSICS = {"mu": EARTH_MU_M3PS2, "earthRadius": EARTH_RADIUS_M, "standardGravity": STANDARD_GRAVITY_MPS2}
"""The physical constants the page's Eq. (7) uses, from :mod:`tetherlib.core.constants` (μ = g R_e²)."""


def extremes(final_length, outcome, pitch_deg, roll_deg):
    """The worst and best IP of a map, ties counted (the rule the page applies too).

    IPs whose final lengths lie within :data:`TIE_TOLERANCE` of the smallest (largest) one share
    the worst (best).  The representative shown is the tied IP whose initial tether is closest to
    the local vertical (smallest angle arccos(cos θ₀ cos φ₀)), then the one with the larger θ₀,
    then the larger φ₀.  Failed runs take no part.

    Returns
    -------
    dict
        ``{"worst": {...}, "best": {...}}``, each ``{"final_length", "count", "pitch_deg",
        "roll_deg"}`` (``None`` if every run failed), ``"all_equal"``: every IP shares one length.
    """
    final_length = np.asarray(final_length, dtype=float)
    ok = np.asarray(outcome) != FAILED
    pitch, roll = np.meshgrid(np.asarray(pitch_deg, dtype=float), np.asarray(roll_deg, dtype=float), indexing="ij")
    if not ok.any():
        return {"worst": None, "best": None, "all_equal": False}
    valid = final_length[ok]
    low, high = float(valid.min()), float(valid.max())

    def pick(value):
        tied = ok & (np.abs(final_length - value) <= TIE_TOLERANCE)
        cos_angle = np.cos(np.radians(pitch)) * np.cos(np.radians(roll))
        candidates = sorted(zip(-cos_angle[tied], -pitch[tied], -roll[tied]))
        _, p, r = candidates[0]
        return {"final_length": value, "count": int(np.count_nonzero(tied)), "pitch_deg": float(-p),
                "roll_deg": float(-r)}

    return {"worst": pick(low), "best": pick(high), "all_equal": bool(ok.all() and high - low <= TIE_TOLERANCE)}


def _b64(array, dtype):
    return base64.b64encode(np.ascontiguousarray(array, dtype=dtype).tobytes()).decode("ascii")


class MapView(anywidget.AnyWidget):
    """The explorer (see the module docstring); create it with :func:`explore`."""

    _esm = traitlets.Unicode(ESM.read_text(encoding="utf-8")).tag(sync=True)
    engine = traitlets.Enum(("page", "kernel"), "page").tag(sync=True)
    lp0 = traitlets.Float(1.0).tag(sync=True)
    tension = traitlets.Float(1.0).tag(sync=True)
    step_deg = traitlets.Float(5.0).tag(sync=True)
    step_choices = traitlets.List(traitlets.Float(), list(STEP_CHOICES)).tag(sync=True)
    rtol = traitlets.Float(DEFAULT_RTOL).tag(sync=True)
    atol = traitlets.Float(DEFAULT_ATOL).tag(sync=True)
    initial_length = traitlets.Float(INITIAL_LENGTH).tag(sync=True)
    max_steps = traitlets.Int(DEFAULT_MAX_STEPS).tag(sync=True)
    drag = traitlets.Float(0.0).tag(sync=True)
    gravity = traitlets.Enum(("linear", "exact"), "linear").tag(sync=True)
    length_ratio = traitlets.Float(None, allow_none=True).tag(sync=True)    # ε, exact gravity only
    mass_fraction = traitlets.Float(None, allow_none=True).tag(sync=True)   # m_A/(m_A + m_B), exact gravity only
    method = traitlets.Dict(method_constants()).tag(sync=True)
    physics = traitlets.Dict(PHYSICS).tag(sync=True)
    dimensional = traitlets.Dict(MISSION).tag(sync=True)
    # [{"label", "lp0", "tension", "ad", "pfd"}]: printed results shown beside the page's near their pair
    references = traitlets.List(traitlets.Dict(), []).tag(sync=True)
    reference_tolerance = traitlets.Float(REFERENCE_TOLERANCE).tag(sync=True)
    # the kernel's map of the pair set last (tetherlib.deployment_map; None: failed runs)
    computed_for = traitlets.Dict({}).tag(sync=True)   # {"lp0", "tension", "step_deg", "engine", "drag", "gravity"}
    current_ad = traitlets.Float(None, allow_none=True).tag(sync=True)
    current_pfd = traitlets.Float(None, allow_none=True).tag(sync=True)
    current_extremes = traitlets.Dict({}).tag(sync=True)
    n_angles = traitlets.Int(0).tag(sync=True)
    # the map itself, for the page to draw when engine == "kernel" ("" otherwise: the page computes its own)
    final_length_b64 = traitlets.Unicode("").tag(sync=True)   # float64, row-major (θ₀ rows, φ₀ columns)
    outcome_b64 = traitlets.Unicode("").tag(sync=True)        # int8 (stepper.STOPPED / FULL / FAILED)
    # what the page drew last: {"lp0", "tension", "step_deg", "drag", "ad", "pfd", "milliseconds", "by"}
    page_map = traitlets.Dict({}).tag(sync=True)
    # background: AD shades of the log map, row-major over (tension, lp0)
    log_shades_b64 = traitlets.Unicode("").tag(sync=True)
    log_lp0_count = traitlets.Int(0).tag(sync=True)
    log_tension_count = traitlets.Int(0).tag(sync=True)
    log_range = traitlets.List(traitlets.Float(), [*LP0_RANGE, *TENSION_RANGE]).tag(sync=True)

    def __init__(self, **kwargs):
        self._result = None
        self._computed_key = None
        super().__init__(**kwargs)
        self._compute()   # traits left at their defaults notify nothing: the first map is computed here

    @traitlets.validate("lp0")
    def _valid_lp0(self, proposal):
        return check_number("lp0", proposal["value"], *LP0_RANGE)

    @traitlets.validate("tension")
    def _valid_tension(self, proposal):
        return check_number("tension", proposal["value"], *TENSION_RANGE)

    @traitlets.validate("step_deg")
    def _valid_step(self, proposal):
        step_deg = check_step_deg(proposal["value"])
        if step_deg < min(STEP_CHOICES) and self.engine == "page":
            raise ValueError(f"step_deg under {min(STEP_CHOICES):g} deg needs engine='kernel' (the page integrates "
                             f"grids of {min(STEP_CHOICES):g} deg or coarser)")
        return step_deg

    @traitlets.validate("drag")
    def _valid_drag(self, proposal):
        return check_number("drag", proposal["value"], 0.0)

    @traitlets.validate("engine")
    def _valid_engine(self, proposal):
        if proposal["value"] == "page" and (self.gravity == "exact" or self.step_deg < min(STEP_CHOICES)):
            raise ValueError("engine must be 'kernel' with gravity='exact' or step_deg under "
                             f"{min(STEP_CHOICES):g} deg (the page integrates neither)")
        return proposal["value"]

    @traitlets.validate("gravity")
    def _valid_gravity(self, proposal):
        if proposal["value"] == "exact" and self.engine == "page":
            raise ValueError("gravity='exact' needs engine='kernel' (the page integrates linear gravity only)")
        return proposal["value"]

    def set(self, lp0=None, tension=None, *, step_deg=None):
        """Set the pair (and the IP step) at once: one map for them all, read back at once.

        ``view.set(a, b)`` is ``view.lp0, view.tension = a, b`` with one map computed instead of two;
        ``None`` keeps a value.  The values are validated together, as the traits are; the explorer
        is unchanged if one is rejected.  Returns nothing (so that a cell ending with it prints nothing).
        """
        validators = {"lp0": self._valid_lp0, "tension": self._valid_tension, "step_deg": self._valid_step}
        changes = {name: validators[name]({"value": value})   # all validated first: a rejected value changes nothing
                   for name, value in (("lp0", lp0), ("tension", tension), ("step_deg", step_deg)) if value is not None}
        with self.hold_trait_notifications():
            for name, value in changes.items():
                setattr(self, name, value)

    @property
    def current_map(self):
        """The :class:`tetherlib.DeploymentMap` of the pair and settings set last (what the read-back traits describe)."""
        return self._result

    @property
    def final_length(self):
        """L̃ at the end of each run of the current map, shape (n, n): rows θ₀, columns φ₀ (NaN: failed)."""
        return self._result.final_length.copy()

    @property
    def outcome(self):
        """Outcome of each run of the current map, shape (n, n) (:data:`tetherlib.FULL`, ...)."""
        return self._result.outcome.copy()

    def library_map(self):
        """:func:`tetherlib.deployment_map` of the current pair and settings, computed here."""
        exact = self.gravity == "exact"
        return deployment_map(self.lp0, self.tension, self.step_deg, self.rtol, self.atol, drag=self.drag,
                              initial_length=self.initial_length, max_steps=self.max_steps, gravity=self.gravity,
                              length_ratio=self.length_ratio if exact else None,
                              mass_fraction=self.mass_fraction if exact else None)

    @traitlets.observe("engine", "lp0", "tension", "step_deg", "drag", "gravity", "length_ratio", "mass_fraction",
                       "rtol", "atol", "initial_length", "max_steps")
    def _compute(self, _change=None):
        """The map of the current pair and settings, by the library, into the read-back traits (any engine)."""
        key = (self.engine, self.lp0, self.tension, self.step_deg, self.drag, self.gravity, self.length_ratio,
               self.mass_fraction, self.rtol, self.atol, self.initial_length, self.max_steps)
        if key == self._computed_key:
            return   # several traits changed at once notify one by one: one map for them all
        result = self.library_map()
        self._computed_key, self._result = key, result
        failed = result.failed_count > 0   # NaN would not survive JSON
        draws = self.engine == "kernel"    # the page draws these arrays only when it does not compute its own
        with self.hold_sync():
            self.n_angles = int(result.pitch_deg.size)
            self.final_length_b64 = _b64(result.final_length, "<f8") if draws else ""
            self.outcome_b64 = _b64(result.outcome, np.int8) if draws else ""
            self.current_ad = None if failed else float(result.average_deployment)
            self.current_pfd = None if failed else float(result.full_deployment)
            self.current_extremes = extremes(result.final_length, result.outcome, result.pitch_deg, result.roll_deg)
            self.computed_for = {"lp0": self.lp0, "tension": self.tension, "step_deg": self.step_deg,
                                 "engine": "kernel", "drag": self.drag, "gravity": self.gravity}


class Background(NamedTuple):
    """The background log map: AD and PFD over :data:`LP0_RANGE` × :data:`TENSION_RANGE` (rows T̃₀, columns L̃′₀)."""

    lp0: np.ndarray
    tension: np.ndarray
    average_deployment: np.ndarray
    full_deployment: np.ndarray
    settings: dict
    source: str
    """``"package data"`` (read from :data:`BACKGROUND_FILE`) or ``"sweep"`` (:func:`background_sweep`)."""


def background_sweep(log_points=BACKGROUND_POINTS, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, progress=True):
    """The :func:`tetherlib.sweep` of the ``log_points`` × ``log_points`` log-spaced map over :data:`LP0_RANGE` ×
    :data:`TENSION_RANGE` at :data:`LOG_STEP_DEG` (cached; the same sweep as the book's Figs. 14–15)."""
    lp0, tension = log_values(*LP0_RANGE, log_points), log_values(*TENSION_RANGE, log_points)
    return sweep(lp0, tension, LOG_STEP_DEG, rtol, atol, progress=progress)


def shipped_background():
    """The arrays of :data:`BACKGROUND_FILE` as a dict (``settings``: a dict, ``kernel_sources``: a str), or ``None``."""
    try:
        with np.load(BACKGROUND_FILE) as data:
            arrays = {name: data[name] for name in data.files}
    except (OSError, ValueError):
        return None
    arrays["settings"] = {name[len("setting_"):]: arrays.pop(name).item() for name in list(arrays)
                          if name.startswith("setting_")}
    arrays["kernel_sources"] = str(arrays["kernel_sources"])
    return arrays


def background(log_points=BACKGROUND_POINTS, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, progress=True):
    """The background log map: from :data:`BACKGROUND_FILE` where it holds this map, else by :func:`background_sweep`.

    The shipped file is used when it was computed at these points, tolerances and IP step by the
    kernel sources of this installation (their hash, :func:`tetherlib.core.kernel.source_hash`), on
    exactly these axes; otherwise the sweep is computed (or read from the sweep cache), with a
    progress bar where ``progress`` and the environment allow one (:func:`tetherlib.sweeps.show_progress`).
    """
    log_points = check_whole("log_points", log_points, 2, 1001)
    rtol, atol = check_tolerances(rtol, atol)
    lp0, tension = log_values(*LP0_RANGE, log_points), log_values(*TENSION_RANGE, log_points)
    shipped = shipped_background() if log_points == BACKGROUND_POINTS else None
    if (shipped is not None and shipped["kernel_sources"] == source_hash()
            and {name: shipped["settings"].get(name) for name in ("step_deg", "rtol", "atol")}
            == {"step_deg": LOG_STEP_DEG, "rtol": rtol, "atol": atol}
            and np.array_equal(shipped["lp0"], lp0) and np.array_equal(shipped["tension"], tension)):
        return Background(lp0, tension, shipped["average_deployment"], shipped["full_deployment"],
                          shipped["settings"], "package data")
    grid = background_sweep(log_points, rtol, atol, progress=progress)
    return Background(grid.lp0, grid.tension, grid.average_deployment, grid.full_deployment, dict(grid.settings),
                      "sweep")


def _log_background(view, grid):
    """The AD shades of the background log map ``grid`` (a :class:`Background`) into ``view``."""
    shades = deployment_shade(grid.average_deployment, grid.full_deployment >= 100.0).astype(np.uint8)
    view.log_shades_b64 = base64.b64encode(shades.tobytes()).decode("ascii")
    view.log_lp0_count = int(grid.lp0.size)
    view.log_tension_count = int(grid.tension.size)


def mission_pair(mission=None):
    """(L̃′₀, T̃₀) of ``mission`` (default :data:`MISSION`) by Eq. (7): where the explorer starts."""
    m = MISSION if mission is None else mission
    return to_nondimensional(m["altitude_km"] * 1e3, m["length_km"] * 1e3, m["tension_mN"] * 1e-3, m["mass_kg"],
                             m["speed_mps"])


def _check_mission(mission):
    if mission is None:
        return dict(MISSION)
    if not isinstance(mission, dict) or set(mission) != set(MISSION):
        raise ValueError(f"mission must be a dict with the keys {', '.join(MISSION)}, got {mission!r}")
    mission = {name: check_number(f"mission[{name!r}]", mission[name], 0.0) for name in MISSION}
    mission_pair(mission)   # a one-line error now if Eq. (7) cannot convert it
    return mission


def _check_references(references):
    out = []
    for reference in references or ():
        if not isinstance(reference, dict) or not {"label", "lp0", "tension", "ad", "pfd"} <= set(reference):
            raise ValueError("each reference must be a dict with label, lp0, tension, ad and pfd, got "
                             f"{reference!r}")
        out.append({"label": str(reference["label"]),
                    **{name: check_number(f"reference {name}", reference[name], 0.0)
                       for name in ("lp0", "tension", "ad", "pfd")}})
    return out


def explore(lp0=None, tension=None, step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, log_points=101, *,
            drag=0.0, engine=None, gravity="linear", length_ratio=None, mass_fraction=None, mission=None,
            references=None, progress=True):
    """The explorer: a :class:`MapView` that integrates in the page, or lets the kernel compute.

    Parameters
    ----------
    lp0, tension : float, optional
        Starting pair (L̃′₀ in [0.2, 22], T̃₀ in [0.1, 220]); default: :func:`mission_pair` of ``mission``.
    step_deg : float
        Starting IP grid step, degrees (a divisor of 90); offered beside :data:`STEP_CHOICES`
        (and :data:`KERNEL_STEP_CHOICES` when the kernel computes).
    rtol, atol : float
        Integrator tolerances (as for :func:`tetherlib.deployment_map`).
    log_points : int
        Points per axis of the background AD log map: :func:`background` (shipped for 101 points at
        the library's tolerances, else computed once and cached).
    drag : float
        k̃ ≥ 0 in T̃ = T̃₀ + k̃ L̃′² (chapter 08); the page integrates it too.
    engine : {"page", "kernel"}, optional
        Who integrates the maps the page draws: the browser (works with no kernel, e.g. in the
        static book) or this kernel with :func:`tetherlib.deployment_map`.  Default: ``"kernel"``
        where the page cannot (exact gravity, a step under 1°), else ``"page"``.  Either way the
        kernel computes the read-back traits of each pair set.
    gravity : {"linear", "exact"}
        The paper's linearised gravity or exact inverse-square gravity (kernel only), with
        ``length_ratio`` ε = L_f/(R_e + h) and ``mass_fraction`` m_A/(m_A + m_B) as for
        :func:`tetherlib.deployment_map`.
    mission : dict, optional
        The mission panel's starting values, the keys of :data:`MISSION` (its default).
    references : list of dict, optional
        Printed results to show beside the page's: ``{"label", "lp0", "tension", "ad", "pfd"}`` each
        (e.g. the rows of the paper's Table 1, as the book passes them); the page shows the AD and
        PFD of a reference whose pair is within :data:`REFERENCE_TOLERANCE` of the pair shown.
    progress : bool
        A progress bar (terminal or notebook) while the explorer is prepared, shown only if that
        takes more than a second (a first map's compilation, a background to compute), unless the
        environment switches bars off (:func:`tetherlib.sweeps.show_progress`).
    """
    step_deg = check_step_deg(step_deg)
    rtol, atol = check_tolerances(rtol, atol)
    log_points = check_whole("log_points", log_points, 2, 1001)
    mission = _check_mission(mission)
    references = _check_references(references)
    default_lp0, default_tension = mission_pair(mission)
    lp0 = check_number("lp0", default_lp0 if lp0 is None else lp0, *LP0_RANGE)
    tension = check_number("tension", default_tension if tension is None else tension, *TENSION_RANGE)
    drag = check_number("drag", drag, 0.0)
    if gravity not in ("linear", "exact"):
        raise ValueError(f"gravity must be 'linear' or 'exact', got {gravity!r}")
    needs_kernel = gravity == "exact" or step_deg < min(STEP_CHOICES)
    if engine is None:
        engine = "kernel" if needs_kernel else "page"
    if engine not in ("page", "kernel"):
        raise ValueError(f"engine must be 'page' or 'kernel', got {engine!r}")
    if engine == "page" and needs_kernel:
        raise ValueError("engine must be 'kernel' for exact gravity or an IP step under 1 deg (the page integrates "
                         "linear gravity at steps of 1 deg or more)")
    if gravity == "exact":   # one-line errors now, not at the first map
        deployment_map(lp0, tension, 90.0, rtol, atol, drag=drag, gravity=gravity, length_ratio=length_ratio,
                       mass_fraction=mass_fraction)
    from tqdm.auto import tqdm   # here, as in tetherlib.sweeps: its import is slow

    choices = {step_deg, *STEP_CHOICES, *(KERNEL_STEP_CHOICES if engine == "kernel" else ())}
    with tqdm(total=2, desc="explorer: first map", unit="step", delay=PROGRESS_DELAY, leave=False,
              disable=not show_progress(progress)) as bar:
        # shown once the first step has taken PROGRESS_DELAY (numba compiling the kernels, the first time),
        # not only at the first update after it
        shown = None if bar.disable else threading.Timer(PROGRESS_DELAY, bar.refresh)
        if shown is not None:
            shown.daemon = True
            shown.start()
        try:
            view = MapView(lp0=lp0, tension=tension, step_deg=step_deg, rtol=rtol, atol=atol, drag=drag,
                           step_choices=sorted(choices, reverse=True), engine=engine, gravity=gravity,
                           length_ratio=length_ratio, mass_fraction=mass_fraction, dimensional=mission,
                           references=references)   # its first map (by the kernel) is computed now
            bar.set_description("explorer: background log map", refresh=False)
            bar.update()
            _log_background(view, background(log_points, rtol, atol, progress=progress))
            bar.update()
        finally:
            if shown is not None:
                shown.cancel()
                shown.join()
    return view
