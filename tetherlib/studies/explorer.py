"""Explore (L̃′₀, T̃₀): an explorer that integrates in the page, and a live one for a running kernel.

Both show the six-shade deployment map over the initial positions (IPs), AD, PFD
and where the pair sits on the 101 × 101 AD log map, drawn in the browser by one
anywidget (:class:`MapView`, JavaScript in ``explorer.js``):

* :func:`static_explorer` (``mode="compute"``) integrates the model **in the page**,
  with no kernel: ``explorer.js`` is a port of :func:`tetherlib.core.stepper.deploy`
  (Dormand–Prince 5(4), its step control, initial step and event location, the
  rotating-frame Cartesian form) and of the grid symmetries, fed with the method's
  constants from :func:`tetherlib.core.stepper.method_constants` (never typed twice)
  and the physical constants of :mod:`tetherlib.core.constants`.  Every slider move,
  typed value or IP-step choice recomputes the whole map for the latest position;
  clicking an IP shows its trajectory.  It works the same in a static HTML page and in
  JupyterLab;
* :func:`live_explorer` puts ipywidgets controls in front of the same view and lets the
  kernel recompute with :func:`tetherlib.deployment_map` (finer grids, and whatever the
  library adds later).  :func:`live_explorer_figure` is its picture for the static book.

The live explorer's maps travel as base64 uint8: 0–199 is the final length in
half-percent steps, 200 is full deployment, 255 a failed run.
"""

import base64
import math
from pathlib import Path

import anywidget
import numpy as np
import traitlets

from .._validation import check_number, check_step_deg, check_tolerances
from ..core.constants import EARTH_MU_M3PS2, EARTH_RADIUS_M, INITIAL_LENGTH
from ..core.stepper import FAILED, FULL, method_constants
from ..maps import DEFAULT_ATOL, DEFAULT_MAX_STEPS, DEFAULT_RTOL, deployment_map
from ..parameters import to_nondimensional
from ..plotting import deployment_shade, plot_attitude_map, plot_log_map
from .paper import LOG_LP0_RANGE, LOG_TENSION_RANGE, log_maps

FULL_CODE = 200
FAILED_CODE = 255
ESM = Path(__file__).with_name("explorer.js")
"""The widget's JavaScript (an ES module; also imported by the browser tests and the benchmark)."""

STEP_CHOICES = (5.0, 2.5, 1.0)
"""IP steps offered by the in-page explorer, degrees (any other ``step_deg`` given is added)."""

MISSION = {"altitude_km": 1200.0, "length_km": 2.85, "tension_mN": 100.0, "mass_kg": 17.5, "speed_mps": 5.0}
"""The dimensional panel's starting mission: Table 1, row 3 of the paper."""


def encode_final_length(final_length, outcome):
    """uint8 codes of a map (0–199: final length in half-percent steps, 200: full, 255: failed), base64."""
    codes = np.clip(np.floor(200.0 * np.nan_to_num(final_length)), 0, 199).astype(np.uint8)
    codes = np.where(outcome == FULL, FULL_CODE, codes)
    codes = np.where(outcome == FAILED, FAILED_CODE, codes).astype(np.uint8)
    return base64.b64encode(codes.tobytes()).decode("ascii")


class MapView(anywidget.AnyWidget):
    """Browser-drawn deployment map, AD/PFD readout and AD log map (see the module docstring)."""

    _esm = traitlets.Unicode(ESM.read_text(encoding="utf-8")).tag(sync=True)
    mode = traitlets.Unicode("compute").tag(sync=True)   # "compute": in the page; "live": the kernel's map
    lp0 = traitlets.Float(1.0).tag(sync=True)
    tension = traitlets.Float(1.0).tag(sync=True)
    # compute mode: what the page integrates with
    step_deg = traitlets.Float(5.0).tag(sync=True)
    step_choices = traitlets.List(traitlets.Float(), list(STEP_CHOICES)).tag(sync=True)
    rtol = traitlets.Float(DEFAULT_RTOL).tag(sync=True)
    atol = traitlets.Float(DEFAULT_ATOL).tag(sync=True)
    initial_length = traitlets.Float(INITIAL_LENGTH).tag(sync=True)
    max_steps = traitlets.Int(DEFAULT_MAX_STEPS).tag(sync=True)
    drag = traitlets.Float(0.0).tag(sync=True)
    method = traitlets.Dict(method_constants()).tag(sync=True)
    physics = traitlets.Dict({"mu": EARTH_MU_M3PS2, "earthRadius": EARTH_RADIUS_M}).tag(sync=True)
    dimensional = traitlets.Dict(MISSION).tag(sync=True)
    # live mode: the map of the current pair, computed by the kernel
    n_angles = traitlets.Int(37).tag(sync=True)
    current_b64 = traitlets.Unicode("").tag(sync=True)
    current_ad = traitlets.Float(None, allow_none=True).tag(sync=True)   # None: not computed, or failed runs
    current_pfd = traitlets.Float(None, allow_none=True).tag(sync=True)
    # background: AD shades of the log map, row-major over (tension, lp0)
    log_shades_b64 = traitlets.Unicode("").tag(sync=True)
    log_lp0_count = traitlets.Int(0).tag(sync=True)
    log_tension_count = traitlets.Int(0).tag(sync=True)
    log_range = traitlets.List(traitlets.Float(), [*LOG_LP0_RANGE, *LOG_TENSION_RANGE]).tag(sync=True)


