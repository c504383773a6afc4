"""The reports the command line prints: a map's numbers as a JSON-ready dict and as text; a design's as text
and Markdown.

Each report is first a dict of plain numbers (what ``--json`` prints, through :func:`strict_json`), then
text made from that dict: ``tetherlib map`` and ``predict`` print :func:`format_map`, ``tetherlib sweep``
:func:`format_sweep`, ``tetherlib design`` :func:`format_design` (also
:meth:`tetherlib.design.DesignReport.summary`), and the book shows :func:`format_design_markdown`
(:meth:`tetherlib.design.DesignReport.summary_markdown`).
"""

import math

import numpy as np


def map_report(result, step_deg):
    """The numbers of a :class:`~tetherlib.maps.DeploymentMap` made on the grid of ``step_deg``, as a JSON-ready dict:
    AD, PFD, the counts of outcomes, the worst and best IPs, the time to the event (in orbits) and the largest
    end rates (the libration the deployment leaves); on an eccentric orbit also the orbit (``orbit``)."""
    if np.isfinite(result.final_length).any():
        worst, best = result.worst, result.best
    else:
        worst = best = (math.nan, math.nan, math.nan)
    report = {
        "lp0": result.lp0, "tension": result.tension, "drag": result.drag,
        "average_deployment": result.average_deployment, "full_deployment": result.full_deployment,
        "attitudes": result.count, "full": result.full_count, "stopped": result.stopped_count,
        "failed": result.failed_count,
        "worst_ip": {"pitch_deg": worst[0], "roll_deg": worst[1], "final_length": worst[2]},
        "best_ip": {"pitch_deg": best[0], "roll_deg": best[1], "final_length": best[2]},
        "duration_orbits": _spread(result.duration / (2 * math.pi)),
        "end_libration": {"pitch_rate_max": _finite_max(np.abs(result.end_pitch_rate)),
                          "roll_rate_max": _finite_max(np.abs(result.end_roll_rate))},
        "step_deg": step_deg, "rtol": result.rtol, "atol": result.atol,
        "initial_length": result.initial_length, "tether_mass_ratio": result.tether_mass_ratio,
    }
    if result.eccentricity:
        report["orbit"] = {"eccentricity": result.eccentricity, "true_anomaly_deg": result.true_anomaly_deg}
    return report


def undefined_reasons(report):
    """Why a report's numbers may be undefined (NaN), by key: what ``--json`` puts beside its nulls (``report``:
    the ``failed`` and ``attitudes`` counts of a :func:`map_report`, or zeros for the other commands)."""
    failed = f"{report['failed']} of {report['attitudes']} trajectories failed (the integrator gave up)"
    return {"average_deployment": failed, "full_deployment": failed,
            "pitch_deg": "every trajectory failed" if report["failed"] == report["attitudes"] else
            "the tether ends along the orbit normal, where pitch is undefined",
            "roll_deg": "every trajectory failed", "final_length": "every trajectory failed",
            "min": "no trajectory reached a terminal event", "median": "no trajectory reached a terminal event",
            "max": "no trajectory reached a terminal event",
            "pitch_rate_max": "no finite end rate (every trajectory failed or ended along the orbit normal)",
            "roll_rate_max": "no finite end rate (every trajectory failed)",
            "pfd": "no deployment map was run (verify=False) or it failed",
            "ad": "no deployment map was run (verify=False) or it failed",
            "worst_pfd": "no deployment map was run (verify=False) or it failed",
            "worst_ad": "no deployment map was run (verify=False) or it failed",
            "average_deployment_range": "every pair had a failed trajectory"}


