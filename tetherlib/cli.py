"""Command line: ``tetherlib map | predict | sweep | design`` (also ``python -m tetherlib``)."""

import argparse
import codecs
import json
import math
import os
import re
import sys
import warnings

import numpy as np

from . import __version__, _environment
from ._streams import write_stderr
from ._validation import (
    check_altitude,
    check_nonnegative,
    check_number,
    check_output_path,
    check_positive,
    check_range,
    check_tether_length,
)
from .core._numba import compiles_announced
from .core.constants import INITIAL_LENGTH
from .maps import compute_map
from .options import (
    DEFAULT_ATOL,
    DEFAULT_RTOL,
    ENGINES,
    FORMULATIONS,
    GRAVITY,
    TETHER_MASS_RATIO_MAX,
    Options,
)
from .parameters import (
    effective_mass,
    length_ratio,
    mass_fraction,
    orbital_rate,
    to_nondimensional,
    to_nondimensional_drag,
)
from .orbit import PERIGEE_ALTITUDE_MIN_M, check_perigee, eccentricity_of, semi_major_altitude_m
from .report import format_design, format_map, format_sweep, map_report, strict_json, undefined_reasons

DESCRIPTION = """\
Predict how far a tethered satellite deploys (Mantri, Mazzoleni & Padgett).

A deployment starts with the two end bodies at rest in the orbital frame,
separating at speed L'0 against a constant deployer friction T0, from every
initial attitude (pitch theta0, roll phi0) of a grid. It ends when the tether
stops (L' = 0) or reaches its full length. AD is the average final length in %
of the tether length; PFD is the % of initial attitudes that deploy fully.
Everything depends only on two numbers (Eq. 7):
  L'0 = separation speed / (orbital rate * tether length)
  T0  = tension / (effective mass * tether length * orbital rate^2)
"""

