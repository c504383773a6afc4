"""The symmetries of a deployment map over the IPs (Section IV, last paragraph; Section VII).

:func:`roll_mirror_defect`, :func:`pitch_fold_defect` and :func:`pitch_asymmetry` measure the
φ₀-symmetry, the θ₀ = ±90° "folding" and the θ₀-asymmetry of a map; :func:`pitch_swing`
follows the pitch during a deployment.
"""

import math
from dataclasses import dataclass

import numpy as np

from tetherlib._validation import check_array
from tetherlib.core.stepper import FULL
from tetherlib.maps import DEFAULT_ATOL, DEFAULT_RTOL
from tetherlib.trajectory import trajectory


def roll_mirror_defect(result):
    """max |L̃(θ₀, φ₀) − L̃(θ₀, −φ₀)| over a map: 0 for the φ₀-symmetry the paper observes.

    Use a map computed with ``use_symmetry=False``, otherwise the library has
    filled one half from the other and the result is 0 by construction.
    """
    return float(np.max(np.abs(result.final_length - result.final_length[:, ::-1])))


def pitch_fold_defect(result):
    """max |L̃(−90°, φ₀) − L̃(+90°, φ₀)|: the "fold" of Section IV.C.

    Eqs. (1)–(3) depend on θ only through cos²θ and cos θ sin θ, which have
    period π, so θ₀ = −90° and θ₀ = +90° start the same motion (θ(t) shifted
    by π): the top and bottom rows of a map agree to rounding.  Needs a map
    with ``use_symmetry=False`` and both rows in its grid.
    """
    pitch = np.asarray(result.pitch_deg)
    if pitch[0] != -90.0 or pitch[-1] != 90.0:
        raise ValueError("the map's pitch axis must run from -90 to 90 degrees")
    return float(np.max(np.abs(result.final_length[0] - result.final_length[-1])))


@dataclass(frozen=True)
class PitchAsymmetry:
    """How a map differs between positive and negative initial pitch θ₀.

    Attributes
    ----------
    positive_mean, negative_mean : float
        Mean final length L̃ over IPs with θ₀ > 0 and θ₀ < 0 (fraction of L_f).
    positive_full, negative_full : int
        Number of fully deploying IPs with θ₀ > 0 and θ₀ < 0.
    pitch_deg : ndarray
        θ₀ axis of the profiles.
    row_mean : ndarray
        Mean of L̃ over φ₀ for each θ₀ (the map's row means).
    in_plane : ndarray
        L̃ along φ₀ = 0 for each θ₀.
    row_mean_peak_deg : float
        θ₀ where ``row_mean`` is largest (the first if several tie); NaN if every row is full.
    in_plane_peak_deg : float
        θ₀ where ``in_plane`` is largest; NaN if it reaches full length somewhere (then the
        maximum is a plateau, not a point).
    """

    positive_mean: float
    negative_mean: float
    positive_full: int
    negative_full: int
    pitch_deg: np.ndarray
    row_mean: np.ndarray
    in_plane: np.ndarray
    row_mean_peak_deg: float
    in_plane_peak_deg: float


def _peak(axis, values, saturated):
    """θ₀ where ``values`` is largest (first of ties), NaN if ``saturated``."""
    return math.nan if saturated else float(axis[np.argmax(values)])


def pitch_asymmetry(result):
    """Measure the θ₀-asymmetry of a map (Section IV: deployment favours θ₀ > 0; Section VII).

    Parameters
    ----------
    result : DeploymentMap
        Its φ₀ axis must contain 0.

    Returns
    -------
    PitchAsymmetry
    """
    pitch = np.asarray(result.pitch_deg)
    roll = np.asarray(result.roll_deg)
    if not np.any(roll == 0.0):
        raise ValueError("the map's roll axis must contain 0")
    final = result.final_length
    full = result.outcome == FULL
    row_mean = final.mean(axis=1)
    column = np.flatnonzero(roll == 0.0)[0]
    in_plane = final[:, column]
    return PitchAsymmetry(
        positive_mean=float(final[pitch > 0].mean()), negative_mean=float(final[pitch < 0].mean()),
        positive_full=int(np.count_nonzero(full[pitch > 0])), negative_full=int(np.count_nonzero(full[pitch < 0])),
        pitch_deg=pitch, row_mean=row_mean, in_plane=in_plane,
        row_mean_peak_deg=_peak(pitch, row_mean, bool(np.all(full))),
        in_plane_peak_deg=_peak(pitch, in_plane, bool(np.any(full[:, column]))))


def pitch_swing(lp0, tension, pitch_values_deg, roll_deg=0.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL):
    """Pitch θ at the end of the run and final length for several initial pitches θ₀.

    While the tether spools out it nearly conserves its angular momentum,
    L²(θ′ + 1) ≈ const, so it lags behind the rotating frame: θ decreases during
    the run.  From θ₀ > 0 it swings towards the local vertical (θ = 0), from
    θ₀ < 0 away from it, which is the mechanism behind the θ₀-asymmetry.

    Returns
    -------
    final_pitch_deg, final_length : ndarray
        θ at the terminal event (degrees, unwrapped) and L̃ there, per θ₀.
    """
    pitch_values_deg = check_array("pitch_values_deg", pitch_values_deg, -90.0, 90.0)
    final_pitch, final_length = [], []
    for pitch in pitch_values_deg:
        run = trajectory(lp0, tension, float(pitch), roll_deg, rtol, atol)
        final_pitch.append(math.degrees(run.pitch[-1]))
        final_length.append(run.final_length)
    return np.array(final_pitch), np.array(final_length)
