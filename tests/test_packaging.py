"""The wheel is the library only: built from pyproject.toml, installed without extras into a clean venv, it
runs the CLI and a map, and each optional feature says in one line which extra it needs.

The clean venv is made by uv (installed in .venv by the Makefile) from its cache, the versions pinned by
requirements.txt as constraints: no download when `make venv` has run (offline first; PyPI only if the cache
lacks something).  About 15 s, most of it the first map's compilation in the fresh install.
"""

import json
import os
import pathlib
import shutil
import subprocess
import sys
import zipfile

import pytest

import tetherlib
from tetherlib.core import _numba

ROOT = pathlib.Path(__file__).resolve().parents[1]
UV = pathlib.Path(sys.executable).with_name("uv")
EXTRAS = {"distributed", "cuda", "widgets", "book", "peers", "test"}


def _run(command, **kwargs):
    return subprocess.run([str(part) for part in command], capture_output=True, text=True, timeout=300, **kwargs)


def _uv(*arguments):
    """``uv ARGUMENTS`` from uv's cache, else (something missing from it) with the index."""
    done = _run([UV, *arguments, "--offline"])
    if done.returncode:
        done = _run([UV, *arguments])
    assert done.returncode == 0, done.stderr
    return done


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """The wheel built from a copy of the package's sources (the build's own folders stay out of the worktree)."""
    if not UV.exists():
        pytest.fail(f"{UV} is missing: `make venv` installs it")
    source = tmp_path_factory.mktemp("source")
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, source / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")  # numba's in-tree cache is in __pycache__; data/kernels ships
    shutil.copytree(ROOT / "tetherlib", source / "tetherlib", ignore=ignore)
    shutil.copytree(ROOT / "book" / "studies", source / "book" / "studies", ignore=ignore)  # beside it, as here
    out = tmp_path_factory.mktemp("dist")
    _uv("build", "--quiet", "--wheel", "--no-build-isolation", "--python", sys.executable, "--out-dir", out, source)
    (found,) = out.glob("tetherlib-*.whl")
    return found


@pytest.fixture(scope="module")
def clean_venv(wheel, tmp_path_factory):
    """A venv with the wheel and its dependencies only (no extras), at requirements.txt's versions."""
    folder = tmp_path_factory.mktemp("clean")
    constraints = folder / "constraints.txt"
    constraints.write_text("".join(line for line in (ROOT / "requirements.txt").read_text().splitlines(True)
                                   if not line.startswith("-e")))
    venv = folder / "venv"
    _uv("venv", "--quiet", "--python", sys.executable, venv)
    _uv("pip", "install", "--quiet", "--python", venv / "bin" / "python", "--constraint", constraints, wheel)
    return venv / "bin"


def _in(venv, command, tmp_path):
    """``command`` (a list; its first item a script of the venv) run in ``tmp_path``, with a cache of its own."""
    environment = dict(os.environ, TETHERLIB_CACHE_DIR=str(tmp_path / "cache"))
    environment.pop("PYTHONPATH", None)
    return _run([venv / command[0], *command[1:]], cwd=tmp_path, env=environment)


def test_the_wheel_holds_the_library_and_its_javascript_not_the_books_studies(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    package = {name for name in names if not name.startswith(f"tetherlib-{tetherlib.__version__}.dist-info/")}
    assert package and all(name.startswith("tetherlib/") for name in package), sorted(package)
    assert {"tetherlib/__init__.py", "tetherlib/cli.py", "tetherlib/core/stepper.py", "tetherlib/explorer.py",
            "tetherlib/explorer.js", "tetherlib/data/explorer_background.npz"} <= package
    shipped = {f"tetherlib/data/kernels/{path.name}" for path in pathlib.Path(_numba.SHIPPED_KERNELS).iterdir()}
    assert shipped and shipped <= package  # the first map's compiled kernel (tests/test_shipped_kernels.py)
    assert not [name for name in names if "studies" in name]
    assert wheel.name == f"tetherlib-{tetherlib.__version__}-py3-none-any.whl" and tetherlib.__version__ == "0.5.0"


def test_the_wheel_declares_its_extras_and_the_tested_numba_range(wheel):
    with zipfile.ZipFile(wheel) as archive:
        metadata = archive.read(f"tetherlib-{tetherlib.__version__}.dist-info/METADATA").decode()
    lines = metadata.splitlines()
    assert {line.split(": ", 1)[1] for line in lines if line.startswith("Provides-Extra: ")} == EXTRAS
    required = [line.split(": ", 1)[1] for line in lines if line.startswith("Requires-Dist: ") and "extra ==" not in line]
    assert sorted(r.split(">")[0].split("<")[0] for r in required) == ["matplotlib", "numba", "numpy", "tqdm"]
    (numba,) = [r for r in required if r.startswith("numba")]
    assert "<0.69" in numba and ">=0.68" in numba


def test_a_clean_install_runs_the_cli_and_a_map(clean_venv, tmp_path):
    done = _in(clean_venv, ["tetherlib", "--help"], tmp_path)
    assert done.returncode == 0 and "map" in done.stdout and not done.stderr, done.stderr
    done = _in(clean_venv, ["tetherlib", "map", "--lp0", "2", "--tension", "1.4", "--step-deg", "30", "--json"],
               tmp_path)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["attitudes"] == 49 and report["failed"] == 0
    expected = tetherlib.deployment_map(2.0, 1.4, step_deg=30.0)   # this checkout's library, the same bits
    assert report["average_deployment"] == expected.average_deployment
    assert report["full_deployment"] == expected.full_deployment
    done = _in(clean_venv, ["python", "-c", "import sys, tetherlib; print(sorted({'scipy', 'anywidget', 'dask', "
                            "'distributed', 'studies'} & {m.split('.')[0] for m in sys.modules}))"], tmp_path)
    assert done.returncode == 0 and done.stdout.strip() == "[]", done.stderr


def test_the_explorer_without_its_extra_says_which_to_install(clean_venv, tmp_path):
    done = _in(clean_venv, ["python", "-c", "import tetherlib.explorer"], tmp_path)
    assert done.returncode != 0
    assert done.stderr.strip().splitlines()[-1] == (
        "ImportError: tetherlib.explorer needs anywidget and ipywidgets: pip install 'tetherlib[widgets]'")


def test_a_scheduler_without_its_extra_says_which_to_install(clean_venv, tmp_path):
    """``tetherlib.distributed`` imports dask only for a scheduler (tetherlib.sweep imports the module): one line."""
    done = _in(clean_venv, ["python", "-c", "import tetherlib.distributed"], tmp_path)
    assert done.returncode == 0 and not done.stderr
    done = _in(clean_venv, ["tetherlib", "sweep", "--lp0", "1", "--tension", "1", "--out", "maps.npz", "--quiet",
                            "--step-deg", "45", "--scheduler", "local:2"], tmp_path)
    assert done.returncode == 2
    assert done.stderr == ("tetherlib sweep: error: a --scheduler needs dask and distributed: "
                           "pip install 'tetherlib[distributed]'\n")


def test_the_gpu_engine_without_its_extra_says_which_to_install(clean_venv, tmp_path):
    done = _in(clean_venv, ["tetherlib", "map", "--lp0", "2", "--tension", "1.4", "--step-deg", "30", "--engine",
                            "cuda"], tmp_path)
    assert done.returncode == 2
    assert done.stderr == ("tetherlib map: error: --engine='cuda' needs the package numba-cuda: "
                           "pip install 'tetherlib[cuda]'\n")
