"""Explore (T̃₀, L̃′₀): a live explorer for a running kernel and a static one for the built book.

Both show the six-shade deployment map over the initial positions, AD, PFD and
where the pair sits on the 101 × 101 AD log map, drawn in the browser by one
anywidget (:class:`MapView`) whose JavaScript reads everything it draws from
its traitlets:

* :func:`static_explorer` holds a precomputed set of maps on a log-spaced
  (L̃′₀, T̃₀) grid and draws its own sliders: dragging them shows the nearest
  precomputed point, with no kernel and no network (the state is saved in the
  notebook and rendered by the widget manager of the static page);
* :func:`live_explorer` puts ipywidgets sliders (log-scale T̃₀ and L̃′₀, the IP
  step, optional dimensional inputs) in front of the same view and recomputes
  the map on every change (a 37 × 37 map takes milliseconds, so each slider
  message is handled before the next arrives: no queue of stale redraws).

Maps travel as base64 uint8: 0–199 is the final length in half-percent steps,
200 is full deployment, 255 a failed run.
"""

import base64
import math

import anywidget
import numpy as np
import traitlets

from .._validation import check_step_deg, check_whole
from ..core.stepper import FAILED, FULL
from ..maps import DEFAULT_ATOL, DEFAULT_RTOL, deployment_map
from ..plotting import deployment_shade
from ..sweeps import log_values, sweep
from .paper import LOG_LP0_RANGE, LOG_TENSION_RANGE, log_maps

FULL_CODE = 200
FAILED_CODE = 255

