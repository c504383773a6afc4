"""Nondimensional equations of motion of a deploying tethered satellite (Eqs. 4–6).

Two equivalent forms of the same model are provided:

* :func:`rhs` — the paper's Eqs. (4)–(6) in the state ``(L, L', θ, θ', φ, φ')``
  (nondimensional: L̃ = L/L_f, t̃ = tΩ; tildes dropped in code);
* :func:`rhs_cartesian` — the same point-mass model written for the relative
  position ``r = L e(θ, φ)`` in the rotating orbital (Hill) frame, state
  ``(x, y, z, x', y', z')`` with x along the local vertical, y along the orbital
  velocity, z along the orbit normal and ``e = (cos θ cos φ, sin θ cos φ, sin φ)``:

      x″ = 2y′ + 3x − T̃ x/L,     y″ = −2x′ − T̃ y/L,     z″ = −z − T̃ z/L,

  the linearised (Clohessy–Wiltshire) gravity gradient of Eq. (A3) plus the
  tension along the tether.  Projecting it on e, e_θ and e_φ gives Eqs. (4)–(6)
  back term by term.  It has neither the coordinate singularity of Eqs. (5)–(6)
  at φ = ±90° nor their L′/L terms, which force tiny steps while L ≈ L(0):
  a deployment takes ~3× fewer steps and no trigonometric function, so the
  maps and sweeps use it; the tests check both forms agree;
* :func:`rhs_exact` — beyond the paper: the same Cartesian relative motion with each
  end body in inverse-square gravity (no linearisation), the centre of mass on its
  circular orbit; two more numbers enter, ε = L_f/(R_e + h) and m_A/(m_A + m_B).

* :func:`rhs_massive` — beyond the paper: the same Cartesian relative motion and linear gravity,
  with a tether of mass: linear density ρ, μ = ρL_f/m̄, paid out of body A (the deployer, at
  the +e end) and straight between the bodies (a rod of growing length); the mass fraction
  f = m_A/(m_A + m_B) of the dry bodies enters too.

* :func:`rhs_eccentric`, :func:`rhs_eccentric_exact` — beyond the paper: the centre of mass on a
  Keplerian ellipse of eccentricity e, in the frame that turns with its radius vector (x up along
  it, z the orbit normal, y = z × x), with the true anomaly ν as the independent variable
  (′ = d/dν; Lawden's form of the Tschauner–Hempel equations), linear or exact gravity.  With
  k = 1 + e cos ν and q = 2e sin ν/k,

      x″ = q (x′ − y) + 2y′ + x + 2x/k − P x,
      y″ = q (y′ + x) − 2x′ + y − y/k − P y,
      z″ = q z′ − z/k − P z,          P = [T̃₀ (1 − e²)³/k⁴ + k̃ L′²]/L,

  the tension T̃₀ in units of the mean motion n (t̃ = nt, so that e = 0 is :func:`rhs_cartesian`);
  :mod:`tetherlib.orbit` converts L̃′₀, times and rates between t̃ and ν.  The book's chapter 14
  derives them.

The stepper selects one by an integer model code: :data:`SPHERICAL` (Eqs. 4–6),
:data:`LINEAR` (Cartesian, linear gravity), :data:`EXACT`, :data:`MASSIVE`, :data:`ECCENTRIC` or
:data:`ECCENTRIC_EXACT`; the circular models ignore the independent variable.

Kernels here are float-only numba functions on tuples: no arrays, no heap
allocation, no Python objects, so that they compile unchanged as GPU device
functions.

Eq. (6) is used with ``3 cos²θ`` (as in Eqs. 3 and A8), not the misprinted
``3 cos²φ``.  The tension may grow with the square of the deployment speed,
T̃ = T̃₀ + k̃ L̃′² (``drag``; 0 gives the paper's constant tension exactly).
"""

import math

from numba.types import UniTuple, float64

from .kernel import STATE, kernel

SPHERICAL = 0
"""Model code: the paper's Eqs. (4)–(6), :func:`rhs`."""
LINEAR = 1
"""Model code: the same linear (Hill) gravity in Cartesian form, :func:`rhs_cartesian`."""
EXACT = 2
"""Model code: inverse-square gravity on each end body, :func:`rhs_exact`."""
MASSIVE = 3
"""Model code: linear gravity, a straight tether with mass paid out of body A, :func:`rhs_massive`."""
ECCENTRIC = 4
"""Model code: linear gravity about a Keplerian ellipse, true anomaly as the independent variable, :func:`rhs_eccentric`."""
ECCENTRIC_EXACT = 5
"""Model code: inverse-square gravity on each end body, the centre of mass on a Keplerian ellipse,
:func:`rhs_eccentric_exact`."""