def strict_json(value, reasons=None):
    """A copy of ``value`` that strict JSON parsers accept: every NaN or ±inf becomes ``null`` and a key
    ``<key>_reason`` beside it says why (``reasons[key]``, else what the number was)."""
    reasons = reasons or {}

    def bad(item):
        return isinstance(item, float) and not math.isfinite(item)

    if isinstance(value, dict):
        out = {}
        for key, item in value.items():
            item = _plain(item)
            out[key] = None if bad(item) else strict_json(item, reasons)
            if bad(item) or (isinstance(item, (list, tuple)) and any(bad(_plain(v)) for v in item)):
                out[f"{key}_reason"] = reasons.get(key, f"not a finite number ({item!r})" if bad(item)
                                                   else "an entry is not a finite number")
        return out
    if isinstance(value, (list, tuple)):
        return [None if bad(_plain(item)) else strict_json(_plain(item), reasons) for item in value]
    return value


def _plain(item):
    if isinstance(item, np.generic):
        return item.item()
    return item


def _format(value, spec, undefined="undefined"):
    return undefined if not math.isfinite(value) else format(value, spec)


def _finite_max(values):
    finite = values[np.isfinite(values)]
    return float(finite.max()) if finite.size else math.nan


def _spread(values):
    """min / median / max of the finite entries (time to the terminal event over the IPs)."""
    finite = values[np.isfinite(values)]
    if not finite.size:
        return {"min": math.nan, "median": math.nan, "max": math.nan}
    return {"min": float(finite.min()), "median": float(np.median(finite)), "max": float(finite.max())}


def format_map(report):
    """Text for a :func:`map_report` dict (what ``tetherlib map`` and ``tetherlib predict`` print)."""
    lines = [f"nondimensional speed  L'0 = {report['lp0']:.6g}",
             f"nondimensional tension T0 = {report['tension']:.6g}"
             + (f"   (quadratic friction k = {report['drag']:.6g})" if report["drag"] else "")]
    gravity = report.get("gravity", {})
    if gravity.get("model") == "exact":
        lines.append(f"exact gravity: length ratio L_f/(R_e + h) = {gravity['length_ratio']:.6g}, "
                     f"mass fraction m_A/(m_A + m_B) = {gravity['mass_fraction']:.6g}")
    if report.get("tether_mass_ratio"):
        lines.append(f"tether mass / effective mass  mu = {report['tether_mass_ratio']:.6g}")
    orbit = report.get("orbit")
    if orbit:
        apsides = (f" (perigee {orbit['perigee_km']:.6g} km, apogee {orbit['apogee_km']:.6g} km)"
                   if "perigee_km" in orbit else "")
        lines.append(f"eccentric orbit: e = {orbit['eccentricity']:.6g}{apsides}, released at true anomaly "
                     f"{orbit['true_anomaly_deg']:.6g} deg; L'0, T0 and times in units of the mean motion")
    failed = f" ({report['failed']} of {report['attitudes']} trajectories failed)" if report["failed"] else ""
    average = report["average_deployment"]
    lines.append(f"average deployment     AD = {_format(average, '.2f')}"
                 + (" % of the tether length" if math.isfinite(average) else failed))
    lines.append(f"full deployment       PFD = {_format(report['full_deployment'], '.2f')}"
                 + (" % of initial attitudes" if math.isfinite(report["full_deployment"]) else "")
                 + f" ({report['full']} of {report['attitudes']}; {report['failed']} failed)")
    for label, key in (("worst", "worst_ip"), ("best", "best_ip")):
        ip = report[key]
        if not math.isfinite(ip["final_length"]):
            lines.append(f"{label:>5} attitude: undefined (every trajectory failed)")
            continue
        lines.append(f"{label:>5} attitude: pitch {ip['pitch_deg']:+.1f} deg, roll {ip['roll_deg']:+.1f} deg "
                     f"-> {100 * ip['final_length']:.2f} % deployed")
    spread = report["duration_orbits"]
    if not math.isfinite(spread["min"]):
        lines.append("time to stop or full length: undefined (no trajectory reached a terminal event)")
    else:
        line = f"time to stop or full length: {spread['min']:.3f} to {spread['max']:.3f} orbits"
        if "duration_min" in report:
            line += f" ({report['duration_min']['min']:.1f} to {report['duration_min']['max']:.1f} min)"
        lines.append(line)
    return "\n".join(lines)