_ESM = r"""
const GRAYS = ["#000000", "#333333", "#666666", "#999999", "#cccccc", "#ffffff"];
const LABELS = ["[0, 10)", "[10, 25)", "[25, 50)", "[50, 75)", "[75, 100)", "100"];

function decode(b64) {
  const raw = atob(b64 || "");
  const out = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) out[i] = raw.charCodeAt(i);
  return out;
}
function shadeOf(code) {
  if (code === 200) return 5;
  if (code === 255) return -1;
  const p = code / 2;
  return p < 10 ? 0 : p < 25 ? 1 : p < 50 ? 2 : p < 75 ? 3 : 4;
}
// Draw a cols x rows grid of shades (row 0 at the bottom) into the box, crisp, via an offscreen image.
function blit(ctx, cols, rows, shadeAt, x, y, w, h) {
  if (!cols || !rows) return;
  const off = document.createElement("canvas"); off.width = cols; off.height = rows;
  const octx = off.getContext("2d"), image = octx.createImageData(cols, rows);
  for (let i = 0; i < rows; i++) for (let j = 0; j < cols; j++) {
    const s = shadeAt(i * cols + j), p = 4 * ((rows - 1 - i) * cols + j);
    const level = s < 0 ? [214, 39, 40] : [51 * s, 51 * s, 51 * s];
    image.data[p] = level[0]; image.data[p + 1] = level[1]; image.data[p + 2] = level[2]; image.data[p + 3] = 255;
  }
  octx.putImageData(image, 0, 0);
  ctx.imageSmoothingEnabled = false;
  ctx.drawImage(off, x, y, w, h);
}
function fmt(x, digits) { return Number.isFinite(x) ? x.toFixed(digits) : "n/a"; }

function drawAttitudeMap(canvas, codes, n) {
  const ctx = canvas.getContext("2d");
  const W = canvas.width, H = canvas.height, left = 44, bottom = 34, top = 8, right = 8;
  ctx.fillStyle = "#ffffff"; ctx.fillRect(0, 0, W, H);
  blit(ctx, n, n, k => { const s = shadeOf(codes[k]); return s < 0 ? -1 : s; }, left, top, W - left - right, H - top - bottom);
  ctx.strokeStyle = "#444"; ctx.strokeRect(left, top, W - left - right, H - top - bottom);
  ctx.fillStyle = "#000"; ctx.font = "11px sans-serif"; ctx.textAlign = "center";
  for (const deg of [-90, -45, 0, 45, 90]) {
    const f = (deg + 90) / 180;
    ctx.fillText(String(deg), left + f * (W - left - right), H - bottom + 14);
    ctx.textAlign = "right";
    ctx.fillText(String(deg), left - 4, H - bottom - f * (H - top - bottom) + 4);
    ctx.textAlign = "center";
  }
  ctx.fillText("initial roll \u03c6\u2080 (deg)", left + (W - left - right) / 2, H - 4);
  ctx.save(); ctx.translate(11, top + (H - top - bottom) / 2); ctx.rotate(-Math.PI / 2);
  ctx.fillText("initial pitch \u03b8\u2080 (deg)", 0, 0); ctx.restore();
}

function drawLogMap(canvas, shades, nl, nt, range, point, nearest) {
  const ctx = canvas.getContext("2d");
  const W = canvas.width, H = canvas.height, left = 44, bottom = 34, top = 8, right = 8;
  const pw = W - left - right, ph = H - top - bottom;
  ctx.fillStyle = "#ffffff"; ctx.fillRect(0, 0, W, H);
  blit(ctx, nl, nt, k => shades[k], left, top, pw, ph);
  const lx = Math.log10(range[0]), ux = Math.log10(range[1]), ly = Math.log10(range[2]), uy = Math.log10(range[3]);
  const X = v => left + (Math.log10(v) - lx) / (ux - lx) * pw;
  const Y = v => H - bottom - (Math.log10(v) - ly) / (uy - ly) * ph;
  ctx.strokeStyle = "#444"; ctx.strokeRect(left, top, pw, ph);
  ctx.fillStyle = "#000"; ctx.font = "11px sans-serif"; ctx.textAlign = "center";
  for (const v of [0.2, 1, 10, 22]) ctx.fillText(String(v), X(v), H - bottom + 14);
  ctx.textAlign = "right";
  for (const v of [0.1, 1, 10, 100, 220]) ctx.fillText(String(v), left - 4, Y(v) + 4);
  ctx.textAlign = "center";
  ctx.fillText("L\u2032\u2080", left + pw / 2, H - 4);
  ctx.save(); ctx.translate(11, top + ph / 2); ctx.rotate(-Math.PI / 2); ctx.fillText("T\u2080", 0, 0); ctx.restore();
  const mark = (p, color, r) => {
    ctx.strokeStyle = color; ctx.lineWidth = 2; ctx.beginPath();
    ctx.arc(X(p[0]), Y(p[1]), r, 0, 2 * Math.PI); ctx.stroke(); ctx.lineWidth = 1;
  };
  if (nearest) mark(nearest, "#1f77b4", 7);
  mark(point, "#d62728", 4);
}

function render({ model, el }) {
  const root = document.createElement("div");
  root.className = "tetherlib-explorer";
  root.style.cssText = "font-family: sans-serif; font-size: 14px; max-width: 820px;";
  const controls = document.createElement("div");
  const makeSlider = (name, label) => {
    const row = document.createElement("label");
    row.style.cssText = "display: flex; align-items: center; gap: 8px; margin: 4px 0;";
    const text = document.createElement("span"); text.style.minWidth = "150px";
    const input = document.createElement("input");
    input.type = "range"; input.step = "0.001"; input.className = "tl-slider-" + name; input.style.flex = "1";
    row.append(text, input); controls.append(row);
    return { input, text, label };
  };
  const lp0Slider = makeSlider("lp0", "L\u2032\u2080");
  const tensionSlider = makeSlider("tension", "T\u2080");
  const readout = document.createElement("div");
  readout.style.cssText = "margin: 6px 0; font-family: monospace;";
  const ad = document.createElement("span"); ad.className = "tl-ad";
  const pfd = document.createElement("span"); pfd.className = "tl-pfd";
  const point = document.createElement("div"); point.className = "tl-point";
  readout.append(ad, document.createTextNode("   "), pfd, point);
  const figures = document.createElement("div");
  figures.style.cssText = "display: flex; flex-wrap: wrap; gap: 12px;";
  const attitude = document.createElement("canvas"); attitude.width = 330; attitude.height = 310;
  attitude.className = "tl-attitude-map";
  const logmap = document.createElement("canvas"); logmap.width = 330; logmap.height = 310;
  logmap.className = "tl-log-map";
  figures.append(attitude, logmap);
  const legend = document.createElement("div");
  legend.style.cssText = "display: flex; gap: 10px; font-size: 12px; margin-top: 4px;";
  GRAYS.forEach((g, i) => {
    const item = document.createElement("span");
    item.innerHTML = `<span style="display:inline-block;width:12px;height:12px;background:${g};border:1px solid #888;vertical-align:middle"></span> ${LABELS[i]} %`;
    legend.append(item);
  });
  const note = document.createElement("div");
  note.style.cssText = "font-size: 12px; color: #555; margin-top: 4px;";
  note.textContent = "Left: deployment over initial attitudes (6 shades, white = full). Right: AD over (L\u2032\u2080, T\u2080); red: the shown pair.";
  root.append(controls, readout, figures, legend, note);
  el.append(root);

  let cache = {};
  function data() {
    if (cache.maps === undefined) {
      cache.maps = decode(model.get("maps_b64"));
      cache.log = decode(model.get("log_shades_b64"));
    }
    return cache;
  }
  model.on("change:maps_b64", () => { cache = {}; draw(); });
  model.on("change:log_shades_b64", () => { cache = {}; draw(); });

  function nearestIndex(values, v) {
    let best = 0, dist = Infinity;
    values.forEach((x, k) => { const d = Math.abs(Math.log(x) - Math.log(v)); if (d < dist) { dist = d; best = k; } });
    return best;
  }
  function draw() {
    const live = model.get("mode") === "live";
    controls.style.display = live ? "none" : "block";
    const n = model.get("n_angles");
    const lv = model.get("lp0_values"), tv = model.get("tension_values");
    const lp0 = model.get("lp0"), tension = model.get("tension");
    let codes, adv, pfdv, shown;
    if (live) {
      codes = decode(model.get("current_b64"));
      adv = model.get("current_ad"); pfdv = model.get("current_pfd"); shown = [lp0, tension];
      point.textContent = `computed for L\u2032\u2080 = ${fmt(lp0, 4)}, T\u2080 = ${fmt(tension, 4)} (${n} \u00d7 ${n} attitudes)`;
    } else {
      const j = nearestIndex(lv, lp0), i = nearestIndex(tv, tension), k = i * lv.length + j;
      const size = n * n;
      codes = data().maps.subarray(k * size, (k + 1) * size);
      adv = model.get("ad")[k]; pfdv = model.get("pfd")[k]; shown = [lv[j], tv[i]];
      point.textContent = `nearest precomputed point: L\u2032\u2080 = ${fmt(lv[j], 4)}, T\u2080 = ${fmt(tv[i], 4)} ` +
        `(of ${lv.length} \u00d7 ${tv.length}; slider at ${fmt(lp0, 4)}, ${fmt(tension, 4)})`;
    }
    ad.textContent = `AD = ${fmt(adv, 2)} %`;
    pfd.textContent = `PFD = ${fmt(pfdv, 2)} %`;
    drawAttitudeMap(attitude, codes, n);
    const range = model.get("log_range");
    drawLogMap(logmap, data().log, model.get("log_lp0_count"), model.get("log_tension_count"), range,
               [lp0, tension], live ? null : shown);
    for (const [s, v, lo, hi] of [[lp0Slider, lp0, range[0], range[1]], [tensionSlider, tension, range[2], range[3]]]) {
      s.input.min = String(Math.log10(lo)); s.input.max = String(Math.log10(hi));
      if (document.activeElement !== s.input) s.input.value = String(Math.log10(v));
      s.text.textContent = `${s.label} = ${fmt(v, 4)}`;
    }
  }
  for (const [s, name] of [[lp0Slider, "lp0"], [tensionSlider, "tension"]]) {
    s.input.addEventListener("input", () => {
      model.set(name, Math.pow(10, parseFloat(s.input.value)));
      model.save_changes();   // without a kernel (static page) this only updates the local model
      draw();
    });
  }
  for (const name of ["mode", "lp0", "tension", "current_b64", "current_ad", "current_pfd", "n_angles"]) {
    model.on("change:" + name, draw);
  }
  draw();
}
export default { render };
"""