# Below this |cos φ| the tether is along the orbit normal to within rounding:
# cos(float(π/2)) = 6.1e-17 is the float's distance from π/2, not physics.
_POLE_COS = 1e-15


@kernel(STATE(STATE, float64, float64))
def rhs(state, tension, drag):
    """Right-hand side of Eqs. (4)–(6): derivative of ``(L, L', θ, θ', φ, φ')``.

    Parameters
    ----------
    state : tuple of 6 floats
        Nondimensional length, length rate, pitch θ (rad), pitch rate, roll φ (rad), roll rate.
    tension : float
        T̃₀ = T₀ / (m̄ L_f Ω²) (Eq. 7).
    drag : float
        k̃ in T̃ = T̃₀ + k̃ L̃′² (0 for the paper's model).
    """
    length, length_rate, pitch, pitch_rate, roll, roll_rate = state
    cos_pitch = math.cos(pitch)
    sin_pitch = math.sin(pitch)
    cos_roll = math.cos(roll)
    sin_roll = math.sin(roll)
    if abs(cos_roll) < _POLE_COS:
        cos_roll = 0.0
    spin = pitch_rate + 1.0
    rate_ratio = length_rate / length
    gravity_gradient = 3.0 * cos_pitch * cos_pitch
    # φ' tan φ; on the pole φ' stays exactly 0 and the product is 0 (the θ
    # equation is then decoupled from L and φ).
    roll_coupling = roll_rate * sin_roll / cos_roll if cos_roll != 0.0 else 0.0
    total_tension = tension + drag * length_rate * length_rate
    length_acc = (
        length * ((spin * spin + gravity_gradient) * cos_roll * cos_roll + roll_rate * roll_rate - 1.0)
        - total_tension
    )
    pitch_acc = 2.0 * spin * roll_coupling - 2.0 * rate_ratio * spin - 3.0 * cos_pitch * sin_pitch
    roll_acc = -2.0 * rate_ratio * roll_rate - (spin * spin + gravity_gradient) * cos_roll * sin_roll
    return (length_rate, length_acc, pitch_rate, pitch_acc, roll_rate, roll_acc)


@kernel(STATE(STATE, float64, float64))
def rhs_cartesian(state, tension, drag):
    """Right-hand side of the model in rotating-frame Cartesian coordinates ``(x, y, z, x', y', z')``.

    Same parameters as :func:`rhs`; the tension T̃ = T̃₀ + k̃ L̃′² acts along −r/|r|.
    """
    x, y, z, vx, vy, vz = state
    length = math.sqrt(x * x + y * y + z * z)
    length_rate = (x * vx + y * vy + z * vz) / length
    pull = (tension + drag * length_rate * length_rate) / length
    return (vx, vy, vz, 2.0 * vy + 3.0 * x - pull * x, -2.0 * vx - pull * y, -z - pull * z)


@kernel(float64(float64))
def _cube_excess_of_square(q):
    """(1 + q)^(−3/2) − 1 without cancellation for small q (q = |x̂ + u|² − 1): −q (1 + w + w²) / ((1 + w) w³),
    w = √(1 + q)."""
    w = math.sqrt(1.0 + q)
    return -q * (1.0 + w + w * w) / ((1.0 + w) * w * w * w)


@kernel(float64(float64, float64, float64))
def _inverse_cube_excess(ux, uy, uz):
    """|x̂ + u|⁻³ − 1 without cancellation for small u: :func:`_cube_excess_of_square` of q = u_x (2 + u_x) + u_y² + u_z²."""
    return _cube_excess_of_square(ux * (2.0 + ux) + uy * uy + uz * uz)