def format_sweep(report):
    """The line ``tetherlib sweep`` prints for the dict it makes of a :class:`~tetherlib.sweeps.Sweep`."""
    return (f"wrote {report['out']}: {report['tension_count']} x {report['lp0_count']} pairs "
            f"(rows T0, columns L'0), {report['failed']} failed trajectories; "
            f"{report['chunks_computed']} chunks computed, {report['chunks_reused']} reused from the cache")


# --------------------------------------------------------------------------------------------
# The design tool's report
# --------------------------------------------------------------------------------------------

def _percent(value):
    return f"{100 * value:.1f} %"


def _design_lines(name, point):
    bodies = point["body_masses_kg"]
    lines = [f"{name}: friction {point['tension_mN']:.1f} mN, separation speed {point['speed_mps']:.3g} m/s,",
             f"    effective mass {point['mass_kg']:.4g} kg"
             + (f" (end bodies {bodies[0]:.4g} kg and {bodies[1]:.4g} kg)" if bodies else "")]
    lines.append(f"    (L'0, T0) = ({point['lp0']:.4g}, {point['tension']:.4g})")
    if point["margin"] >= 0.001:
        lines.append(f"    margin {_percent(point['margin'])}: deploys fully even with "
                     f"{_percent(point['margin'])} less speed and {_percent(point['margin'])} more friction")
    elif point["margin"] >= 0:
        lines.append(f"    deploys fully with no margin to spare (margin {100 * point['margin']:.2g} %)")
    else:
        lines.append(f"    does not deploy fully from every attitude (margin {_percent(point['margin'])})")
    if not math.isnan(point["pfd"]):
        lines.append(f"    deployment map: PFD {point['pfd']:.2f} %, AD {point['ad']:.2f} %")
        if point["required_margin"] > 0:
            required = _percent(point["required_margin"])
            lines.append(f"    with {required} less speed and {required} more friction: PFD {point['worst_pfd']:.2f} %, "
                         f"AD {point['worst_ad']:.2f} %")
    return lines


def format_design(report):
    """Text for a :meth:`tetherlib.design.DesignReport.to_dict` dictionary (what ``tetherlib design`` prints; lines ≤ 100 characters)."""
    r = report["ranges"]
    margin = report["required_margin"]
    with_margin = f" with a {_percent(margin)} margin" if margin else ""
    lines = [
        f"mission: altitude {report['mission']['altitude_km']:g} km, "
        f"tether length {report['mission']['length_km']:g} km",
        f"design ranges: friction {r['tension_mN'][0]:g} to {r['tension_mN'][1]:g} mN, "
        f"separation speed {r['speed_mps'][0]:g} to {r['speed_mps'][1]:g} m/s,",
        f"    effective mass {r['mass_kg'][0]:.4g} to {r['mass_kg'][1]:.4g} kg ({r['mass_description']})",
        f"nondimensional box (Eq. 7): L'0 in [{r['lp0'][0]:.4g}, {r['lp0'][1]:.4g}], "
        f"T0 in [{r['tension'][0]:.4g}, {r['tension'][1]:.4g}]",
        "rule: every initial attitude deploys fully iff L'0 >= sqrt(1 + 2 T0)",
        "    (the attitudes along the orbit normal are the hardest)",
    ]
    if not report["reachable"]:
        lines.append("full deployment is NOT reachable within these ranges")
    else:
        lines.append("full deployment is reachable: at the largest effective mass, "
                     f"{_percent(report['full_fraction'])} of the friction x speed ranges")
        lines.append("    deploys fully" + (f", {_percent(report['feasible_fraction'])}{with_margin}" if margin else ""))
        if not report["meets_margin"]:
            lines.append(f"no design within the ranges keeps the required {_percent(margin)} margin")
    lines += _design_lines("largest margin", report["largest_margin"])
    if report["highest_tension"] is not None:
        title = f"highest friction{with_margin}" if margin else "highest friction that deploys fully"
        lines += _design_lines(title, report["highest_tension"])
        if report["tension_limit_mN"] >= r["tension_mN"][1]:
            lines.append(f"    (the whole friction range qualifies: the limit is {report['tension_limit_mN']:.1f} mN)")
    lines.append(f"the highest friction, {r['tension_mN'][1]:g} mN, needs a separation speed of at least "
                 f"{report['speed_needed_mps']:.3g} m/s")
    lines.append("    at the largest effective mass" + with_margin)
    if report["verified"] is None:
        lines.append("designs not checked with deployment maps (verify=False)")
    elif report["reachable"]:
        lines.append("every reported design that should deploy fully does so in its deployment maps"
                     if report["verified"] else "WARNING: a reported design failed its deployment-map check")
    return "\n".join(lines)