def _log_background(view, log_points, rtol, atol, progress):
    grid = log_maps(points=log_points, rtol=rtol, atol=atol, progress=progress)
    shades = deployment_shade(grid.average_deployment, grid.full_deployment >= 100.0).astype(np.uint8)
    view.log_shades_b64 = base64.b64encode(shades.tobytes()).decode("ascii")
    view.log_lp0_count = int(grid.lp0.size)
    view.log_tension_count = int(grid.tension.size)
    return grid


def mission_pair():
    """(L̃′₀, T̃₀) of :data:`MISSION` by Eq. (7): where both explorers start."""
    m = MISSION
    return to_nondimensional(m["altitude_km"] * 1e3, m["length_km"] * 1e3, m["tension_mN"] * 1e-3, m["mass_kg"],
                             m["speed_mps"])


def _check_pair_in_range(lp0, tension):
    lp0 = check_number("lp0", lp0, *LOG_LP0_RANGE)
    tension = check_number("tension", tension, *LOG_TENSION_RANGE)
    return lp0, tension


def static_explorer(step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, log_points=101, lp0=None, tension=None,
                    progress=True):
    """A :class:`MapView` that integrates every map in the page (no kernel, no precomputed maps).

    Parameters
    ----------
    step_deg : float
        Starting IP grid step, degrees (a divisor of 90); the page offers it and :data:`STEP_CHOICES`.
    rtol, atol : float
        Tolerances of the page's integrator (as for :func:`tetherlib.deployment_map`).
    log_points : int
        Points per axis of the background AD log map (computed here, by the library, cached).
    lp0, tension : float, optional
        Starting pair (L̃′₀ in [0.2, 22], T̃₀ in [0.1, 220]); default: :func:`mission_pair`.
    progress : bool
        Progress bar while the background map is computed.
    """
    step_deg = check_step_deg(step_deg)
    rtol, atol = check_tolerances(rtol, atol)
    default_lp0, default_tension = mission_pair()
    lp0, tension = _check_pair_in_range(default_lp0 if lp0 is None else lp0,
                                        default_tension if tension is None else tension)
    view = MapView(mode="compute", lp0=lp0, tension=tension, step_deg=step_deg, rtol=rtol, atol=atol,
                   step_choices=sorted({step_deg, *STEP_CHOICES}, reverse=True))
    _log_background(view, log_points, rtol, atol, progress)
    return view


def live_explorer_figure(lp0=None, tension=None, step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL,
                         log_points=101, progress=True):
    """The picture of what :func:`live_explorer` shows: the IP map of one pair and that pair on the AD log map.

    For the static book, where the live explorer's controls could not recompute.  Returns a figure.
    """
    import matplotlib.pyplot as plt

    default_lp0, default_tension = mission_pair()
    lp0, tension = _check_pair_in_range(default_lp0 if lp0 is None else lp0,
                                        default_tension if tension is None else tension)
    result = deployment_map(lp0, tension, step_deg, rtol, atol)
    grid = log_maps(points=log_points, rtol=rtol, atol=atol, progress=progress)
    figure, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    plot_attitude_map(left, result)
    left.set_title(f"$(\\tilde L'_0, \\tilde T_0)$ = ({lp0:.4g}, {tension:.4g}): "
                   f"AD = {result.average_deployment:.2f} %, PFD = {result.full_deployment:.2f} %", fontsize=9)
    plot_log_map(right, grid, marks=[(lp0, tension, "")])
    right.set_title("AD over the paper's ranges; red: the pair", fontsize=9)
    figure.tight_layout()
    return figure