@kernel(STATE(STATE, float64, float64, float64, float64))
def rhs_exact(state, tension, drag, length_ratio, mass_fraction):
    """Right-hand side with each end body in inverse-square gravity, state ``(x, y, z, x', y', z')``.

    The centre of mass is on its circular orbit of radius R = 1/ε (ε = ``length_ratio``
    = L_f/(R_e + h); lengths in L_f, time in 1/Ω, so μ = R³); in the rotating frame it is at
    R x̂, body A (the +e end, mass fraction f = ``mass_fraction`` = m_A/(m_A + m_B)) at
    R x̂ + (1 − f) r and body B at R x̂ − f r.  With g(p) = −μ p/|p|³,

        r″ = −2 ẑ × r′ + (x, y, 0) + g(R x̂ + (1 − f) r) − g(R x̂ − f r) − T̃ r/|r|,

    the tension per reduced mass m̄ = m_A m_B/(m_A + m_B) as in Eq. (7).  Writing
    g(R x̂ + ρ) = −(R x̂ + ρ)(1 + d(ρ/R)), d(u) = |x̂ + u|⁻³ − 1 (computed without
    cancellation), the gravity terms are −r − R x̂ (d_A − d_B) − (ρ_A d_A − ρ_B d_B); as ε → 0
    they tend to (3x, 0, −z) − (x, y, 0): :func:`rhs_cartesian`, with a first-order correction
    ε (1 − 2f) (3 x r − ½(15x² − 3|r|²) x̂) (:func:`first_order_gravity`).
    """
    x, y, z, vx, vy, vz = state
    length = math.sqrt(x * x + y * y + z * z)
    length_rate = (x * vx + y * vy + z * vz) / length
    pull = (tension + drag * length_rate * length_rate) / length
    a_share = 1.0 - mass_fraction  # ρ_A = (1 − f) r
    b_share = -mass_fraction       # ρ_B = −f r
    d_a = _inverse_cube_excess(length_ratio * a_share * x, length_ratio * a_share * y, length_ratio * a_share * z)
    d_b = _inverse_cube_excess(length_ratio * b_share * x, length_ratio * b_share * y, length_ratio * b_share * z)
    radial = (d_a - d_b) / length_ratio
    spread = a_share * d_a - b_share * d_b  # ρ_A d_A − ρ_B d_B = (that) r
    return (vx, vy, vz,
            2.0 * vy - radial - spread * x - pull * x,
            -2.0 * vx - spread * y - pull * y,
            -z - spread * z - pull * z)


def first_order_gravity(state, length_ratio, mass_fraction):
    """The O(ε) term of :func:`rhs_exact` − :func:`rhs_cartesian` (acceleration, 3-tuple).

    The next term of the expansion of the end bodies' gravity about the centre of mass: the
    P₂ (quadrupole-type) tidal term ε (1 − 2f) (3 x r − ½ (15 x² − 3 |r|²) x̂), 1 − 2f = (m_B − m_A)/M.
    """
    x, y, z = state[0], state[1], state[2]
    c = length_ratio * (1.0 - 2.0 * mass_fraction)
    r2 = x * x + y * y + z * z
    return (c * (3.0 * x * x - 0.5 * (15.0 * x * x - 3.0 * r2)), c * 3.0 * x * y, c * 3.0 * x * z)


def jacobi_integral_exact(state, tension, length_ratio, mass_fraction):
    """Jacobi integral of :func:`rhs_exact` (conserved when ``drag == 0``), less a constant.

    J = ½|r′|² − ½(x² + y²) + W(r) + T̃₀|r|, W the end bodies' gravitational potential per reduced
    mass, −R²[1/((1 − f)|x̂ + u_A|) + 1/(f|x̂ + u_B|)], here less its value at r = 0.
    """
    x, y, z, vx, vy, vz = state
    f = mass_fraction
    eps = length_ratio

    def excess(share):  # 1/|x̂ + u| − 1 with u = ε share r, without cancellation
        ux, uy, uz = eps * share * x, eps * share * y, eps * share * z
        q = ux * (2.0 + ux) + uy * uy + uz * uz
        w = math.sqrt(1.0 + q)
        return -q / ((1.0 + w) * w)

    potential = -(excess(1.0 - f) / (1.0 - f) + excess(-f) / f) / (eps * eps)
    return (0.5 * (vx * vx + vy * vy + vz * vz) - 0.5 * (x * x + y * y) + potential
            + tension * math.sqrt(x * x + y * y + z * z))


