"""The explorers' data: what the browser draws must be what the library computes."""

import base64

import numpy as np
import pytest

import tetherlib
from tetherlib.studies import explorer


def decode(text):
    return np.frombuffer(base64.b64decode(text), dtype=np.uint8)


def test_encoding_of_a_map():
    result = tetherlib.deployment_map(1.8332, 2.1891, step_deg=10)
    codes = decode(explorer.encode_final_length(result.final_length, result.outcome)).reshape(result.final_length.shape)
    full = result.outcome == tetherlib.FULL
    assert np.all(codes[full] == explorer.FULL_CODE)
    np.testing.assert_array_equal(codes[~full], np.floor(200 * result.final_length[~full]))


def test_static_explorer_holds_the_maps_of_its_points():
    view = explorer.static_explorer(points=3, step_deg=30, log_points=4, progress=False)
    lp0_values, tension_values = explorer.explorer_points(3)
    np.testing.assert_allclose(view.lp0_values, lp0_values)
    maps = decode(view.maps_b64).reshape(3, 3, 7, 7)
    for i, tension in enumerate(tension_values):
        for j, lp0 in enumerate(lp0_values):
            single = tetherlib.deployment_map(lp0, tension, step_deg=30)
            assert view.ad[i * 3 + j] == pytest.approx(single.average_deployment, abs=1e-12)
            assert view.pfd[i * 3 + j] == pytest.approx(single.full_deployment, abs=1e-12)
            assert np.array_equal(maps[i, j] == explorer.FULL_CODE, single.outcome == tetherlib.FULL)
    assert len(decode(view.log_shades_b64)) == view.log_lp0_count * view.log_tension_count == 16


def test_live_explorer_recomputes_on_every_change():
    live = explorer.live_explorer(log_points=4, progress=False)
    live.lp0.value, live.tension.value = 1.4664, 1.0943
    expected = tetherlib.deployment_map(live.lp0.value, live.tension.value)
    assert live.view.current_ad == pytest.approx(expected.average_deployment, abs=1e-12)
    live.step.value = 10.0
    assert live.view.n_angles == 19
    # dimensional inputs set the sliders through Eq. (7)
    live.inputs["tension_mN"].value, live.inputs["speed_mps"].value = 75.0, 4.0
    live._from_dimensional()
    lp0, tension = tetherlib.to_nondimensional(1200e3, 2850.0, 0.075, 17.5, 4.0)
    assert live.lp0.value == pytest.approx(lp0, rel=0.02)  # the slider snaps to its 0.005-decade step
    assert live.tension.value == pytest.approx(tension, rel=0.02)
    assert live.view.current_ad == pytest.approx(
        tetherlib.deployment_map(live.lp0.value, live.tension.value, 10.0).average_deployment, abs=1e-12)


def test_bad_points_are_rejected():
    with pytest.raises(ValueError, match="^points must be a whole number"):
        explorer.explorer_points(1)


def test_live_explorer_accepts_any_grid_step():
    live = explorer.live_explorer(step_deg=30.0, log_points=4, progress=False)
    assert live.view.n_angles == 7
    with pytest.raises(ValueError, match="^step_deg must divide 90"):
        explorer.live_explorer(step_deg=7.0, log_points=4, progress=False)
