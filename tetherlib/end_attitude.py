"""The attitude at the end of a deployment: pitch θ, roll φ and their rates from Cartesian end states.

θ and φ are the angles of Eqs. (4)–(6): the tether direction r/|r| = (cos φ cos θ, cos φ sin θ, sin φ) in the
rotating orbital frame; their rates are the libration that the deployment leaves.  On the pole (the tether
along the orbit normal) θ is undefined: it is NaN there, and its rate too.
"""

import numpy as np


def _attitude(x, y, z, vx, vy, vz):
    """(θ°, φ°, θ′, φ′, on the pole) of rotating-frame Cartesian states given as component arrays."""
    in_plane_sq = x * x + y * y
    in_plane = np.sqrt(in_plane_sq)
    length_sq = in_plane_sq + z * z
    pole = in_plane <= 1e-9 * np.sqrt(length_sq)
    with np.errstate(divide="ignore", invalid="ignore"):
        pitch_rate = (x * vy - y * vx) / in_plane_sq
        roll_rate = (vz * in_plane_sq - z * (x * vx + y * vy)) / (length_sq * in_plane)
        pitch = np.degrees(np.arctan2(y, x))
    pitch_rate[pole] = np.nan
    roll_rate[pole] = 0.0
    pitch[pole] = np.nan
    return pitch, np.degrees(np.arctan2(z, in_plane)), pitch_rate, roll_rate, pole


def _components(end_state):
    """The six components of Cartesian states ``(..., 6)``, each a contiguous float array."""
    return np.array(np.moveaxis(np.asarray(end_state), -1, 0), dtype=float)


def end_attitude(end_state, mirrored=False, folded=False):
    """Pitch θ, roll φ (degrees) and their rates (per unit t̃) at the event, from Cartesian end states.

    ``mirrored`` marks IPs filled from the φ₀ → −φ₀ mirror image (z, z′ change sign);
    ``folded`` marks IPs θ₀ = −90° filled from θ₀ = +90°: the tether points the other way
    (x, y, x′, y′ change sign; θ moves by 180°).  θ is in (−180°, 180°], φ in [−90°, 90°].
    """
    x, y, z, vx, vy, vz = _components(end_state)
    z = np.where(mirrored, -z, z)
    vz = np.where(mirrored, -vz, vz)
    sign = np.where(folded, -1.0, 1.0)
    return _attitude(sign * x, sign * y, z, sign * vx, sign * vy, vz)[:4]


def grid_end_attitude(end_state, reduced, angles):
    """:func:`end_attitude` over the grid ``angles × angles`` from the end states of ``reduced``'s trajectories.

    Worked out once per trajectory and spread over the grid by the symmetries, with the same bits as
    :func:`end_attitude` on the grid's end states: the mirror φ₀ → −φ₀ negates φ and φ′ (exactly:
    z, z′ change sign, arctan2 is odd in its first argument, and a difference of two negated products
    is the negated difference), except a φ′ of 0, which keeps its sign as it does there; the fold
    θ₀ = −90° ≡ +90° leaves θ′, φ and φ′ as they are (products of two negated factors) and moves θ
    by 180°, computed anew on that row.
    """
    source = reduced.source
    x, y, z, vx, vy, vz = _components(end_state)
    pitch, roll, pitch_rate, roll_rate, pole = _attitude(x, y, z, vx, vy, vz)
    pitch, roll, pitch_rate, roll_rate = pitch[source], roll[source], pitch_rate[source], roll_rate[source]
    mirrored = reduced.task_roll_deg[source] != angles[None, :]
    if mirrored.any():
        np.negative(roll, out=roll, where=mirrored)
        np.negative(roll_rate, out=roll_rate, where=mirrored & (roll_rate != 0.0))
    folded = reduced.task_pitch_deg[source] != angles[:, None]
    if folded.any():
        task = source[folded]
        pitch[folded] = np.where(pole[task], np.nan, np.degrees(np.arctan2(-y[task], -x[task])))
    return pitch, roll, pitch_rate, roll_rate