@kernel(STATE(STATE))
def cartesian_from_spherical(state):
    """``(L, L', θ, θ', φ, φ')`` → ``(x, y, z, x', y', z')`` with r = L (cos θ cos φ, sin θ cos φ, sin φ)."""
    length, length_rate, pitch, pitch_rate, roll, roll_rate = state
    cp, sp, cr, sr = math.cos(pitch), math.sin(pitch), math.cos(roll), math.sin(roll)
    if abs(cr) < _POLE_COS:
        cr = 0.0
    ex, ey, ez = cp * cr, sp * cr, sr
    # de/dt = θ' e_θ cos φ + φ' e_φ, e_θ = (−sin θ, cos θ, 0), e_φ = (−cos θ sin φ, −sin θ sin φ, cos φ)
    dex = -sp * cr * pitch_rate - cp * sr * roll_rate
    dey = cp * cr * pitch_rate - sp * sr * roll_rate
    dez = cr * roll_rate
    return (length * ex, length * ey, length * ez,
            length_rate * ex + length * dex, length_rate * ey + length * dey, length_rate * ez + length * dez)


@kernel(float64(STATE, float64))
def jacobi_integral(state, tension):
    """Rotating-frame Jacobi integral, conserved when ``drag == 0``.

    J = ½(L′² + L²θ′²cos²φ + L²φ′²) − (3/2)L²cos²θcos²φ + ½L²sin²φ + T̃₀L.
    """
    length, length_rate, pitch, pitch_rate, roll, roll_rate = state
    cos_pitch = math.cos(pitch)
    cos_roll = math.cos(roll)
    sin_roll = math.sin(roll)
    kinetic = 0.5 * (length_rate**2 + length**2 * (pitch_rate**2 * cos_roll**2 + roll_rate**2))
    return (kinetic - 1.5 * length**2 * cos_pitch**2 * cos_roll**2
            + 0.5 * length**2 * sin_roll**2 + tension * length)


def jacobi_integral_cartesian(state, tension):
    """The Jacobi integral of :func:`jacobi_integral` in Cartesian form: ½|v|² − (3/2)x² + ½z² + T̃₀|r|."""
    x, y, z, vx, vy, vz = state
    return 0.5 * (vx * vx + vy * vy + vz * vz) - 1.5 * x * x + 0.5 * z * z + tension * math.sqrt(x * x + y * y + z * z)


@kernel(STATE(STATE, float64, float64, float64, float64))
def rhs_massive(state, tension, drag, tether_mass, mass_fraction):
    """Right-hand side with a straight tether of mass paid out of body A, state ``(x, y, z, x', y', z')``.

    Units as :func:`rhs_cartesian` (lengths in L_f, time in 1/Ω, masses in m̄ of the dry bodies).
    Body A (dry mass m_A = 1/(1 − f), f = ``mass_fraction``) is the deployer at the +e end and holds
    the stowed tether, μ(1 − L) of it (μ = ``tether_mass`` = ρL_f/m̄); body B (m_B = 1/f) is at the
    −e end; the deployed μL lies straight between them, each element at a fixed distance from B.
    The friction T̃ = T̃₀ + k̃L̃′² acts between A and the tether; the tether leaves its spool at rest
    relative to A, so the tension just outside the exit is T̃ + μL̃′² (the momentum flux of the
    paid-out tether, taken from the deployed tether, not from A).  With M = m_A + m_B + μ,
    M_A = m_A + μ(1 − L), a = (m_B + μL/2)/M (A's distance from the centre of mass over L) and
    G = (2y′ + 3x, −2x′, −z) (:func:`rhs_cartesian` without the tension):

        e·r″ = M [−T̃/M_A + a e·G − (μ/M) L′² − (μ/2M)|r′⊥|²] / (m_B + μL)      (A's axial balance)
        r″⊥ = [G − L′ (N′/N) (r′ + ẑ × r)]⊥                                   (angular momentum)

    with N/M = J/L² the moment of inertia of the bodies and the rod about their centre of mass over L²,
    N = M_A m_B + (M_A + m_B) μL/3 + μ²L²/12.  μ = 0 gives :func:`rhs_cartesian` (to rounding; the
    library integrates ``LINEAR`` then, bit for bit).  The book's chapter 13 derives both lines;
    :func:`massive_energy` gives the balance they obey.
    """
    x, y, z, vx, vy, vz = state
    length = math.sqrt(x * x + y * y + z * z)
    ex, ey, ez = x / length, y / length, z / length
    length_rate = ex * vx + ey * vy + ez * vz
    total_tension = tension + drag * length_rate * length_rate
    mass_a0 = 1.0 / (1.0 - mass_fraction)
    mass_b = 1.0 / mass_fraction
    total = mass_a0 + mass_b + tether_mass
    mass_a = mass_a0 + tether_mass * (1.0 - length)
    rod = tether_mass * length
    gx, gy, gz = 2.0 * vy + 3.0 * x, -2.0 * vx, -z
    axial_g = ex * gx + ey * gy + ez * gz
    transverse_sq = vx * vx + vy * vy + vz * vz - length_rate * length_rate
    share_a = (mass_b + 0.5 * rod) / total
    axial = (total * (-total_tension / mass_a + share_a * axial_g
                      - tether_mass * length_rate * length_rate / total
                      - 0.5 * tether_mass * transverse_sq / total) / (mass_b + rod))
    inertia = mass_a * mass_b + (mass_a + mass_b) * rod / 3.0 + rod * rod / 12.0
    inertia_slope = tether_mass * ((mass_a - 2.0 * mass_b) / 3.0 - rod / 6.0)
    damping = length_rate * inertia_slope / inertia
    # (r′ + ẑ × r) = (x′ − y, y′ + x, z′): the relative velocity seen from a non-rotating frame
    px = gx - damping * (vx - y)
    py = gy - damping * (vy + x)
    pz = gz - damping * vz
    along = ex * px + ey * py + ez * pz
    return (vx, vy, vz,
            px - along * ex + axial * ex,
            py - along * ey + axial * ey,
            pz - along * ez + axial * ez)


