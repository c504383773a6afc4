"""The options of a deployment computation, validated once: tolerances, formulation, model, grid and engine.

Every entry point — :func:`tetherlib.deployment_map`, :func:`tetherlib.deploy_attitudes`,
:func:`tetherlib.trajectory`, :func:`tetherlib.sweep`, :func:`tetherlib.design.design`, the measurements of
:mod:`tetherlib.full_deployment` and the command line — builds one :class:`Options` from its arguments and
passes it down.  Its construction is the only place where these settings are checked, each by a validator
of :mod:`tetherlib._validation` (as scipy's solvers share ``validate_tol``); what the kernels are given is
read off the value (:attr:`Options.kernel_model`, :meth:`Options.reduced_grid`), and so is a sweep's cache
key (:attr:`Options.settings`).
"""

import math
from dataclasses import dataclass

from ._environment import check_environment
from ._validation import (
    check_choice,
    check_flag,
    check_fraction,
    check_initial_length,
    check_kernel_range,
    check_map_memory,
    check_nonnegative,
    check_number,
    check_step_deg,
    check_tolerances,
    check_whole,
)
from .core.constants import INITIAL_LENGTH
from .core.equations import ECCENTRIC, ECCENTRIC_EXACT, EXACT, LINEAR, MASSIVE, SPHERICAL
from .core.grid import reduced_square_grid
from .orbit import check_orbit, check_release_range

DEFAULT_RTOL = 1e-8
"""Default relative tolerance (converged: see ``tests/test_convergence.py`` and the book)."""
DEFAULT_ATOL = 1e-10
"""Default absolute tolerance."""
DEFAULT_MAX_STEPS = 100_000
"""Default limit of step attempts per trajectory."""

FORMULATIONS = ("cartesian", "spherical")
"""``"cartesian"``: rotating-frame Cartesian form (fast, default); ``"spherical"``: Eqs. (4)–(6) verbatim."""
GRAVITY = ("linear", "exact")
"""``"linear"``: the paper's Hill (linearised) gravity, default; ``"exact"``: inverse-square gravity on each
end body."""
ENGINES = ("cpu", "cuda")
"""``"cpu"``: a numba kernel on a few threads, one per core (default); ``"cuda"``: the same kernels on an NVIDIA
GPU, one thread per trajectory (:mod:`tetherlib.core.cuda`; needs ``numba-cuda`` and a GPU, or numba's simulator)."""
TETHER_MASS_RATIO_MAX = 1e3
"""Largest μ = ρL_f/m̄: above 1000 effective masses of tether the end bodies no longer matter (and μL̃′² nears
the range of :func:`tetherlib._validation.kernel_limits` sooner), outside any deployment this model describes."""


