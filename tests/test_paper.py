"""The paper's printed numbers, recomputed from its dimensional inputs."""

import numpy as np
import pytest
from conftest import TABLE_1

import tetherlib


@pytest.mark.parametrize("tension_mN, mass_kg, speed_mps, paper_ad, paper_pfd", TABLE_1)
def test_table_1(tension_mN, mass_kg, speed_mps, paper_ad, paper_pfd):
    lp0, tension = tetherlib.to_nondimensional(1200e3, 2850.0, tension_mN * 1e-3, mass_kg, speed_mps)
    result = tetherlib.deployment_map(lp0, tension)
    assert result.failed_count == 0
    assert result.average_deployment == pytest.approx(paper_ad, abs=0.3)
    assert result.full_deployment == pytest.approx(paper_pfd, abs=0.6)


def test_defaults_are_converged():
    """Default tolerances give the same Table 1 numbers as tolerances 1000× tighter."""
    for tension_mN, mass_kg, speed_mps, _, _ in TABLE_1[:7]:
        lp0, tension = tetherlib.to_nondimensional(1200e3, 2850.0, tension_mN * 1e-3, mass_kg, speed_mps)
        default = tetherlib.deployment_map(lp0, tension)
        tight = tetherlib.deployment_map(lp0, tension, rtol=1e-11, atol=1e-13)
        assert abs(default.average_deployment - tight.average_deployment) < 1e-4
        assert default.full_count == tight.full_count
        np.testing.assert_allclose(default.final_length, tight.final_length, atol=1e-6)


def test_figure_20_case_study_a():
    # Fig. 20: (L̃'0 = 2.02, T̃0 = 2.87) → AD = 71.28 %, PFD = 2.995 % (41 of 1369 IPs).
    result = tetherlib.deployment_map(2.02, 2.87)
    assert result.average_deployment == pytest.approx(71.28, abs=0.3)
    assert result.full_deployment == pytest.approx(2.995, abs=0.6)


def test_positive_pitch_deploys_further():
    # Section IV: maps are symmetric in φ0, not in θ0; high deployment favours θ0 > 0.
    lp0, tension = tetherlib.to_nondimensional(1200e3, 2850.0, 0.075, 17.5, 4.0)
    result = tetherlib.deployment_map(lp0, tension)
    positive = result.final_length[result.pitch_deg > 0]
    negative = result.final_length[result.pitch_deg < 0]
    assert positive.mean() > negative.mean() + 0.05
    assert np.array_equal(result.final_length, result.final_length[:, ::-1])