def massive_energy(state, tension, tether_mass, mass_fraction):
    """The Jacobi-type function of :func:`rhs_massive` and what it balances.

    E = Σ dm [½|p′|² − ½(3x_p² − z_p²)] + T̃₀L over every mass element (both bodies, the stowed and
    the deployed tether; p relative to the centre of mass in the rotating frame).  With payout friction
    it is not conserved: dE/dt = −(k̃ + μ/2) L′³, the quadratic friction's work plus the payout loss
    (each element paid out jumps from A's velocity to the tether's, an inelastic ½ρL′² per unit mass),
    so E + ∫(k̃ + μ/2)L′³ dt is constant.  μ = 0 gives :func:`jacobi_integral_cartesian` times m̄ = 1.
    """
    x, y, z, vx, vy, vz = state
    length = math.sqrt(x * x + y * y + z * z)
    e = (x / length, y / length, z / length)
    v = (vx, vy, vz)
    r = (x, y, z)
    length_rate = sum(e[i] * v[i] for i in range(3))
    mass_a0, mass_b = 1.0 / (1.0 - mass_fraction), 1.0 / mass_fraction
    total = mass_a0 + mass_b + tether_mass
    mass_a = mass_a0 + tether_mass * (1.0 - length)
    share_a = (mass_b + 0.5 * tether_mass * length) / total
    share_rate = 0.5 * tether_mass * length_rate / total
    share_b = 1.0 - share_a
    vel_a = [share_a * v[i] + share_rate * r[i] for i in range(3)]
    vel_b = [-(share_b * v[i] - share_rate * r[i]) for i in range(3)]  # B at −(1 − a) r
    turn = [(v[i] - length_rate * e[i]) / length for i in range(3)]      # ė
    kinetic = 0.5 * mass_a * sum(c * c for c in vel_a) + 0.5 * mass_b * sum(c * c for c in vel_b)
    # the rod: velocity vel_b + σ ė for σ in [0, L], density μ
    kinetic += 0.5 * tether_mass * (length * sum(c * c for c in vel_b)
                                    + length * length * sum(vel_b[i] * turn[i] for i in range(3))
                                    + length ** 3 / 3.0 * sum(c * c for c in turn))
    rod = tether_mass * length
    inertia = (mass_a * mass_b + (mass_a + mass_b) * rod / 3.0 + rod * rod / 12.0) / total  # J/L²
    return kinetic - 0.5 * inertia * (3.0 * x * x - z * z) + tension * length