def encode_final_length(final_length, outcome):
    """uint8 codes of a map (0–199: final length in half-percent steps, 200: full, 255: failed), base64."""
    codes = np.clip(np.floor(200.0 * np.nan_to_num(final_length)), 0, 199).astype(np.uint8)
    codes = np.where(outcome == FULL, FULL_CODE, codes)
    codes = np.where(outcome == FAILED, FAILED_CODE, codes).astype(np.uint8)
    return base64.b64encode(codes.tobytes()).decode("ascii")


class MapView(anywidget.AnyWidget):
    """Browser-drawn deployment map, AD/PFD readout and AD log map (see the module docstring)."""

    _esm = traitlets.Unicode(_ESM).tag(sync=True)
    mode = traitlets.Unicode("static").tag(sync=True)
    n_angles = traitlets.Int(37).tag(sync=True)
    lp0 = traitlets.Float(1.0).tag(sync=True)
    tension = traitlets.Float(1.0).tag(sync=True)
    # static mode: maps of the precomputed grid, row-major over (tension, lp0)
    lp0_values = traitlets.List(traitlets.Float()).tag(sync=True)
    tension_values = traitlets.List(traitlets.Float()).tag(sync=True)
    maps_b64 = traitlets.Unicode("").tag(sync=True)
    ad = traitlets.List(traitlets.Float()).tag(sync=True)
    pfd = traitlets.List(traitlets.Float()).tag(sync=True)
    # live mode: the map of the current pair
    current_b64 = traitlets.Unicode("").tag(sync=True)
    current_ad = traitlets.Float(math.nan, allow_none=True).tag(sync=True)
    current_pfd = traitlets.Float(math.nan, allow_none=True).tag(sync=True)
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


