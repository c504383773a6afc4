"""The elastic lumped-mass tether (:mod:`studies.elastic_tether`): the check of the straight model.

Independent truths: the closed-form impact of a mass on a spring; convergence to the straight massive
tether in N (with a measured order) and in κ → ∞ (first order in 1/κ); the massless model as ρ → 0;
momentum conserved in free space by the payout and by a node's creation; two integrators agreeing.
"""

import math

import numpy as np
import pytest

import tetherlib
from studies.elastic_tether import (
    _accelerations,
    _create_node,
    deploy_elastic,
    impact_closed_form,
    line_properties,
)

FIG_5 = (1.8329874563921709, 2.1886977356753063)  # Table 1's Fig. 5 mission, equal bodies
STOPPING_IP = (-60.0, 45.0)


def test_end_stop_is_the_closed_form_impact_of_a_mass_on_a_spring():
    """Free space, one segment, no damping, a vanishing tether: after full payout the two bodies are a
    mass on a spring k = κ/L_f stopped at speed v with the pre-tension T_e; T_peak = √(T_e² + m k v²)."""
    mu, kappa = 1e-7, 1e4
    run = deploy_elastic(1.0, 0.2, 0.0, 0.0, tether_mass=mu, stiffness=kappa, segments=1, damping=0.0,
                         orbital=False, after_full=0.1, rtol=1e-10, atol=1e-12, samples=2000)
    assert run["outcome"] == tetherlib.FULL
    mass_a, mass_b = 2.0 + mu, 2.0          # f = ½: m_A = m_B = 2 m̄, the whole (tiny) tether in A
    reduced = mass_a * mass_b / (mass_a + mass_b)
    speed = run["arrival_speed"] * (1.0 + run["exit_tension"] / kappa)   # stretched rate of the segment
    expected = impact_closed_form(speed, run["exit_tension"], kappa, reduced)
    assert run["peak_tension"] == pytest.approx(expected, rel=1e-6)
    # the light-tether law itself is the v√(km) term: here T_e is 0.2 against ~100
    assert run["peak_tension"] == pytest.approx(speed * math.sqrt(kappa * reduced), rel=1e-5)
    # energy: without damping the bodies rebound at the arrival speed (tether slack again)
    rebound = (run["separation"][-1] - run["separation"][-2]) / (run["time"][-1] - run["time"][-2])
    assert rebound == pytest.approx(-speed, rel=1e-3)


def _final(segments, stiffness, ip=STOPPING_IP, mu=0.03, rtol=1e-8):
    return deploy_elastic(*FIG_5, *ip, tether_mass=mu, stiffness=stiffness, segments=segments,
                          rtol=rtol, atol=rtol * 1e-2)["final_length"]


def test_converges_in_segments_to_the_straight_massive_tether():
    """Final length at a stopping IP for N = 4, 8, 16 on a stiff line (κ = 10⁶, strain ~1e-6): the
    differences shrink faster than 1/N (observed order > 1.3; lumping the exit segment's tether into A,
    as a first version did, gives 0.8) and N = 16 meets the straight model to 1e-5 of L_f."""
    ip = (30.0, 60.0)
    lengths = [_final(n, 1e6, ip) for n in (4, 8, 16)]
    d1, d2 = lengths[1] - lengths[0], lengths[2] - lengths[1]
    assert d1 * d2 > 0  # monotone: an order can be read off
    order = math.log2(d1 / d2)
    assert 1.3 < order < 3.0
    straight = tetherlib.trajectory(*FIG_5, *ip, 1e-11, 1e-13, tether_mass_ratio=0.03).final_length
    assert abs(lengths[2] - straight) < 1e-5
    assert abs(lengths[0] - straight) < 1e-4  # already at N = 4


def test_converges_in_stiffness_at_first_order():
    """κ = 1e3, 1e4, 1e5 at N = 4: the differences shrink tenfold (the final length is off by O(1/κ))."""
    lengths = [_final(4, kappa, rtol=1e-7) for kappa in (1e3, 1e4, 1e5)]
    ratio = (lengths[1] - lengths[0]) / (lengths[2] - lengths[1])
    assert 6.0 < ratio < 15.0


def test_a_light_tether_gives_the_paper_model():
    """ρ → 0 (μ = 1e-4) and a stiff line: the paper's massless model to 1e-4 of L_f."""
    light = deploy_elastic(*FIG_5, *STOPPING_IP, tether_mass=1e-4, stiffness=1e5, segments=4)["final_length"]
    paper = tetherlib.trajectory(*FIG_5, *STOPPING_IP).final_length
    assert light == pytest.approx(paper, abs=1e-4)