# sin and cos as straight-line arithmetic (fdlibm's, Sun Microsystems 1993, as FreeBSD's msun has it), so that the
# loop of the lane kernel's step attempt (tetherlib/core/lanes.py) vectorises for the eccentric models too: a call
# to libm's cos and sin would stay a scalar call per lane.  Argument reduction by π/2 (Cody & Waite), the
# three-part constant of fdlibm's e_rem_pio2.c (π/2 = PIO2_1 + PIO2_2 + PIO2_2T to about 118 bits; PIO2_1 and
# PIO2_2 have 33 significant bits, so n·PIO2_1 and n·PIO2_2 are exact for |n| < 2²⁰), then the minimax polynomials
# of k_sin.c and k_cos.c on [−π/4, π/4], the quadrant chosen by selects.  No fast math and no FMA (numba asks
# LLVM for neither), so the bits are those of the operations written here, the same in a lane and in the scalar
# stepper.
INVERSE_PIO2 = float.fromhex("0x1.45f306dc9c883p-1")   # 2/π, 6.36619772367581382433e-01
PIO2_1 = float.fromhex("0x1.921fb544p+0")             # the first 33 bits of π/2, 1.57079632673412561417e+00
PIO2_2 = float.fromhex("0x1.0b4611a6p-34")             # the next 33 bits, 6.07710050630396597660e-11
PIO2_2T = float.fromhex("0x1.3198a2e037073p-69")       # π/2 − PIO2_1 − PIO2_2, 2.02226624879595063154e-21
ROUNDING = float.fromhex("0x1.8p52")                   # (x + 1.5·2⁵²) − 1.5·2⁵²: x rounded to an integer, |x| < 2⁵¹
ORBIT_PHASE_RANGE = float.fromhex("0x1p12") * PIO2_1   # |ν| below this (about 6.4e3 rad): |n| < 2¹²
"""|ν| where :func:`orbit_phase` is within 1 ulp (tested): the reduction's n·PIO2_1 and n·PIO2_2 are exact for
|n| < 2²⁰, and its tail (|n|·2⁻⁶⁹ at most), which the polynomials take to first order, is small enough for
|n| < 2¹²; beyond, the error grows slowly (1.4 ulp at 8e5 rad).  A deployment's ν₀ + (ν − ν₀) stays within tens of
radians (``true_anomaly_deg`` in [−360, 360], a deployment a few orbits long)."""
SIN_COEFFICIENTS = (float.fromhex("-0x1.5555555555549p-3"),  # S1 … S6 of k_sin.c: sin r = r + r³ (S1 + r² (…))
                    float.fromhex("0x1.111111110f8a6p-7"),
                    float.fromhex("-0x1.a01a019c161d5p-13"),
                    float.fromhex("0x1.71de357b1fe7dp-19"),
                    float.fromhex("-0x1.ae5e68a2b9cebp-26"),
                    float.fromhex("0x1.5d93a5acfd57cp-33"))
COS_COEFFICIENTS = (float.fromhex("0x1.555555555554cp-5"),   # C1 … C6 of k_cos.c: cos r = 1 − r²/2 + r⁴ (C1 + …)
                    float.fromhex("-0x1.6c16c16c15177p-10"),
                    float.fromhex("0x1.a01a019cb159p-16"),
                    float.fromhex("-0x1.27e4f809c52adp-22"),
                    float.fromhex("0x1.1ee9ebdb4b1c4p-29"),
                    float.fromhex("-0x1.8fae9be8838d4p-37"))
S1, S2, S3, S4, S5, S6 = SIN_COEFFICIENTS
C1, C2, C3, C4, C5, C6 = COS_COEFFICIENTS