def format_design_markdown(report):
    """The same report as :func:`format_design`, as Markdown prose and a table of the designs (for the book)."""
    r = report["ranges"]
    margin = report["required_margin"]
    text = [f"Mission: altitude {report['mission']['altitude_km']:g} km, tether length "
            f"{report['mission']['length_km']:g} km; design ranges: friction {r['tension_mN'][0]:g}–"
            f"{r['tension_mN'][1]:g} mN, separation speed {r['speed_mps'][0]:g}–{r['speed_mps'][1]:g} m/s, "
            f"effective mass {r['mass_kg'][0]:.4g}–{r['mass_kg'][1]:.4g} kg ({r['mass_description']}), that is "
            f"$\\tilde L'_0 \\in$ [{r['lp0'][0]:.4g}, {r['lp0'][1]:.4g}] and $\\tilde T_0 \\in$ "
            f"[{r['tension'][0]:.4g}, {r['tension'][1]:.4g}] (Eq. 7)."]
    if not report["reachable"]:
        text.append("Full deployment is **not** reachable within these ranges.")
    else:
        share = (f"{_percent(report['full_fraction'])} of the friction × speed ranges deploys fully"
                 + (f", {_percent(report['feasible_fraction'])} with a {_percent(margin)} margin" if margin else ""))
        text.append(f"Full deployment is reachable: at the largest effective mass {share}."
                    + ("" if report["meets_margin"] or not margin
                       else f" No design within the ranges keeps the required {_percent(margin)} margin."))
    text.append(f"The highest friction, {r['tension_mN'][1]:g} mN, needs a separation speed of at least "
                f"{report['speed_needed_mps']:.3g} m/s at the largest effective mass"
                + (f" with a {_percent(margin)} margin." if margin else "."))
    designs = [("largest margin", report["largest_margin"])]
    if report["highest_tension"] is not None:
        designs.append((f"highest friction, {_percent(margin)} margin" if margin
                        else "highest friction, no margin", report["highest_tension"]))
    header = ["design", "$T_0$ (mN)", "$\\dot L_0$ (m/s)", "$\\bar m$ (kg)", "$(\\tilde L'_0, \\tilde T_0)$",
              "margin", "PFD / AD (%)"]
    if margin:
        header.append(f"at −{_percent(margin)} speed, +{_percent(margin)} friction: PFD / AD (%)")
    rows = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name, point in designs:
        cells = [name, f"{point['tension_mN']:.1f}", f"{point['speed_mps']:.3g}", f"{point['mass_kg']:.4g}",
                 f"({point['lp0']:.4g}, {point['tension']:.4g})", _percent(point["margin"]),
                 "—" if math.isnan(point["pfd"]) else f"{point['pfd']:.2f} / {point['ad']:.2f}"]
        if margin:
            cells.append("—" if math.isnan(point["worst_pfd"]) else f"{point['worst_pfd']:.2f} / {point['worst_ad']:.2f}")
        rows.append("| " + " | ".join(cells) + " |")
    if report["verified"] is not None and report["reachable"]:
        text.append("Every reported design that should deploy fully does so in its deployment maps."
                    if report["verified"] else "**A reported design failed its deployment-map check.**")
    return " ".join(text) + "\n\n" + "\n".join(rows)