@dataclass(frozen=True)
class Options:
    """How to integrate deployments, checked and normalised when it is made.

    Each field is validated by ``__init__`` (so an ``Options`` is valid by construction, and
    :func:`dataclasses.replace` checks again); a bad one raises a one-line ``ValueError`` naming it.
    The fields are the keyword arguments of :func:`tetherlib.deployment_map` of the same names.

    Attributes
    ----------
    rtol, atol : float
        Error tolerances of the Dormand–Prince integrator (:func:`tetherlib._validation.check_tolerances`).
    initial_length : float
        L̃(0), in [√τ, 1) (paper: 1e-5).
    max_steps : int
        Step attempts allowed per trajectory before it is reported as failed, in [10, 1e8].
    formulation : {"cartesian", "spherical"}
        Which form of the equations of motion to integrate (:data:`FORMULATIONS`): the rotating-frame
        Cartesian form, or Eqs. (4)–(6) verbatim; both give the same results to the tolerance.
    gravity : {"linear", "exact"}
        The paper's Hill gravity, or inverse-square gravity on each end body (:data:`GRAVITY`).
    length_ratio : float or None
        ε = L_f/(R_e + h) in (0, 0.5), exact gravity only (None otherwise); on an eccentric orbit ε = L_f/a, a the
        semi-major axis.
    mass_fraction : float or None
        m_A/(m_A + m_B) in (0, 1) of body A, at the +e end: of exact gravity (required there), or of a tether
        with mass, where A is the deployer (½ unless given); None for the paper's model.
    tether_mass_ratio : float
        μ = ρL_f/m̄ in [0, :data:`TETHER_MASS_RATIO_MAX`] (0: the paper's massless tether); μ > 0 needs
        linear gravity and the Cartesian formulation.
    drag : float
        k̃ ≥ 0 in T̃ = T̃₀ + k̃ L̃′², the nondimensional tension of Eq. (7) with a friction that grows with the
        paying-out speed (0: the paper's constant tension).
    step_deg : float or None
        The IP grid step, a divisor of 90°, whose grid must fit the memory budget; None for an entry point
        without a grid (:func:`tetherlib.trajectory`, :func:`tetherlib.deploy_attitudes`).
    use_symmetry : bool
        Integrate the distinct trajectories of the grid only and fill the rest by symmetry.
    engine : {"cpu", "cuda"}
        Where the trajectories of a grid are integrated (:data:`ENGINES`); ``"cuda"`` must be usable here.
    eccentricity : float
        e in [0, 1) of the centre of mass's Keplerian orbit (0: the paper's circular orbit, bit for bit); e > 0
        needs a massless tether and the Cartesian formulation, and with exact gravity ε < (1 − e)/2
        (:mod:`tetherlib.orbit`).
    true_anomaly_deg : float
        ν₀, the true anomaly of the release measured from perigee, degrees in [−360, 360], kept in [0, 360);
        only with e > 0.
    """

    rtol: float = DEFAULT_RTOL
    atol: float = DEFAULT_ATOL
    initial_length: float = INITIAL_LENGTH
    max_steps: int = DEFAULT_MAX_STEPS
    formulation: str = "cartesian"
    gravity: str = "linear"
    length_ratio: float | None = None
    mass_fraction: float | None = None
    tether_mass_ratio: float = 0.0
    drag: float = 0.0
    step_deg: float | None = 5.0
    use_symmetry: bool = True
    engine: str = "cpu"
    eccentricity: float = 0.0
    true_anomaly_deg: float = 0.0

    def __post_init__(self):
        check_environment()
        rtol, atol = check_tolerances(self.rtol, self.atol)
        values = dict(rtol=rtol, atol=atol, initial_length=check_initial_length(self.initial_length),
                      max_steps=check_whole("max_steps", self.max_steps, 10, 10**8),
                      drag=check_nonnegative("drag", self.drag),
                      formulation=check_choice("formulation", self.formulation, FORMULATIONS))
        values.update(_model(self.gravity, self.length_ratio, self.mass_fraction, self.tether_mass_ratio,
                             values["formulation"]))
        values.update(_orbit(self.eccentricity, self.true_anomaly_deg, values))
        values["engine"] = check_choice("engine", self.engine, ENGINES)
        if values["engine"] == "cuda":
            from .core.cuda import check_cuda

            check_cuda()
        if self.step_deg is not None:
            values["step_deg"] = check_step_deg(self.step_deg)
            check_map_memory(values["step_deg"])
        values["use_symmetry"] = check_flag("use_symmetry", self.use_symmetry)
        for name, value in values.items():
            object.__setattr__(self, name, value)

    @property
    def cartesian(self):
        """Whether the Cartesian formulation is integrated."""
        return self.formulation == "cartesian"

    @property
    def eccentric(self):
        """Whether the centre of mass is on an eccentric orbit (e > 0)."""
        return self.eccentricity > 0.0

    @property
    def kernel_model(self):
        """The kernels' ``(model, length_ratio, mass_fraction, tether_mass)``
        (:func:`tetherlib.core.batch.deploy_many`); the paper's model gets ε = 0, f = ½, μ = 0, bit for bit."""
        if self.tether_mass_ratio:
            return MASSIVE, 0.0, float(self.mass_fraction), float(self.tether_mass_ratio)
        if self.length_ratio is None:
            if self.eccentric:
                return ECCENTRIC, 0.0, 0.5, 0.0
            return (LINEAR if self.cartesian else SPHERICAL), 0.0, 0.5, 0.0
        return (ECCENTRIC_EXACT if self.eccentric else EXACT), float(self.length_ratio), float(self.mass_fraction), 0.0

    @property
    def kernel_orbit(self):
        """The kernels' ``(eccentricity, anomaly)``: e and ν₀ in radians (both 0 on the circular orbit)."""
        return float(self.eccentricity), math.radians(self.true_anomaly_deg)

    @property
    def fold(self):
        """Whether θ₀ = −90° ≡ +90° is a symmetry of this model (:func:`fold_holds`)."""
        return fold_holds(self.length_ratio, self.mass_fraction)

    def reduced_grid(self):
        """The distinct trajectories of the IP grid (:func:`tetherlib.core.grid.reduce_grid`) under the
        symmetries that these options keep (memoised per step: :func:`~tetherlib.core.grid.reduced_square_grid`)."""
        return reduced_square_grid(self.step_deg, self.use_symmetry, self.fold)

    def check_kernel_range(self, lp0, tension, names=None):
        """Raise a one-line ``ValueError`` unless the pairs (L̃′₀, T̃₀), with :attr:`drag`, lie in the range the
        integrator handles at :attr:`atol` (:func:`tetherlib._validation.check_kernel_range`)."""
        if self.eccentric:
            check_release_range(lp0, tension, self.drag, self.atol, *self.kernel_orbit,
                                exact=self.length_ratio is not None, names=names)
            return
        check_kernel_range(lp0, tension, self.drag, self.atol, names)

    @property
    def settings(self):
        """The options of a grid as :attr:`tetherlib.Sweep.settings` records them and its cache key hashes them.

        A setting at the paper's value is left out (linear gravity, a massless tether, the CPU engine, the
        symmetries), so that adding a setting leaves the keys of the results computed before it unchanged.
        """
        settings = dict(step_deg=self.step_deg, rtol=self.rtol, atol=self.atol, drag=self.drag,
                        initial_length=self.initial_length, formulation=self.formulation, max_steps=self.max_steps)
        if self.gravity != "linear":
            settings.update(gravity=self.gravity, length_ratio=self.length_ratio, mass_fraction=self.mass_fraction)
        if self.tether_mass_ratio:
            settings.update(tether_mass_ratio=self.tether_mass_ratio, mass_fraction=self.mass_fraction)
        if self.engine != "cpu":  # equal to rounding, not bit for bit: its own key
            settings.update(engine=self.engine)
        if not self.use_symmetry:
            settings.update(use_symmetry=False)
        if self.eccentric:
            settings.update(eccentricity=self.eccentricity, true_anomaly_deg=self.true_anomaly_deg)
        return settings