@kernel(UniTuple(float64, 2)(float64))
def orbit_phase(anomaly):
    """(cos ν, sin ν) of the true anomaly ν, as straight-line float arithmetic that LLVM vectorises.

    fdlibm's algorithm: ν = n π/2 + r + r_tail with n the integer nearest 2ν/π and |r| ≲ π/4 (its reduction of
    medium arguments, the second iteration always done: r + r_tail to about 2⁻¹¹⁸ n absolutely), the minimax
    polynomials of ``__kernel_sin(r, r_tail, 1)`` and ``__kernel_cos(r, r_tail)`` (FreeBSD's forms) on
    [−π/4, π/4], and the quadrant n mod 4 (the swap of the two, their signs) by selects.  Unlike fdlibm it does not
    round r + r_tail to a double first: the polynomials start from r, an addition and three operations of the tail
    earlier (the lane kernel's step attempt waits on this chain at every stage), and take r_tail to first order.

    Within 1 ulp of the exact values for |ν| < :data:`ORBIT_PHASE_RANGE`, equal to libm's ``cos`` and ``sin`` for
    most arguments and one ulp off for the others (``tests/test_orbit_phase.py``); exactly (1, 0) at ν = 0 (and at
    ν = −0: libm gives sin(−0) = −0).  The lane kernel's step attempt computes it in every lane at once
    (``docs/lanes.md``), where libm's would be a scalar call per lane.  The eccentric right-hand sides take the
    two values rather than ν.
    """
    turns = (anomaly * INVERSE_PIO2 + ROUNDING) - ROUNDING  # rounded half to even (np.rint, which CUDA lacks)
    head = anomaly - turns * PIO2_1  # exact: turns·PIO2_1 is, and lies within a factor 2 of ν (or ν is small)
    product = turns * PIO2_2         # exact
    r = head - product
    r_tail = ((head - r) - product) - turns * PIO2_2T  # the rounding error of head − product, less the last part
    quarter = turns - 4.0 * ((0.25 * turns + ROUNDING) - ROUNDING)  # n mod 4 in {−2, −1, 0, 1, 2}
    z = r * r
    w = z * z
    poly = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6)
    v = z * r
    sine = r - ((z * (0.5 * r_tail - v * poly) - r_tail) - v * S1)
    poly = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6))
    half = 0.5 * z
    w = 1.0 - half
    cosine = w + (((1.0 - w) - half) + (z * poly - r * r_tail))
    odd = abs(quarter) == 1.0         # ν ≈ ±π/2 + r: the two swap
    half_turn = abs(quarter) == 2.0   # ν ≈ π + r: both change sign
    cos_value = sine if odd else cosine
    sin_value = cosine if odd else sine
    cos_value = -cos_value if (quarter == 1.0) | half_turn else cos_value
    sin_value = -sin_value if (quarter == -1.0) | half_turn else sin_value
    return cos_value, sin_value


@kernel(STATE(STATE, float64, float64, float64, float64, float64))
def rhs_eccentric(state, cos_anomaly, sin_anomaly, tension, drag, eccentricity):
    """Right-hand side with the centre of mass on a Keplerian ellipse, linear (Hill) gravity, ′ = d/dν.

    State ``(x, y, z, x′, y′, z′)`` in the frame turning with the centre of mass's radius vector, lengths in
    L_f, derivatives with respect to the true anomaly ν.  The inertial tidal acceleration (μ/R³)(2x, −y, −z),
    the frame's Coriolis, Euler and centrifugal terms at the rate ν̇, and the tension, all divided by ν̇²
    (μ/R³ = ν̇²/k and ν̈/ν̇² = −2e sin ν/k on the ellipse, k = 1 + e cos ν):

        r″ = q (r′ + ẑ × r)_⊥ + (2y′ + x + 2x/k, −2x′ + y − y/k, −z/k) − P r,     q = 2e sin ν/k,

    where (r′ + ẑ × r)_⊥ stands for (x′ − y, y′ + x, z′) and P = [T̃₀ (1 − e²)³/k⁴ + k̃ L′²]/L: the tension
    per reduced mass in units of the mean motion n, T̃₀ = T₀/(m̄ L_f n²), over (ν̇/n)² = k⁴/(1 − e²)³ (the
    speed term is the same in either variable, k̃ (dL/dt̃)²/(ν̇/n)² = k̃ L′²).  e = 0 is
    :func:`rhs_cartesian`.

    Parameters
    ----------
    state : tuple of 6 floats
        Position and its ν-derivative.
    cos_anomaly, sin_anomaly : float
        cos ν and sin ν of the centre of mass's true anomaly ν (the stepper computes them where it calls the
        model: :func:`orbit_phase`).
    tension, drag : float
        T̃₀ (mean-motion units) and k̃, as :func:`rhs_cartesian`.
    eccentricity : float
        e in [0, 1).
    """
    x, y, z, vx, vy, vz = state
    inverse_length = 1.0 / math.sqrt(x * x + y * y + z * z)  # one division where two would do (speed)
    length_rate = (x * vx + y * vy + z * vz) * inverse_length
    inverse_k = 1.0 / (1.0 + eccentricity * cos_anomaly)
    turn = 2.0 * eccentricity * sin_anomaly * inverse_k
    latus = (1.0 - eccentricity) * (1.0 + eccentricity)  # 1 − e², without cancellation near e = 1
    rate_sq = latus * latus * latus * (inverse_k * inverse_k) * (inverse_k * inverse_k)  # (n/ν̇)²
    pull = (tension * rate_sq + drag * length_rate * length_rate) * inverse_length
    return (vx, vy, vz,
            turn * (vx - y) + 2.0 * vy + x + 2.0 * x * inverse_k - pull * x,
            turn * (vy + x) - 2.0 * vx + y - y * inverse_k - pull * y,
            turn * vz - z * inverse_k - pull * z)


