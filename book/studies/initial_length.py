"""How AD and PFD depend on the initial length L(0) (chapter 07).

Section III approximates L(0) ≈ 1e-5 without a unit; :func:`initial_length_study` reruns
configurations with L̃(0) from 1e-5 m of L_f (≈ 3.5e-9) up to 1e-2 of L_f (:func:`initial_length_values`).
"""

from dataclasses import dataclass

import numpy as np

from tetherlib._validation import check_array, check_tolerances
from tetherlib.maps import deployment_map
from tetherlib.options import DEFAULT_ATOL, DEFAULT_RTOL, FORMULATIONS
from .paper import SECTION_IV_LENGTH_M
from .settings import check_configurations
from .stored import cached_study

PAPER_INITIAL_LENGTH_M = 1e-5
"""Section III's L(0) ≈ 1e-5 read as metres (the paper gives no unit)."""


def initial_length_values():
    """L̃(0) values studied: 1e-5 m of L_f = 2.85 km (≈ 3.5e-9), then 1e-7, 1e-6, …, 1e-2 of L_f."""
    return np.concatenate([[PAPER_INITIAL_LENGTH_M / SECTION_IV_LENGTH_M], np.logspace(-7, -2, 6)])


@dataclass(frozen=True)
class InitialLengthStudy:
    """AD and PFD against L̃(0) (:func:`initial_length_study`); arrays ``[configuration, initial length]``.

    Attributes
    ----------
    lp0, tension : ndarray, shape (n_config,)
    initial_length : ndarray, shape (n_length,)
        L̃(0) values.
    reference : int
        Index of the smallest L̃(0), the reference of the changes.
    average_deployment : ndarray
        AD, %.
    full_count : ndarray of int
    count : int
        IPs per map.
    max_length_change : ndarray
        max over the map of |L̃_final − L̃_final(reference)|.
    polar_slope : ndarray, shape (n_config,)
        d L̃_final / d L̃(0) at φ₀ = ±90° from the closed form
        (:func:`~tetherlib.polar_final_length`): T̃₀ / √(T̃₀² + L̃′₀²) when the
        polar IPs stop, 0 when they deploy fully.
    formulation : str
    """

    lp0: np.ndarray
    tension: np.ndarray
    initial_length: np.ndarray
    reference: int
    average_deployment: np.ndarray
    full_count: np.ndarray
    count: int
    max_length_change: np.ndarray
    polar_slope: np.ndarray
    formulation: str

    @property
    def full_deployment(self):
        """PFD, %."""
        return 100.0 * self.full_count / self.count

    @property
    def ad_change(self):
        """AD − AD(reference), percentage points (signed)."""
        return self.average_deployment - self.average_deployment[:, self.reference:self.reference + 1]

    @property
    def count_change(self):
        """full_count − full_count(reference), IPs (signed)."""
        return self.full_count - self.full_count[:, self.reference:self.reference + 1]

    @property
    def slope(self):
        """ΔAD / (100 ΔL̃(0)): the mean sensitivity of the final length to L̃(0) (NaN at the reference)."""
        delta = self.initial_length - self.initial_length[self.reference]
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(delta != 0, self.ad_change / (100.0 * delta), np.nan)


def initial_length_study(lp0, tension, initial_lengths=None, step_deg=5.0, rtol=DEFAULT_RTOL,
                         atol=DEFAULT_ATOL, formulation="cartesian", cache=True):
    """AD, PFD and the map's change as L̃(0) varies (Section III: "L(0) ≈ 1e-5", unit unstated).

    Parameters
    ----------
    lp0, tension : array_like, shape (n_config,)
        Configurations (L̃′₀, T̃₀), Eq. (7).
    initial_lengths : array_like, optional
        L̃(0) values in (0, 1); default :func:`initial_length_values` ``()``.
    step_deg : float
        IP grid step.
    rtol, atol : float
        Integrator tolerances (keep rtol·1 well below the smallest change of
        interest: the changes here are ~ L̃(0)).
    formulation : {"cartesian", "spherical"}
    cache : bool
        Keep the result in the on-disk cache (:mod:`tetherlib.cache`; chapter 07 and its appendix
        share it).

    Returns
    -------
    InitialLengthStudy
    """
    lp0, tension = check_configurations(lp0, tension)
    if initial_lengths is None:
        initial_lengths = initial_length_values()
    lengths = check_array("initial_lengths", initial_lengths, 0.0, 1.0, low_open=True, high_open=True)
    if lengths.size < 2:
        raise ValueError(f"initial_lengths must have at least 2 entries, got {lengths.size}")
    rtol, atol = check_tolerances(rtol, atol)
    if formulation not in FORMULATIONS:
        raise ValueError(f"formulation must be one of {', '.join(FORMULATIONS)}, got {formulation!r}")
    reference = int(np.argmin(lengths))

    def compute():
        ad = np.empty((lp0.size, lengths.size))
        full = np.empty((lp0.size, lengths.size), dtype=np.int64)
        change = np.empty((lp0.size, lengths.size))
        count = 0
        for c in range(lp0.size):
            maps = [deployment_map(lp0[c], tension[c], step_deg, rtol, atol, initial_length=length,
                                   formulation=formulation) for length in lengths]
            count = maps[0].count
            for k, result in enumerate(maps):
                ad[c, k] = result.average_deployment
                full[c, k] = result.full_count
                change[c, k] = np.max(np.abs(result.final_length - maps[reference].final_length))
        peak = -tension + np.hypot(tension, lp0)
        slope = np.where(peak < 1.0, tension / np.hypot(tension, lp0), 0.0)
        return InitialLengthStudy(lp0=lp0, tension=tension, initial_length=lengths, reference=reference,
                                  average_deployment=ad, full_count=full, count=count, max_length_change=change,
                                  polar_slope=slope, formulation=formulation)

    return cached_study("initial_length_study", InitialLengthStudy, compute, cache, lp0=lp0, tension=tension,
                        initial_lengths=lengths, step_deg=float(step_deg), rtol=rtol, atol=atol,
                        formulation=formulation)