class LiveExplorer:
    """ipywidgets controls driving a live :class:`MapView`; ``.widget`` is what to display."""

    def __init__(self, lp0=1.8332, tension=2.1891, step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL,
                 log_points=101, dimensional=True, progress=True):
        import ipywidgets as widgets

        self.rtol, self.atol = rtol, atol
        self.view = MapView(mode="live")
        _log_background(self.view, log_points, rtol, atol, progress)
        self.lp0 = widgets.FloatLogSlider(value=lp0, base=10, min=math.log10(LOG_LP0_RANGE[0]),
                                          max=math.log10(LOG_LP0_RANGE[1]), step=0.005,
                                          description="L̃′₀", readout_format=".4g", continuous_update=True)
        self.tension = widgets.FloatLogSlider(value=tension, base=10, min=math.log10(LOG_TENSION_RANGE[0]),
                                              max=math.log10(LOG_TENSION_RANGE[1]), step=0.005,
                                              description="T̃₀", readout_format=".4g", continuous_update=True)
        steps = {10.0: "10°", 5.0: "5° (paper)", 2.5: "2.5°", 1.0: "1°"}
        steps.setdefault(check_step_deg(step_deg), f"{step_deg:g}°")
        self.step = widgets.Dropdown(options=[(label, value) for value, label in sorted(steps.items(), reverse=True)],
                                     value=float(step_deg), description="IP step")
        self.message = widgets.HTML()
        for control in (self.lp0, self.tension, self.step):
            control.observe(self._update, names="value")
        rows = [widgets.HBox([self.lp0, self.tension, self.step])]
        if dimensional:
            self.inputs = {
                "altitude_km": widgets.BoundedFloatText(MISSION["altitude_km"], min=0, max=100000, description="h (km)"),
                "length_km": widgets.BoundedFloatText(MISSION["length_km"], min=0.001, max=1000, description="L_f (km)"),
                "tension_mN": widgets.BoundedFloatText(MISSION["tension_mN"], min=0, max=1e6, description="T₀ (mN)"),
                "mass_kg": widgets.BoundedFloatText(MISSION["mass_kg"], min=0.001, max=1e6, description="m̄ (kg)"),
                "speed_mps": widgets.BoundedFloatText(MISSION["speed_mps"], min=0.001, max=1e4, description="L̇₀ (m/s)"),
            }
            apply = widgets.Button(description="set (L̃′₀, T̃₀) from these")
            apply.on_click(self._from_dimensional)
            rows.append(widgets.HBox(list(self.inputs.values())[:3]))
            rows.append(widgets.HBox(list(self.inputs.values())[3:] + [apply]))
        rows += [self.message, self.view]
        self.widget = widgets.VBox(rows)
        self._update()

    def _from_dimensional(self, _button=None):
        values = {name: control.value for name, control in self.inputs.items()}
        try:
            lp0, tension = to_nondimensional(values["altitude_km"] * 1e3, values["length_km"] * 1e3,
                                             values["tension_mN"] * 1e-3, values["mass_kg"], values["speed_mps"])
        except ValueError as error:
            self.message.value = f"<b>{error}</b>"
            return
        outside = not (LOG_LP0_RANGE[0] <= lp0 <= LOG_LP0_RANGE[1] and LOG_TENSION_RANGE[0] <= tension <= LOG_TENSION_RANGE[1])
        self.message.value = (f"(L̃′₀, T̃₀) = ({lp0:.4g}, {tension:.4g})" +
                              (" lies outside the paper's ranges; the sliders are clipped to them" if outside else ""))
        with self.view.hold_sync():
            self.lp0.value, self.tension.value = lp0, tension

    def _update(self, _change=None):
        result = deployment_map(self.lp0.value, self.tension.value, self.step.value, self.rtol, self.atol)
        with self.view.hold_sync():
            self.view.n_angles = int(result.pitch_deg.size)
            self.view.lp0, self.view.tension = float(result.lp0), float(result.tension)
            self.view.current_b64 = encode_final_length(result.final_length, result.outcome)
            failed = result.failed_count > 0   # NaN would not survive JSON
            self.view.current_ad = None if failed else result.average_deployment
            self.view.current_pfd = None if failed else result.full_deployment
        return result


def live_explorer(lp0=1.8332, tension=2.1891, step_deg=5.0, **options):
    """ipywidgets sliders (log L̃′₀, log T̃₀, IP step, dimensional inputs) whose map the kernel recomputes.

    Needs a running kernel (in a static page nothing could recompute: the book shows
    :func:`live_explorer_figure` instead).
    Returns a :class:`LiveExplorer`; display its ``.widget``.
    """
    return LiveExplorer(lp0, tension, step_deg, **options)
