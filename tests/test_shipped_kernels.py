"""The package's own compiled kernel (``tetherlib/data/kernels``, issue 33): current for these sources, taken by a
fresh cache on the CPU it was compiled on with the bits of a compilation, and never served for other sources, even
under their name."""

import json
import os
import pathlib
import pickle
import shutil
import subprocess
import sys

import pytest

import tetherlib
from tetherlib.core import _numba

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import ship_kernels  # noqa: E402

FIRST_MAP = """
import hashlib, json, tetherlib
from tetherlib.core import _numba, batch
compiled = []
with _numba.compiles_announced(lambda: compiled.append(True)):
    result = tetherlib.deployment_map(1.8332, 2.1891)
    tetherlib.sweep([1.0, 2.0], [1.0], step_deg=30, progress=False, cache=False)  # writable task arrays
    tetherlib.deploy_attitudes(1.0, 1.0, [10.0, 20.0], [0.0, 5.0])
dispatcher = batch.deploy_range_for(1)
stats = dispatcher.stats
print(json.dumps({"package": tetherlib.__file__, "compiled": len(compiled), "hits": sum(stats.cache_hits.values()),
                  "specialisations": len(dispatcher.signatures), "steps": int(result.steps.sum()),
                  "bits": hashlib.sha256(result.final_length.tobytes() + result.steps.tobytes()).hexdigest()}))
"""


def first_map(root, cache, **env):
    """:data:`FIRST_MAP` in a fresh Python importing tetherlib from ``root``, numba's cache at ``cache``."""
    environment = {k: v for k, v in os.environ.items() if k not in ("NUMBA_DISABLE_JIT", "TETHERLIB_SHIPPED_KERNELS")}
    environment.update(PYTHONPATH=str(root), NUMBA_CACHE_DIR=str(cache), **env)
    done = subprocess.run([sys.executable, "-c", FIRST_MAP], cwd=cache.parent, env=environment, capture_output=True,
                          text=True, timeout=300, check=True)
    report = json.loads(done.stdout.splitlines()[-1])
    assert report.pop("package") == str(root / "tetherlib" / "__init__.py")
    return report


def shipped_targets():
    """The CPUs (numba's magic tuples: triple, name, features) the shipped index holds a dispatcher for."""
    (index,) = pathlib.Path(_numba.SHIPPED_KERNELS).glob("*.nbi")
    with open(index, "rb") as file:
        pickle.load(file)  # numba's version
        _stamp, overloads = pickle.loads(file.read())
    return {key[1] for key in overloads}


def this_cpu():
    from numba.core.registry import cpu_target

    return cpu_target.target_context.codegen().magic_tuple()


def test_the_shipped_kernel_is_of_these_sources():
    """Named for the digest of ``tetherlib/core/*.py`` and the compile mode; fails after an edit to a kernel until
    ``tools/ship_kernels.py`` is run (the old files would never be loaded, so the first map would compile)."""
    assert ship_kernels.current(), "the kernels changed: run tools/ship_kernels.py"
    assert shipped_targets()
    if (ROOT / ".git").exists():  # and committed: a clone has them too (numba's cache files are ignored elsewhere)
        tracked = subprocess.run(["git", "-C", str(ROOT), "ls-files", "tetherlib/data/kernels"], capture_output=True,
                                 text=True, check=True).stdout.split()
        assert {pathlib.Path(name).name for name in tracked} >= {
            path.name for path in pathlib.Path(_numba.SHIPPED_KERNELS).iterdir()}, "git add tetherlib/data/kernels"


@pytest.mark.slow
def test_a_fresh_cache_takes_the_shipped_kernel_with_the_bits_of_a_compilation(tmp_path):
    """The same first map (then a sweep and a list of attitudes, whose task arrays are writable) with an empty cache:
    with the shipped files off it compiles one specialisation of the lane kernel for all three; with them on, on the
    CPU they were made on, it compiles nothing and loads them (a cache hit), and every final length and step count
    is the same; the cache then holds them, so the next run loads them from there."""
    package = pathlib.Path(tetherlib.__file__).parent.parent
    compiled = first_map(package, tmp_path / "off", TETHERLIB_SHIPPED_KERNELS="0")
    assert compiled["compiled"] == 1 and compiled["hits"] == 0 and compiled["specialisations"] == 1
    shipped = first_map(package, tmp_path / "on")
    assert shipped["bits"] == compiled["bits"] and shipped["steps"] == compiled["steps"]
    if this_cpu() not in shipped_targets():
        assert shipped["compiled"]
        pytest.skip(f"the shipped kernel is for {sorted(shipped_targets())[0][1]}, this CPU is {this_cpu()[1]}")
    assert not shipped["compiled"] and shipped["hits"] == 1 and shipped["specialisations"] == 1
    names = {path.name for path in pathlib.Path(_numba.SHIPPED_KERNELS).iterdir()}
    assert names <= {path.name for path in (tmp_path / "on" / _numba.KERNEL_CACHE_FOLDER).iterdir()}
    assert first_map(package, tmp_path / "on") == shipped


@pytest.mark.slow
def test_a_shipped_kernel_of_other_sources_is_not_served_even_under_their_name(tmp_path):
    """A copy of the package with a kernel constant edited, its shipped files renamed to the edited sources' digest
    (a stale kernel under a fresh name, as a careless regeneration could leave): numba's index stamp, the digest of
    the sources that compiled it, does not match, so the map compiles and integrates with the edited constant."""
    copy = tmp_path / "copy"
    shutil.copytree(pathlib.Path(tetherlib.__file__).parent, copy / "tetherlib",
                    ignore=shutil.ignore_patterns("__pycache__", "studies"))
    stepper = copy / "tetherlib" / "core" / "stepper.py"
    assert stepper.read_text().count("SAFETY = 0.9\n") == 1
    stepper.write_text(stepper.read_text().replace("SAFETY = 0.9\n", "SAFETY = 0.8\n"))
    digest = subprocess.run([sys.executable, "-c", "from tetherlib.core.kernel import source_hash; print(source_hash())"],
                            env=dict(os.environ, PYTHONPATH=str(copy)), cwd=tmp_path, capture_output=True,
                            text=True, check=True).stdout.strip()
    old = tetherlib.core.kernel.source_hash()[:16]
    assert digest[:16] != old
    shipped = copy / "tetherlib" / "data" / "kernels"
    for path in shipped.iterdir():
        path.rename(shipped / path.name.replace(old, digest[:16]))
    edited = first_map(copy, tmp_path / "numba")
    assert edited["compiled"] and edited["hits"] == 0
    original = first_map(pathlib.Path(tetherlib.__file__).parent.parent, tmp_path / "numba-original")
    assert edited["steps"] != original["steps"]
