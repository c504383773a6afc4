import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True, scope="session")
def _isolated_cache(tmp_path_factory):
    """Keep the tests' sweep cache out of the user's cache folder."""
    os.environ["TETHERLIB_CACHE_DIR"] = str(tmp_path_factory.mktemp("tetherlib-cache"))
    yield


# Table 1 of the paper (h = 1200 km, L_f = 2.85 km): T0 [mN], m̄ [kg], L̇0 [m/s], AD [%], PFD [%].
TABLE_1 = [
    (100, 10.0, 5.0, 43.32, 0.0),
    (100, 15.0, 5.0, 66.25, 0.51),
    (100, 17.5, 5.0, 76.98, 16.58),
    (100, 17.5, 4.0, 49.03, 0.0),
    (75, 17.5, 4.0, 68.65, 18.41),
    (50, 17.5, 4.0, 88.43, 48.14),
    (50, 17.5, 3.0, 64.07, 27.98),
    (50, 17.5, 4.0, 88.43, 48.14),
    (50, 17.5, 5.0, 100.0, 100.0),
]