@kernel(STATE(STATE, float64, float64, float64, float64, float64, float64, float64))
def rhs_eccentric_exact(state, cos_anomaly, sin_anomaly, tension, drag, eccentricity, length_ratio, mass_fraction):
    """Right-hand side with each end body in inverse-square gravity, the centre of mass on a Keplerian ellipse.

    As :func:`rhs_eccentric`, with the tidal term replaced by the end bodies' own gravity as in
    :func:`rhs_exact`: ε = ``length_ratio`` = L_f/a (a the semi-major axis; L_f/(R_e + h) when e = 0),
    the centre of mass at R = (1 − e²)/(ε k) (lengths in L_f), body A (fraction f = ``mass_fraction``, the
    +e end) at R x̂ + (1 − f) r, B at R x̂ − f r.  With d(u) = |x̂ + u|⁻³ − 1 (no cancellation) and
    μ/R³ = ν̇²/k, the gravity terms over ν̇² are −[r + R x̂ (d_A − d_B) + (ρ_A d_A − ρ_B d_B)]/k; the frame
    adds q (x′ − y, y′ + x, z′) + (2y′ + x, −2x′ + y, 0).  ε → 0 gives :func:`rhs_eccentric`, e = 0
    :func:`rhs_exact`.
    """
    x, y, z, vx, vy, vz = state
    length_sq = x * x + y * y + z * z
    inverse_length = 1.0 / math.sqrt(length_sq)
    length_rate = (x * vx + y * vy + z * vz) * inverse_length
    k = 1.0 + eccentricity * cos_anomaly
    latus = (1.0 - eccentricity) * (1.0 + eccentricity)
    # 1/R = k ε/(1 − e²) = scale, R = 1/scale and 1/k = R ε/(1 − e²): two divisions, the first of constants (this
    # function is called, not inlined, so nothing is computed once per run)
    ratio = length_ratio / latus
    scale = ratio * k
    radius = 1.0 / scale
    inverse_k = ratio * radius
    turn = 2.0 * eccentricity * sin_anomaly * inverse_k
    inverse_k_sq = inverse_k * inverse_k
    rate_sq = latus * latus * latus * (inverse_k_sq * inverse_k_sq)
    pull = (tension * rate_sq + drag * length_rate * length_rate) * inverse_length
    # ρ_A/R = a r and ρ_B/R = −b r with a = (1 − f)/R, b = f/R, each affine in cos ν; |x̂ + a r|² − 1 = a (2x + a L²),
    # |x̂ − b r|² − 1 = −b (2x − b L²): the anomaly enters the two square roots three operations before them (the
    # lane kernel's step attempt waits on cos ν at every stage)
    a_base = (1.0 - mass_fraction) * ratio
    b_base = mass_fraction * ratio
    a_share = a_base + a_base * eccentricity * cos_anomaly
    b_share = b_base + b_base * eccentricity * cos_anomaly
    d_a = _cube_excess_of_square(a_share * (2.0 * x + a_share * length_sq))
    d_b = _cube_excess_of_square(-b_share * (2.0 * x - b_share * length_sq))
    # −(r + R x̂ (d_A − d_B) + (ρ_A d_A − ρ_B d_B))/k − P r = −(R/k)(d_A − d_B) x̂ − [(1 + (1 − f) d_A + f d_B)/k + P] r
    radial = (d_a - d_b) * (radius * inverse_k)
    inward = (1.0 + (1.0 - mass_fraction) * d_a + mass_fraction * d_b) * inverse_k + pull
    return (vx, vy, vz,
            turn * (vx - y) + 2.0 * vy + x - radial - inward * x,
            turn * (vy + x) - 2.0 * vx + y - inward * y,
            turn * vz - inward * z)
