"""Chapter parameter checks."""

import pytest

from studies.chapters import check_parameters


def test_good_parameters_pass_silently():
    assert check_parameters(step_deg=5.0, log_points=101, rtol=1e-8, atol=1e-10, altitude_km=1200.0) is None


@pytest.mark.parametrize("parameters, message", [
    ({"step_deg": 7.0}, "step_deg must divide 90"),
    ({"fine_step_deg": 0.0}, "fine_step_deg must be in (0, 90]"),
    ({"altitude_km": -1.0}, "altitude_km must be in [0, inf)"),
    ({"log_points": 1}, "log_points must be a whole number in [2, 401]"),
    ({"rtol": 0.0}, "rtol must be in [1e-13, 0.1)"),
    ({"colour": "red"}, "colour is not a parameter any chapter knows"),
])
def test_bad_parameters_name_themselves(parameters, message):
    with pytest.raises(ValueError) as error:
        check_parameters(**parameters)
    assert str(error.value).startswith(message)