_PLAIN = frozenset((float, int, str, bool, type(None)))
"""The types of settings that :func:`cached_options` memoises on (immutable, compared by value)."""
_CACHED_OPTIONS_MAX = 64
_cached_options = {}


def cached_options(**settings):
    """``Options(**settings)``, the same (immutable) value again for settings given before.

    A map's validation (:meth:`Options.__post_init__`, some 20 µs) is a noticeable part of a 1 ms map, and a caller
    that makes maps in a loop gives the same settings each time.  Only settings of plain Python types are memoised,
    by name, type and value (1, 1.0 and True are three keys; -0.0 is not memoised, since it equals 0.0), and only
    settings that were valid; what depends on the environment (:func:`~tetherlib._environment.check_environment`,
    the memory budget) is checked at every call, and a ``"cuda"`` engine is always checked anew.  Errors are
    exactly those of :class:`Options`.
    """
    key = []
    for name, value in settings.items():
        kind = type(value)
        if kind not in _PLAIN or (kind is float and value == 0.0 and math.copysign(1.0, value) < 0.0):
            return Options(**settings)
        key.append((name, kind, value))
    key = tuple(key)
    options = _cached_options.get(key)
    if options is None:
        options = Options(**settings)
        if options.engine != "cpu":
            return options
        if len(_cached_options) >= _CACHED_OPTIONS_MAX:
            _cached_options.clear()
        _cached_options[key] = options
        return options
    check_environment()
    if options.step_deg is not None:
        check_map_memory(options.step_deg)
    return options