def test_the_two_stiff_integrators_agree():
    """LSODA (the default) and Radau IIA on the same lumped tether: the same final length to 1e-7."""
    lengths = [deploy_elastic(*FIG_5, *STOPPING_IP, tether_mass=0.1, stiffness=3e4, segments=4, method=method,
                              rtol=1e-8, atol=1e-10)["final_length"] for method in ("LSODA", "Radau")]
    assert lengths[0] == pytest.approx(lengths[1], abs=1e-7)


def test_line_properties():
    stiffness, density = line_properties(1e-3)
    assert stiffness == pytest.approx(109e9 * math.pi * 0.25e-6)
    assert density == pytest.approx(970 * math.pi * 0.25e-6)


@pytest.mark.parametrize("name, value, message", [
    ("tether_mass", 0.0, r"^tether_mass must be in \(0, inf\), got 0.0$"),
    ("stiffness", -1.0, r"^stiffness must be in \(0, inf\), got -1.0$"),
    ("segments", 0, r"^segments must be a whole number in \[1, 4096\], got 0$"),
    ("mass_fraction", 1.5, r"^mass_fraction must be in \(0, 1\), got 1.5$"),
    ("method", "RK45", r"^method must be 'LSODA' or 'Radau', got 'RK45'$"),
])
def test_bad_input_is_one_line(name, value, message):
    options = dict(tether_mass=0.03, stiffness=1e4, segments=4)
    options[name] = value
    with pytest.raises(ValueError, match=message):
        deploy_elastic(*FIG_5, 0.0, 0.0, **options)


def _lumped_state(n, seed):
    rng = np.random.default_rng(seed)
    positions = np.cumsum(np.column_stack([np.full(n + 1, 0.3), rng.normal(0, 0.05, (n + 1, 2))]), axis=0)
    velocities = rng.normal(0, 0.5, (n + 1, 3))
    return np.column_stack([positions, velocities]).ravel()


def _momentum(y, masses, n, tether_mass, exit_length):
    node_masses = np.array(masses, dtype=float)
    node_masses[n - 1] += tether_mass * exit_length
    node_masses[n] -= tether_mass * exit_length
    return node_masses, node_masses @ y.reshape(n + 1, 6)[:, 3:]


@pytest.mark.parametrize("seed", range(3))
def test_payout_conserves_momentum_in_free_space(seed):
    """No gravity: the internal forces and the paid-out tether's mass flow (μṡ from A, at A's velocity,
    into the last node) leave Σ mᵢvᵢ constant: Σ mᵢaᵢ + ṁ_last v_last + ṁ_A v_A = 0."""
    n, mu = 4, 0.2
    y = _lumped_state(n, seed)
    masses = [2.0, 0.025, 0.025, 0.025, 2.0 + mu * 0.6]
    out = np.empty(6 * (n + 1))
    _, payout, _, exit_length = _accelerations(y, n, np.array(masses), 0.25, 0.7, 0.3, mu, 1e4, 1.0, False, False,
                                               out)
    node_masses, _ = _momentum(y, masses, n, mu, exit_length)
    rate = node_masses @ out.reshape(n + 1, 6)[:, 3:]
    velocities = y.reshape(n + 1, 6)[:, 3:]
    rate += mu * payout * (velocities[n - 1] - velocities[n])
    assert abs(payout) > 0.1 and np.max(np.abs(rate)) < 1e-12


def test_a_new_node_keeps_mass_and_momentum():
    n, mu, seg = 2, 0.2, 0.25
    y = _lumped_state(n, 7)
    masses = [2.0 + 0.5 * mu * seg, 0.5 * mu * seg, 2.0 + mu * (1 - seg)]
    d = y[6 * n:6 * n + 3] - y[6 * (n - 1):6 * (n - 1) + 3]
    strain = 1e-3
    exit_length = float(np.linalg.norm(d)) / (1 + strain)
    total, momentum = _momentum(y, masses, n, mu, exit_length)
    new_y, new_masses = _create_node(y, n, masses, seg, strain, mu)
    new_total, new_momentum = _momentum(new_y, new_masses, n + 1, mu, exit_length - seg)
    assert new_total.sum() == pytest.approx(total.sum(), rel=1e-14)
    np.testing.assert_allclose(new_momentum, momentum, rtol=1e-13, atol=1e-14)
    gap = new_y[6 * n:6 * n + 3] - new_y[6 * (n - 1):6 * (n - 1) + 3]
    assert np.linalg.norm(gap) == pytest.approx(seg * (1 + strain), rel=1e-13)  # ℓ(1 + ε) along the segment
