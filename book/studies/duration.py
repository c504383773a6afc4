"""How long a deployment takes and what attitude motion it leaves, for the paper's missions.

The map kernel integrates every initial position (IP) to its terminal event (the stop
L̃′ = 0 or full length L̃ = 1) and returns the time of that event, t̃ = tΩ, and the
attitude there (:attr:`tetherlib.DeploymentMap.duration`, ``end_pitch_deg``, ...).  This
module turns them into mission units (orbits, minutes) and picks example runs whose
time histories the book shows.  Everything here returns data; the figures are drawn in
the chapter (``book/12_duration.ipynb``).
"""

import math
from dataclasses import dataclass

import numpy as np

from tetherlib.core.stepper import FULL, STOPPED
from tetherlib.maps import DEFAULT_ATOL, DEFAULT_RTOL, DeploymentMap, deployment_map
from tetherlib.parameters import orbital_rate
from tetherlib.trajectory import Trajectory, trajectory
from .paper import TABLE_1, Configuration


def orbits(duration):
    """Nondimensional time t̃ = tΩ → orbits (t̃ / 2π): one orbit is t̃ = 2π."""
    return np.asarray(duration, dtype=float) / (2.0 * math.pi)


def minutes(duration, altitude_m):
    """Nondimensional time t̃ = tΩ → minutes at the circular orbit of altitude ``altitude_m`` (t = t̃/Ω)."""
    return np.asarray(duration, dtype=float) / orbital_rate(altitude_m) / 60.0


def orbital_period_min(altitude_m):
    """Period 2π/Ω of the circular orbit at ``altitude_m``, minutes."""
    return 2.0 * math.pi / orbital_rate(altitude_m) / 60.0


def distinct_missions(configurations=TABLE_1):
    """The configurations of Table 1 without its repeated row (Fig. 10 = Fig. 7), in the paper's order."""
    seen, distinct = set(), []
    for configuration in configurations:
        key = tuple(np.round(configuration.nondimensional, 12))
        if key not in seen:
            seen.add(key)
            distinct.append(configuration)
    return distinct


@dataclass(frozen=True)
class MissionEnd:
    """One mission's deployment map with its durations in mission units.

    Attributes
    ----------
    configuration : Configuration
        The Table 1 row.
    map : DeploymentMap
        Final length, outcome, duration t̃ and end attitude per IP.
    period_min : float
        Orbital period at the mission's altitude, minutes.
    duration_orbits, duration_min : ndarray
        Time to the terminal event per IP, in orbits and in minutes.
    """

    configuration: Configuration
    map: DeploymentMap
    period_min: float
    duration_orbits: np.ndarray
    duration_min: np.ndarray

    def _of(self, values, outcome):
        chosen = values[self.map.outcome == outcome]
        return chosen if chosen.size else np.array([np.nan])

    def minutes_range(self, outcome):
        """(shortest, median, longest) duration in minutes of the IPs with this outcome (NaN if none)."""
        chosen = self._of(self.duration_min, outcome)
        return float(np.min(chosen)), float(np.median(chosen)), float(np.max(chosen))

    @property
    def stopped_minutes(self):
        return self.minutes_range(STOPPED)

    @property
    def full_minutes(self):
        return self.minutes_range(FULL)

    def largest_rate(self, outcome):
        """Largest |θ′| and |φ′| at the end (rad per unit t̃, i.e. per orbital radian) over IPs with this outcome."""
        pitch = self._of(np.abs(self.map.end_pitch_rate), outcome)
        roll = self._of(np.abs(self.map.end_roll_rate), outcome)
        return float(np.nanmax(pitch)) if np.any(np.isfinite(pitch)) else math.nan, float(np.nanmax(roll))


def mission_end(configuration, step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL):
    """Deployment map of one configuration with its durations in orbits and minutes."""
    result = deployment_map(*configuration.nondimensional, step_deg, rtol, atol)
    return MissionEnd(configuration=configuration, map=result,
                      period_min=orbital_period_min(configuration.altitude_m),
                      duration_orbits=orbits(result.duration),
                      duration_min=minutes(result.duration, configuration.altitude_m))


def mission_ends(configurations=None, step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL):
    """:func:`mission_end` for each configuration (default: the distinct rows of Table 1)."""
    configurations = distinct_missions() if configurations is None else configurations
    return [mission_end(c, step_deg, rtol, atol) for c in configurations]


@dataclass(frozen=True)
class ExampleRun:
    """A single deployment shown as a time history: its IP, its outcome and the history itself."""

    pitch_deg: float
    roll_deg: float
    history: Trajectory
    minutes: np.ndarray
    """The history's time axis in minutes."""


def example_runs(mission, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, max_step=0.02):
    """A fully deployed and a stopped run of one mission, where its map has them.

    The full run starts from the fully deploying IP nearest to the local vertical
    (θ₀, φ₀) = (0°, 0°); the stopped run from the stopped IP nearest to it, at the same
    θ₀ where that row has one (so the two differ in roll only).  Without full IPs the
    stopped run starts from the stopped IP nearest to (0°, 0°).  Ties go to positive angles.
    Returns ``{"stopped": ExampleRun | None, "full": ExampleRun | None}``.
    """
    result = mission.map
    pitch, roll = np.meshgrid(result.pitch_deg, result.roll_deg, indexing="ij")

    def nearest(chosen, pitch_deg, roll_deg, row_weight):
        distance = np.where(chosen, row_weight * np.abs(pitch - pitch_deg) + np.abs(roll - roll_deg)
                            - 1e-6 * (pitch + 1e-3 * roll), np.inf)
        if not np.isfinite(distance).any():
            return None
        i, j = np.unravel_index(np.argmin(distance), distance.shape)
        return float(result.pitch_deg[i]), float(result.roll_deg[j])

    full_ip = nearest(result.outcome == FULL, 0.0, 0.0, 1.0)
    if full_ip is None:
        stopped_ip = nearest(result.outcome == STOPPED, 0.0, 0.0, 1.0)
    else:
        stopped_ip = nearest(result.outcome == STOPPED, *full_ip, 1e3)
    runs = {}
    for kind, ip in (("stopped", stopped_ip), ("full", full_ip)):
        if ip is None:
            runs[kind] = None
            continue
        history = trajectory(result.lp0, result.tension, *ip, rtol, atol, max_step=max_step)
        runs[kind] = ExampleRun(pitch_deg=ip[0], roll_deg=ip[1], history=history,
                                minutes=minutes(history.time, mission.configuration.altitude_m))
    return runs


def in_plane_libration_deg(pitch_deg, pitch_rate):
    """Amplitude of the in-plane libration if the tether were held at fixed length from this state, degrees.

    At fixed length in the orbital plane (φ = 0, L̃′ = 0) Eq. (5) reduces to
    θ'' = −3 sin θ cos θ, whose first integral θ′²/2 + (3/2) sin²θ is conserved, so the
    largest pitch reached is θ_max = arcsin √(sin²θ + θ′²/3).  NaN where that exceeds 1:
    the tether goes over the top and tumbles.
    """
    pitch = np.radians(np.asarray(pitch_deg, dtype=float))
    level = np.sin(pitch) ** 2 + np.asarray(pitch_rate, dtype=float) ** 2 / 3.0
    with np.errstate(invalid="ignore"):
        return np.where(level <= 1.0, np.degrees(np.arcsin(np.sqrt(np.minimum(level, 1.0)))), np.nan)