def fold_holds(length_ratio=None, mass_fraction=None):
    """Whether θ₀ = −90° ≡ +90° is a symmetry: always for linear gravity, for exact only if m_A = m_B.

    θ₀ → θ₀ + 180° maps (x, y, z) to (−x, −y, z): r → −r, which swaps the end bodies (f → 1 − f),
    then the mirror z → −z.  ``length_ratio`` None is linear gravity (a tether with mass too).
    """
    return length_ratio is None or mass_fraction == 0.5


def _model(gravity, length_ratio, mass_fraction, tether_mass_ratio, formulation):
    """The checked model of :class:`Options`: its ``gravity``, ``length_ratio``, ``mass_fraction`` and
    ``tether_mass_ratio``.

    A tether with mass (μ > 0) is paid out in Hill's gravity and integrated in Cartesian form, with f of the dry
    bodies; exact gravity needs ε and f, and the Cartesian form; linear gravity takes neither (passing one is an
    error, not silently ignored: the result would not depend on it).
    """
    tether_mass_ratio = check_number("tether_mass_ratio", tether_mass_ratio, 0.0, TETHER_MASS_RATIO_MAX)
    if tether_mass_ratio:
        if gravity != "linear":
            raise ValueError("tether_mass_ratio > 0 needs gravity='linear' (the massive tether has Hill's gravity), "
                             f"got {gravity!r}")
        if formulation != "cartesian":
            raise ValueError(f"tether_mass_ratio > 0 needs formulation='cartesian', got {formulation!r}")
        fraction = check_fraction("mass_fraction", 0.5 if mass_fraction is None else mass_fraction)
        _gravity("linear", length_ratio, None, formulation)
        return dict(gravity="linear", length_ratio=None, mass_fraction=fraction, tether_mass_ratio=tether_mass_ratio)
    length_ratio, mass_fraction = _gravity(gravity, length_ratio, mass_fraction, formulation)
    return dict(gravity=gravity, length_ratio=length_ratio, mass_fraction=mass_fraction, tether_mass_ratio=0.0)


def _orbit(eccentricity, true_anomaly_deg, model):
    """The checked orbit of :class:`Options`, ``eccentricity`` and ``true_anomaly_deg`` (:func:`check_orbit`), against
    the checked ``model`` (its formulation, tether mass and gravity): e > 0 is a model of a massless tether in
    Cartesian form, and with exact gravity the tether must be shorter than half the perigee radius."""
    eccentricity, true_anomaly_deg = check_orbit(eccentricity, true_anomaly_deg)
    if eccentricity:
        if model["tether_mass_ratio"]:
            raise ValueError("eccentricity > 0 needs a massless tether (tether_mass_ratio = 0): the tether with mass "
                             "is modelled on the circular orbit only")
        if model["formulation"] != "cartesian":
            raise ValueError(f"eccentricity > 0 needs formulation='cartesian', got {model['formulation']!r}")
        if model["length_ratio"] is not None and model["length_ratio"] >= 0.5 * (1.0 - eccentricity):
            raise ValueError(f"length_ratio must be in (0, {0.5 * (1.0 - eccentricity):.6g}) at eccentricity="
                             f"{eccentricity:g} (L_f/a below half the perigee radius over a, (1 - e)/2), "
                             f"got {model['length_ratio']!r}")
    return dict(eccentricity=eccentricity, true_anomaly_deg=true_anomaly_deg)


def _gravity(gravity, length_ratio, mass_fraction, formulation):
    """``(length_ratio, mass_fraction)`` of a checked gravity model, both None for ``"linear"``."""
    check_choice("gravity", gravity, GRAVITY)
    if gravity == "linear":
        for name, value in (("length_ratio", length_ratio), ("mass_fraction", mass_fraction)):
            if value is not None:
                raise ValueError(f"{name} applies only to gravity='exact' (linear gravity does not depend on it), "
                                 f"got {value!r}")
        return None, None
    for name, value in (("length_ratio", length_ratio), ("mass_fraction", mass_fraction)):
        if value is None:
            raise ValueError(f"{name} is required with gravity='exact'")
    length_ratio = check_number("length_ratio", length_ratio, 0.0, 0.5, low_open=True, high_open=True)
    mass_fraction = check_fraction("mass_fraction", mass_fraction)
    if formulation != "cartesian":
        raise ValueError(f"gravity='exact' needs formulation='cartesian', got {formulation!r}")
    return length_ratio, mass_fraction