EPILOG = """\
examples:
  tetherlib predict --altitude-km 1200 --length-km 2.85 --tension-mN 100 --mass-kg 17.5 --speed-mps 5
  tetherlib predict --altitude-km 1200 --length-km 100 --tension-mN 100 --speed-mps 5 \
      --gravity exact --mass-a-kg 57.9 --mass-b-kg 12.1
  tetherlib predict --perigee-km 500 --apogee-km 1900 --true-anomaly-deg 180 --length-km 2.85 \
      --tension-mN 100 --mass-kg 17.5 --speed-mps 5
  tetherlib map --lp0 1.8332 --tension 2.1891 --json
  tetherlib map --lp0 1.8332 --tension 2.1891 --eccentricity 0.05 --true-anomaly-deg 90
  tetherlib sweep --lp0 0.2:22:101:log --tension 0.1:220:101:log --out maps.npz
  tetherlib sweep --lp0 0.2:22:101:log --tension 0.1:220:101:log --out maps.npz --scheduler local:2
  tetherlib design --altitude-km 1200 --length-km 3 --tension-mN 50:200 --speed-mps 3:6 \\
      --total-mass-kg 70 --min-body-mass-kg 12 --margin 0.1

An option given twice counts with its last value (so that a wrapper's defaults can be overridden).
"""


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line on stderr and exit code 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _float(text):
    """A number as typed: ``float(text)``, but a value that ``float`` would silently turn into ±inf or 0 is refused
    in the user's terms (``--rtol 1e-400`` is below the smallest positive float, not "0.0"); ``inf`` and ``nan``
    typed as such pass, for the library to say what range the option takes."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid number: {text!r}") from None
    spelled = text.strip().lower().replace("_", "")
    if math.isinf(value) and "inf" not in spelled:
        raise argparse.ArgumentTypeError(f"{text} is too large for a float (the largest is {sys.float_info.max:.4g})")
    mantissa = spelled.split("e")[0]
    if value == 0.0 and any(digit in mantissa for digit in "123456789"):
        size = " in magnitude" if spelled.startswith("-") else ""
        raise argparse.ArgumentTypeError(f"{text} is below the smallest positive float ({math.ulp(0.0):.3g}){size}: "
                                         "a float would hold it as 0")
    return value


def _number(text):
    value = _float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value  # ranges are checked by the library, which names them


def parse_values(text):
    """``start:stop:count[:log|lin]`` or a comma list ``1,2,3`` → 1-D array."""
    if ":" not in text:
        return np.array([_number(part) for part in text.split(",")])
    parts = text.split(":")
    if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3] not in ("log", "lin")):
        raise argparse.ArgumentTypeError(f"expected start:stop:count[:log|lin], got {text!r}")
    start, stop = _number(parts[0]), _number(parts[1])
    try:
        count = int(parts[2])
    except ValueError:
        raise argparse.ArgumentTypeError(f"count must be a whole number >= 1, got {parts[2]!r}") from None
    if count < 1 or count > 100_000:
        raise argparse.ArgumentTypeError(f"count must be in [1, 100000], got {count}")
    if len(parts) == 4 and parts[3] == "log":
        if start <= 0 or stop <= 0:
            raise argparse.ArgumentTypeError(f"log spacing needs start and stop > 0, got {text!r}")
        return np.geomspace(start, stop, count)
    return np.linspace(start, stop, count)


def _add_solver_options(parser):
    parser.add_argument("--step-deg", type=_float, default=5.0, metavar="DEG",
                        help="initial-attitude grid step, a divisor of 90 (default 5: 37 x 37 attitudes)")
    parser.add_argument("--rtol", type=_float, default=DEFAULT_RTOL,
                        help=f"relative tolerance of the integrator, in [1e-13, 0.1) (default {DEFAULT_RTOL:g})")
    parser.add_argument("--atol", type=_float, default=DEFAULT_ATOL,
                        help=f"absolute tolerance, in (0, 0.1) (default {DEFAULT_ATOL:g})")
    parser.add_argument("--initial-length", type=_float, default=INITIAL_LENGTH, metavar="L0",
                        help=f"initial length as a fraction of the tether length, in (0, 1) (default {INITIAL_LENGTH:g})")
    parser.add_argument("--formulation", choices=FORMULATIONS, default="cartesian",
                        help="equations integrated: rotating-frame Cartesian (fast) or the paper's Eqs. 4-6")


def _add_engine_option(parser):
    parser.add_argument("--engine", choices=ENGINES, default="cpu",
                        help="where to integrate: the CPU cores (default) or an NVIDIA GPU (needs numba-cuda)")


def _options(args, **model):
    """The :class:`~tetherlib.options.Options` of a command: its solver options (``--step-deg``, ``--rtol``, ...)
    and ``model`` (drag, gravity, tether mass).  A bad value names the library's parameter; :func:`main` turns
    that into the option (:func:`option_names`)."""
    return Options(step_deg=args.step_deg, rtol=args.rtol, atol=args.atol, initial_length=args.initial_length,
                   formulation=args.formulation, engine=args.engine, **model)


def _add_orbit_options(parser, dimensional=False):
    """--eccentricity and --true-anomaly-deg (map, sweep, predict); predict also takes the orbit by its apsides."""
    where = " (with --altitude-km: the perigee altitude)" if dimensional else ""
    parser.add_argument("--eccentricity", type=_float, metavar="E",
                        help=f"eccentricity of the centre of mass's orbit, in [0, 1) (default 0: circular){where}; "
                             "L'0, T0 and times are then in units of the mean motion")
    parser.add_argument("--true-anomaly-deg", type=_float, metavar="DEG",
                        help="true anomaly of the release on an eccentric orbit, degrees from perigee "
                             "(default 0: at perigee; 180: at apogee)")
    if dimensional:
        parser.add_argument("--perigee-km", type=_float, metavar="KM",
                            help=f"perigee altitude, km (>= {PERIGEE_ALTITUDE_MIN_M / 1e3:g}), with --apogee-km: the "
                                 "orbit by its apsides, instead of --altitude-km and --eccentricity")
        parser.add_argument("--apogee-km", type=_float, metavar="KM",
                            help="apogee altitude, km (>= the perigee's), with --perigee-km")


def _orbit_options(args):
    """The ``eccentricity`` and ``true_anomaly_deg`` of a command (none for a circular orbit, the defaults)."""
    orbit = {}
    if args.eccentricity is not None:
        orbit["eccentricity"] = args.eccentricity
    if args.true_anomaly_deg is not None:
        orbit["true_anomaly_deg"] = args.true_anomaly_deg
    return orbit


def _run_map(args):
    options = _options(args, drag=args.drag, tether_mass_ratio=args.tether_mass_ratio or 0.0, **_orbit_options(args))
    return map_report(compute_map(args.lp0, args.tension, options), args.step_deg)


def _tether_mass_kg(args, mass_kg, bodies):
    """The model of a tether of ``--tether-mass-kg`` (``{}`` for none): μ = m_t/m̄ with m̄ of the dry bodies, and
    the mass fraction of body A, the deployer (the first of ``bodies``; with only --mass-kg the two are taken equal,
    f = ½).  Checked in the units the user typed, so that the message names the option."""
    if args.tether_mass_kg is None:
        return {}
    tether_kg = check_nonnegative("--tether-mass-kg", args.tether_mass_kg)
    if not tether_kg:
        return {}
    if args.gravity == "exact":
        raise ValueError("--tether-mass-kg needs --gravity linear (the massive tether has Hill's gravity)")
    if tether_kg > TETHER_MASS_RATIO_MAX * mass_kg:
        raise ValueError(f"--tether-mass-kg must be at most {TETHER_MASS_RATIO_MAX:g} effective masses "
                         f"({TETHER_MASS_RATIO_MAX * mass_kg:.6g} kg), got {tether_kg:g}")
    model = {"tether_mass_ratio": tether_kg / mass_kg}
    if bodies is not None:
        model["mass_fraction"] = mass_fraction(*bodies)
    return model


def _body_masses(args):
    """(m_A, m_B) from --mass-a-kg/--mass-b-kg or --masses-kg, or None for --mass-kg; one way only."""
    pair = (args.mass_a_kg, args.mass_b_kg)
    if (pair[0] is None) != (pair[1] is None):
        raise ValueError("--mass-a-kg and --mass-b-kg go together")
    ways = [args.mass_kg is not None, args.masses_kg is not None, pair[0] is not None]
    if sum(ways) != 1:
        raise ValueError("give exactly one of --mass-kg (effective mass), --masses-kg, or --mass-a-kg with "
                         "--mass-b-kg (two end-body masses)")
    if pair[0] is not None or args.masses_kg is not None:
        # What is worked out of the two masses is named by them (not by --mass-kg, which was not given).
        given = "--mass-a-kg and --mass-b-kg" if pair[0] is not None else "--masses-kg"
        args.names = {"mass_kg": f"the effective mass of {given}", "mass_a_kg": given, "mass_b_kg": given,
                      "mass_fraction": f"the mass fraction m_A/(m_A + m_B) of {given}"}
    if pair[0] is not None:
        return check_positive("--mass-a-kg", pair[0]), check_positive("--mass-b-kg", pair[1])
    if args.masses_kg is not None:
        return check_positive("--masses-kg", args.masses_kg[0]), check_positive("--masses-kg", args.masses_kg[1])
    if args.gravity == "exact":
        raise ValueError("--gravity exact needs the two end-body masses (--mass-a-kg and --mass-b-kg)")
    return None


def _predict_orbit(args):
    """(perigee altitude in km, eccentricity, the altitude in km whose circular rate is the mean motion, the orbit's
    report or None) of ``predict``: --altitude-km (and --eccentricity), or --perigee-km with --apogee-km.

    A circular orbit is as it always was (its altitude checked as the paper's, >= 0); an eccentric one must keep its
    perigee above the atmosphere (:data:`tetherlib.orbit.PERIGEE_ALTITUDE_MIN_M`).
    """
    apsides = (args.perigee_km, args.apogee_km)
    if (apsides[0] is None) != (apsides[1] is None):
        raise ValueError("--perigee-km and --apogee-km go together")
    if (args.altitude_km is None) == (apsides[0] is None):
        raise ValueError("give --altitude-km (with --eccentricity for an eccentric orbit: the perigee altitude), "
                         "or --perigee-km with --apogee-km")
    if apsides[0] is not None:
        if args.eccentricity is not None:
            raise ValueError("--eccentricity goes with --altitude-km; --perigee-km and --apogee-km give it already")
        perigee_km = check_perigee(apsides[0], "--perigee-km", unit="km")
        apogee_km = check_altitude(apsides[1], "--apogee-km", unit="km")
        if apogee_km < perigee_km:
            raise ValueError(f"--apogee-km must be at least --perigee-km ({perigee_km:g}), got {apogee_km!r}")
        eccentricity = eccentricity_of(perigee_km * 1e3, apogee_km * 1e3)
    else:
        perigee_km = check_altitude(args.altitude_km, "--altitude-km", unit="km")
        eccentricity = check_number("--eccentricity", 0.0 if args.eccentricity is None else args.eccentricity,
                                    0.0, 1.0, high_open=True)
        if eccentricity == 0.0:
            return perigee_km, 0.0, perigee_km, None
        check_perigee(perigee_km, "--altitude-km (the perigee altitude)", unit="km")
    mean_km = semi_major_altitude_m(perigee_km * 1e3, eccentricity) / 1e3
    apogee_km = (2.0 * mean_km - perigee_km) if eccentricity else perigee_km
    check_altitude(mean_km, "the orbit's semi-major axis less the Earth radius", unit="km")
    return perigee_km, eccentricity, mean_km, {"eccentricity": eccentricity, "perigee_km": perigee_km,
                                               "apogee_km": apogee_km, "semi_major_altitude_km": mean_km}


def _run_predict(args):
    bodies = _body_masses(args)
    # Check in the units the user typed, so that the message names the option.
    perigee_km, eccentricity, mean_km, orbit_report = _predict_orbit(args)
    check_tether_length(perigee_km, check_positive("--length-km", args.length_km), "--length-km",
                        unit="km")
    check_nonnegative("--tension-mN", args.tension_mN)
    check_positive("--speed-mps", args.speed_mps)
    check_nonnegative("--drag-kgpm", args.drag_kgpm)
    mass = check_positive("--mass-kg", args.mass_kg) if bodies is None else effective_mass(*bodies)
    length_m = args.length_km * 1e3
    gravity = {}
    if args.gravity == "exact":
        gravity = dict(gravity="exact", length_ratio=length_ratio(mean_km * 1e3, length_m),
                       mass_fraction=mass_fraction(*bodies))
    # On an ellipse Eq. (7) takes the mean motion n for Omega: the rate of a circular orbit of radius a.
    lp0, tension = to_nondimensional(mean_km * 1e3, length_m, args.tension_mN * 1e-3, mass, args.speed_mps)
    tether = _tether_mass_kg(args, mass, bodies)
    orbit = {}
    if eccentricity:
        orbit = {"eccentricity": eccentricity, "true_anomaly_deg": args.true_anomaly_deg or 0.0}
    elif args.true_anomaly_deg is not None:
        orbit = {"true_anomaly_deg": args.true_anomaly_deg}  # the library says why it does not apply
    options = _options(args, drag=to_nondimensional_drag(args.drag_kgpm, length_m, mass), **gravity, **tether,
                       **orbit)
    where = "--altitude-km" if args.altitude_km is not None else "--perigee-km and --apogee-km"
    options.check_kernel_range(lp0, tension, names={
        "lp0": f"L'0 from --speed-mps, --length-km and {where}",
        "tension": f"T0 from --tension-mN, the mass, --length-km and {where}",
        "drag": "k from --drag-kgpm, --length-km and the mass"})
    result = compute_map(lp0, tension, options)
    report = map_report(result, args.step_deg)
    report["gravity"] = {"model": args.gravity, **{k: v for k, v in gravity.items() if k != "gravity"}}
    minutes = 2 * math.pi / orbital_rate(mean_km * 1e3) / 60.0  # the orbital period
    report["duration_min"] = {key: value * minutes for key, value in report["duration_orbits"].items()}
    report["inputs"] = {"altitude_km": args.altitude_km, "length_km": args.length_km,
                        "tension_mN": args.tension_mN, "effective_mass_kg": mass,
                        "speed_mps": args.speed_mps, "drag_kgpm": args.drag_kgpm}
    if orbit_report is not None:
        report.setdefault("orbit", {}).update(orbit_report)
        if args.altitude_km is None:
            del report["inputs"]["altitude_km"]
            report["inputs"].update(perigee_km=args.perigee_km, apogee_km=args.apogee_km)
    if tether:
        report["tether_mass_ratio"] = tether["tether_mass_ratio"]
        report["inputs"]["tether_mass_kg"] = args.tether_mass_kg
    if bodies is not None:
        report["inputs"].update(mass_a_kg=bodies[0], mass_b_kg=bodies[1])
    return report


def _run_sweep(args):
    from .sweeps import compute_sweep

    check_output_path("--out", args.out)  # before the work, not after it
    options = _options(args, drag=args.drag, tether_mass_ratio=args.tether_mass_ratio or 0.0, **_orbit_options(args))
    result = compute_sweep(args.lp0, args.tension, options, progress=not args.quiet, cache=not args.no_cache,
                           **_sweep_distribution(args))
    result.to_npz(args.out)
    finite = result.average_deployment[np.isfinite(result.average_deployment)]
    return {"out": args.out, "lp0_count": int(result.lp0.size), "tension_count": int(result.tension.size),
            "failed": int(result.failed_count.sum()),
            "average_deployment_range": [float(finite.min()), float(finite.max())] if finite.size else
            [math.nan, math.nan],
            "chunks_computed": result.chunks_computed, "chunks_reused": result.chunks_reused}


def _sweep_distribution(args):
    """Where and in what chunks a sweep runs (``--scheduler``, ``--chunk-pairs``)."""
    return {"scheduler": args.scheduler, "chunk_pairs": args.chunk_pairs,
            "scheduler_timeout": args.scheduler_timeout}


def _add_distribution_options(parser):
    parser.add_argument("--scheduler", metavar="WHERE",
                        help="run the chunks on Dask: local:N (N worker processes here) or a scheduler address "
                             "tcp://host:port (default: in this process)")
    parser.add_argument("--scheduler-timeout", type=_number, default=3.0, metavar="S",
                        help="seconds to wait for a scheduler address to answer, in (0, 3600] (default 3)")
    parser.add_argument("--chunk-pairs", type=int, metavar="N",
                        help="(L'0, T0) pairs per chunk, the unit of work and of the cache "
                             "(default: about 60000 trajectories a chunk)")


def _interval(text):
    """``low:high`` or one number (a fixed value) → (low, high)."""
    parts = text.split(":")
    if len(parts) == 1:
        value = _number(parts[0])
        return value, value
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected low:high or one number, got {text!r}")
    return _number(parts[0]), _number(parts[1])


def _run_design(args):
    from .design import design

    ways = [args.mass_kg is not None, args.total_mass_kg is not None or args.min_body_mass_kg is not None,
            args.body_masses_kg is not None]
    if sum(ways) != 1:
        raise ValueError("give exactly one of --mass-kg, --total-mass-kg with --min-body-mass-kg, "
                         "or --body-masses-kg")
    if (args.total_mass_kg is None) != (args.min_body_mass_kg is None):
        raise ValueError("--total-mass-kg and --min-body-mass-kg go together")
    # Check in the units the user typed, so that the message names the option.
    altitude_km = check_altitude(args.altitude_km, "--altitude-km", unit="km")
    length_km = check_tether_length(altitude_km, check_positive("--length-km", args.length_km), "--length-km",
                                    unit="km")
    tension_mN = check_range("--tension-mN", args.tension_mN)
    speed_mps = check_range("--speed-mps", args.speed_mps, low_open=True)
    masses = {}
    if args.mass_kg is not None:
        masses["mass_range_kg"] = check_range("--mass-kg", args.mass_kg, low_open=True)
    elif args.body_masses_kg is not None:
        masses["body_mass_ranges_kg"] = tuple(check_range("--body-masses-kg", r, low_open=True)
                                              for r in args.body_masses_kg)
    else:
        masses["total_mass_kg"] = check_positive("--total-mass-kg", args.total_mass_kg)
        masses["min_body_mass_kg"] = check_number("--min-body-mass-kg", args.min_body_mass_kg, 0.0,
                                                  masses["total_mass_kg"] / 2, low_open=True)
    report = design(altitude_km * 1e3, length_km * 1e3, (tension_mN[0] * 1e-3, tension_mN[1] * 1e-3), speed_mps,
                    margin=args.margin, step_deg=args.step_deg, rtol=args.rtol, atol=args.atol,
                    initial_length=args.initial_length, formulation=args.formulation, **masses)
    return report.to_dict()


def build_parser():
    parser = _Parser(prog="tetherlib", description=DESCRIPTION, epilog=EPILOG,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"tetherlib {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="{map,predict,sweep,design}",
                                     parser_class=_Parser)

    map_parser = commands.add_parser(
        "map", help="AD and PFD for one nondimensional pair (L'0, T0)",
        description="Deploy from every initial attitude of the grid for one nondimensional pair.")
    map_parser.add_argument("--lp0", type=_float, required=True,
                            help="nondimensional separation speed L'0 (> 0); the paper studies 0.2 to 22")
    map_parser.add_argument("--tension", type=_float, required=True,
                            help="nondimensional tension T0 (>= 0); the paper studies 0.1 to 220")
    map_parser.add_argument("--drag", type=_float, default=0.0,
                            help="nondimensional quadratic friction k in T = T0 + k L'^2 (>= 0, default 0)")
    map_parser.add_argument("--tether-mass-ratio", type=_float, metavar="MU",
                            help="tether mass / effective mass of the dry bodies (>= 0, default 0: massless); "
                                 "a straight tether paid out of one body, equal bodies")
    _add_orbit_options(map_parser)
    _add_solver_options(map_parser)
    _add_engine_option(map_parser)
    map_parser.add_argument("--json", action="store_true", help="print one JSON object")
    map_parser.set_defaults(run=_run_map)

    predict = commands.add_parser(
        "predict", help="AD and PFD of a dimensional mission and design",
        description="Convert a mission (altitude, tether length) and design (tension, mass, speed) "
                    "to (L'0, T0) with Eq. 7 and deploy from every initial attitude.")
    predict.add_argument("--altitude-km", type=_float,
                         help="circular orbit altitude, km (>= 0; paper: 300 to 1200); with --eccentricity the "
                              "perigee altitude")
    predict.add_argument("--length-km", type=_float, required=True,
                         help="total tether length, km (> 0; paper: 0.1 to 10)")
    predict.add_argument("--tension-mN", type=_float, required=True,
                         help="tether tension = deployer friction, mN (>= 0; paper: 50 to 200)")
    predict.add_argument("--mass-kg", type=_float,
                         help="effective mass m_A m_B / (m_A + m_B), kg (> 0; paper: 10 to 17.5)")
    predict.add_argument("--masses-kg", type=_float, nargs=2, metavar=("M_A", "M_B"),
                         help="the two end-body masses, kg (each > 0), instead of --mass-kg")
    predict.add_argument("--mass-a-kg", type=_float, metavar="M_A",
                         help="mass of end body A, the end the attitude vector points to (the upper one), kg (> 0)")
    predict.add_argument("--mass-b-kg", type=_float, metavar="M_B", help="mass of end body B, kg (> 0)")
    predict.add_argument("--speed-mps", type=_float, required=True,
                         help="initial separation speed, m/s (> 0; paper: 3 to 6)")
    predict.add_argument("--gravity", choices=GRAVITY, default="linear",
                         help="linear: the paper's Hill gravity (default); exact: inverse-square gravity on each "
                              "end body (needs --mass-a-kg and --mass-b-kg; tether length < half the orbit radius)")
    predict.add_argument("--drag-kgpm", type=_float, default=0.0,
                         help="quadratic deployer friction k in T = T0 + k v^2, kg/m (>= 0, default 0)")
    predict.add_argument("--tether-mass-kg", type=_float, metavar="KG",
                         help="mass of the whole tether, kg (>= 0, default 0: massless), paid out of body A "
                              "(--mass-a-kg; with --mass-kg only the bodies are taken equal); linear gravity")
    _add_orbit_options(predict, dimensional=True)
    _add_solver_options(predict)
    _add_engine_option(predict)
    predict.add_argument("--json", action="store_true", help="print one JSON object")
    predict.set_defaults(run=_run_predict)

    sweep_parser = commands.add_parser(
        "sweep", help="AD and PFD over a grid of (L'0, T0), written to an .npz file",
        description="AD and PFD for every pair of an L'0 x T0 grid (rows T0, columns L'0). "
                    "Values: start:stop:count[:log|lin] or a comma list.")
    sweep_parser.add_argument("--lp0", type=parse_values, required=True, metavar="VALUES",
                              help="L'0 values, e.g. 0.2:22:101:log")
    sweep_parser.add_argument("--tension", type=parse_values, required=True, metavar="VALUES",
                              help="T0 values, e.g. 0.1:220:101:log")
    sweep_parser.add_argument("--drag", type=_float, default=0.0,
                              help="nondimensional quadratic friction k (>= 0, default 0)")
    sweep_parser.add_argument("--tether-mass-ratio", type=_float, metavar="MU",
                              help="tether mass / effective mass of the dry bodies (>= 0, default 0: massless)")
    sweep_parser.add_argument("--out", required=True, help="output file (.npz), written atomically")
    sweep_parser.add_argument("--no-cache", action="store_true", help="neither read nor write the result cache")
    sweep_parser.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_distribution_options(sweep_parser)
    _add_orbit_options(sweep_parser)
    _add_solver_options(sweep_parser)
    _add_engine_option(sweep_parser)
    sweep_parser.add_argument("--json", action="store_true", help="print a JSON summary")
    sweep_parser.set_defaults(run=_run_sweep)

    design_parser = commands.add_parser(
        "design", help="designs that deploy fully within given ranges, and their margins",
        description="Find, for a mission (altitude, tether length) and the ranges of deployer friction, "
                    "effective mass and separation speed a designer can build, whether every initial "
                    "attitude can deploy fully (rule: L'0 >= sqrt(1 + 2 T0)), the design with the largest "
                    "margin and the highest friction that keeps a required margin; each reported design "
                    "is checked with a deployment map. Ranges: low:high, or one number for a fixed value. "
                    "Margin e: the design still deploys fully with a speed (1 - e) times and a friction "
                    "(1 + e) times its design value.")
    design_parser.add_argument("--altitude-km", type=_float, required=True,
                               help="circular orbit altitude, km (>= 0; paper: 300 to 1200)")
    design_parser.add_argument("--length-km", type=_float, required=True,
                               help="total tether length, km (> 0; paper: 0.1 to 10)")
    design_parser.add_argument("--tension-mN", type=_interval, required=True, metavar="LOW:HIGH",
                               help="deployer friction range, mN (>= 0; paper: 50:200)")
    design_parser.add_argument("--speed-mps", type=_interval, required=True, metavar="LOW:HIGH",
                               help="separation speed range, m/s (> 0; paper: 3:6)")
    design_parser.add_argument("--mass-kg", type=_interval, metavar="LOW:HIGH",
                               help="effective mass m_A m_B / (m_A + m_B) range, kg (> 0; paper: 10:17.5)")
    design_parser.add_argument("--total-mass-kg", type=_float, metavar="M",
                               help="total end-body mass, kg (> 0; paper: 70), with --min-body-mass-kg")
    design_parser.add_argument("--min-body-mass-kg", type=_float, metavar="M",
                               help="smallest mass of either end body, kg (in (0, M/2]; paper: 12)")
    design_parser.add_argument("--body-masses-kg", type=_interval, nargs=2, metavar=("A_LOW:HIGH", "B_LOW:HIGH"),
                               help="independent ranges of the two end-body masses, kg (each > 0)")
    design_parser.add_argument("--margin", type=_float, default=0.0,
                               help="required margin e, in [0, 1) (default 0: just full deployment)")
    _add_solver_options(design_parser)
    design_parser.add_argument("--json", action="store_true", help="print one JSON object")
    design_parser.set_defaults(run=_run_design)
    return parser


OPTION_NAMES = {
    "map": {"lp0": "--lp0", "tension": "--tension", "drag": "--drag", "tether_mass_ratio": "--tether-mass-ratio",
            "eccentricity": "--eccentricity", "true_anomaly_deg": "--true-anomaly-deg"},
    "sweep": {"lp0_values x tension_values": "--lp0 x --tension", "lp0_values": "--lp0",
              "tension_values": "--tension", "drag": "--drag", "chunk_pairs": "--chunk-pairs",
              "scheduler_timeout": "--scheduler-timeout", "scheduler": "--scheduler",
              "tether_mass_ratio": "--tether-mass-ratio", "eccentricity": "--eccentricity",
              "true_anomaly_deg": "--true-anomaly-deg"},
    "predict": {"speed_mps": "--speed-mps", "mass_kg": "--mass-kg", "length_m": "--length-km",
                "tension_N": "--tension-mN", "drag_kgpm": "--drag-kgpm", "true_anomaly_deg": "--true-anomaly-deg",
                "tether_mass_ratio": "--tether-mass-kg"},
    "design": {"speed_range_mps": "--speed-mps", "tension_range_N": "--tension-mN", "altitude_m": "--altitude-km",
               "length_m": "--length-km", "margin": "--margin"},
    "solver": {"step_deg": "--step-deg", "rtol": "--rtol", "atol": "--atol", "initial_length": "--initial-length",
               "formulation": "--formulation", "engine": "--engine"},
}
"""Library parameter names → the CLI options they come from, per command (so that error messages name the option the user typed)."""


def option_names(command, message, names=None):
    """``message`` with the library's parameter names replaced by the options of ``command`` (and by ``names``, the
    options of this very call: an effective mass from the two body masses, say)."""
    names = {**OPTION_NAMES["solver"], **OPTION_NAMES.get(command, {}), **(names or {})}
    for name in sorted(names, key=len, reverse=True):
        message = re.sub(rf"(?<![\w'-]){re.escape(name)}(?![\w])", names[name], message)
    return message


_NEGATIVE = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)


def _join_negative_values(parser, argv):
    """``--lp0 -1:2:3`` → ``--lp0=-1:2:3``: argparse takes a value starting with ``-`` for an option unless it is a
    plain negative number; a range or list is a value too (and the library then says what is wrong with it)."""
    takes_value = set()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                takes_value |= {option for a in sub._actions if a.option_strings and a.nargs is None
                                for option in a.option_strings}
    joined, i = [], 0
    while i < len(argv):
        if argv[i] in takes_value and i + 1 < len(argv) and _NEGATIVE.match(argv[i + 1]):
            joined.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            joined.append(argv[i])
            i += 1
    return joined


def main(argv=None):
    parser = build_parser()
    argv = _join_negative_values(parser, list(sys.argv[1:] if argv is None else argv))
    args = parser.parse_args(argv)
    prefix = f"tetherlib {args.command}"
    # Everything said on stderr goes through write_stderr: with stderr closed (`2>&-`) or full it is dropped,
    # and the result is still written (print(file=None) would put it into stdout, a failed write would stop here).
    if _environment.PROBLEM is not None:
        write_stderr(f"{prefix}: error: {_environment.PROBLEM}\n")
        return 2
    if sys.stdout is None:  # `tetherlib ... >&-`: say so before any work, as cat and ls do
        write_stderr(f"{prefix}: error: cannot write the output: standard output is closed\n")
        return 1
    with warnings.catch_warnings(), _announce_compiling():
        warnings.showwarning = _one_line_warning(args.command)
        try:
            report = args.run(args)
        except (ValueError, ImportError, ConnectionError) as error:
            message = " ".join(str(error).split())
            write_stderr(f"{prefix}: error: {option_names(args.command, message, getattr(args, 'names', None))}\n")
            return 2
        except KeyboardInterrupt:
            resume = ("; the chunks finished so far are in the cache: the same command resumes"
                      if args.command == "sweep" and not args.no_cache else "")
            write_stderr(f"\n{prefix}: interrupted{resume}\n")
            return 130
        except OSError as error:  # the environment, after the checks: a full disk, a vanished folder
            write_stderr(f"{prefix}: error: {error.strerror or error}"
                         + (f": {error.filename}" if error.filename else "") + "\n")
            return 1
    try:
        _print_output(args, report)
        sys.stdout.flush()
    except BrokenPipeError:
        # The reader went away (`tetherlib map ... | head -c 10`): stop quietly with the status of a
        # tool ended by SIGPIPE, and point stdout at /dev/null so that the exit flush cannot fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + 13
    except OSError as error:  # `> /dev/full`: one line, exit 1, as coreutils do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        write_stderr(f"{prefix}: error: cannot write the output: {error.strerror or error}\n")
        return 1
    return 0


def _print_output(args, report):
    if args.json:  # ASCII whatever the names in it (json.dumps escapes the rest)
        reasons = undefined_reasons(report if "attitudes" in report else {"failed": 0, "attitudes": 0})
        print(json.dumps(strict_json(report, reasons), allow_nan=False))
    elif args.command == "design":
        _print_text(format_design(report))
    elif args.command == "sweep":
        _print_text(format_sweep(report))
    else:
        _print_text(format_map(report))


def _escape(error):
    """Codec error handler ``tetherlib.escape``: a character the output's encoding lacks as ``\\xe9`` (``\\u…``
    beyond Latin-1), and a byte of a file name that was no text (a surrogate escape, PEP 383) as the byte,
    ``\\xff``: the name as ``ls -b`` shows it."""
    text = error.object[error.start:error.end]
    return "".join(f"\\x{ord(c) - 0xDC00:02x}" if 0xDC80 <= ord(c) <= 0xDCFF
                   else c.encode("ascii", "backslashreplace").decode("ascii") for c in text), error.end


codecs.register_error("tetherlib.escape", _escape)


def _print_text(text):
    """Print ``text`` on stdout; a character its encoding cannot write (an ``--out`` named ``é.npz`` with
    ``PYTHONIOENCODING=ascii``) is escaped (:func:`_escape`) rather than lost to a ``UnicodeEncodeError`` after
    the work was done and written."""
    try:
        print(text)
    except UnicodeEncodeError:  # raised before anything is written: the whole text is encoded at once
        encoding = sys.stdout.encoding or "ascii"
        print(text.encode(encoding, "tetherlib.escape").decode(encoding))


def _one_line_warning(command):
    """A ``warnings.showwarning`` that prints ``tetherlib COMMAND: warning: ...`` on one line of stderr; dropped
    when stderr cannot be written (closed or full), as Python's own ``showwarning`` drops it."""
    def show(message, category, filename, lineno, file=None, line=None):
        text = " ".join(str(message).split())
        if file is None:
            write_stderr(f"tetherlib {command}: warning: {text}\n")
            return
        try:
            file.write(f"tetherlib {command}: warning: {text}\n")
        except (OSError, ValueError):
            pass
    return show


COMPILING = "compiling kernels (first run only)"
"""Said on stderr when numba finds no compiled kernel in its on-disk cache."""


def _announce_compiling():
    """A context in which :data:`COMPILING` is said once on stderr if numba compiles a kernel (a cold cache)."""
    return compiles_announced(lambda: write_stderr(COMPILING + "\n"))


if __name__ == "__main__":
    sys.exit(main())