def explorer_points(points):
    """The precomputed (L̃′₀ values, T̃₀ values) of the static explorer: ``points`` log-spaced each."""
    points = check_whole("points", points, 2, 40)
    return log_values(*LOG_LP0_RANGE, points), log_values(*LOG_TENSION_RANGE, points)


def static_explorer(points=16, step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, log_points=101, progress=True):
    """A :class:`MapView` over ``points × points`` precomputed pairs, with its own sliders (no kernel needed).

    The payload is ``points² × n_IP`` bytes of maps (16² × 37² = 350 kB, 467 kB as base64)
    plus ``log_points²`` bytes of background.
    """
    lp0_values, tension_values = explorer_points(points)
    grid = sweep(lp0_values, tension_values, step_deg, rtol, atol, keep_maps=True, progress=progress)
    from ..core.stepper import STOPPED

    outcome = np.where(np.isnan(grid.final_length), FAILED,
                       np.where(grid.final_length >= 1.0, FULL, STOPPED))
    view = MapView(mode="static", n_angles=int(grid.pitch_deg.size),
                   lp0_values=[float(v) for v in lp0_values], tension_values=[float(v) for v in tension_values],
                   maps_b64=encode_final_length(grid.final_length, outcome),
                   ad=[float(v) for v in grid.average_deployment.ravel()],
                   pfd=[float(v) for v in grid.full_deployment.ravel()],
                   lp0=float(lp0_values[points // 2]), tension=float(tension_values[points // 2]))
    _log_background(view, log_points, rtol, atol, progress)
    return view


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
                                          description="L′₀", readout_format=".4g", continuous_update=True)
        self.tension = widgets.FloatLogSlider(value=tension, base=10, min=math.log10(LOG_TENSION_RANGE[0]),
                                              max=math.log10(LOG_TENSION_RANGE[1]), step=0.005,
                                              description="T₀", readout_format=".4g", continuous_update=True)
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
                "altitude_km": widgets.BoundedFloatText(1200.0, min=0, max=100000, description="h (km)"),
                "length_km": widgets.BoundedFloatText(2.85, min=0.001, max=1000, description="L_f (km)"),
                "tension_mN": widgets.BoundedFloatText(100.0, min=0, max=1e6, description="T₀ (mN)"),
                "mass_kg": widgets.BoundedFloatText(17.5, min=0.001, max=1e6, description="m̄ (kg)"),
                "speed_mps": widgets.BoundedFloatText(5.0, min=0.001, max=1e4, description="L̇₀ (m/s)"),
            }
            apply = widgets.Button(description="set L′₀, T₀ from these")
            apply.on_click(self._from_dimensional)
            rows.append(widgets.HBox(list(self.inputs.values())[:3]))
            rows.append(widgets.HBox(list(self.inputs.values())[3:] + [apply]))
        rows += [self.message, self.view]
        self.widget = widgets.VBox(rows)
        self._update()

    def _from_dimensional(self, _button=None):
        from ..parameters import to_nondimensional

        values = {name: control.value for name, control in self.inputs.items()}
        try:
            lp0, tension = to_nondimensional(values["altitude_km"] * 1e3, values["length_km"] * 1e3,
                                             values["tension_mN"] * 1e-3, values["mass_kg"], values["speed_mps"])
        except ValueError as error:
            self.message.value = f"<b>{error}</b>"
            return
        outside = not (LOG_LP0_RANGE[0] <= lp0 <= LOG_LP0_RANGE[1] and LOG_TENSION_RANGE[0] <= tension <= LOG_TENSION_RANGE[1])
        self.message.value = (f"(L′₀, T₀) = ({lp0:.4g}, {tension:.4g})" +
                              (" lies outside the paper's ranges; the sliders are clipped to them" if outside else ""))
        with self.view.hold_sync():
            self.lp0.value, self.tension.value = lp0, tension

    def _update(self, _change=None):
        result = deployment_map(self.lp0.value, self.tension.value, self.step.value, self.rtol, self.atol)
        with self.view.hold_sync():
            self.view.n_angles = int(result.pitch_deg.size)
            self.view.lp0, self.view.tension = float(result.lp0), float(result.tension)
            self.view.current_b64 = encode_final_length(result.final_length, result.outcome)
            self.view.current_ad = result.average_deployment
            self.view.current_pfd = result.full_deployment
        return result


def live_explorer(lp0=1.8332, tension=2.1891, step_deg=5.0, **options):
    """ipywidgets sliders (log T̃₀, log L̃′₀, IP step, dimensional inputs) that recompute the map live.

    Needs a running kernel; in a static page the sliders render but nothing recomputes.
    Returns a :class:`LiveExplorer`; display its ``.widget``.
    """
    return LiveExplorer(lp0, tension, step_deg, **options)
