"""The on-disk cache: unreadable files are recomputed, keys follow the kernels, files get the usual permissions."""

import json
import os
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest

import tetherlib
from tetherlib import cache

SWEEP_ARGS = ([0.5, 1.0, 2.0], [0.5, 2.0])
SWEEP_OPTIONS = dict(step_deg=30, progress=False, chunk_pairs=2)


def _chunk_files(folder):
    return sorted(folder.glob("*.npz"))


@pytest.mark.parametrize("damage", ["truncate", "garbage", "empty", "wrong shape"])
def test_unreadable_chunk_is_recomputed_with_a_warning(cache_dir, damage):
    first = tetherlib.sweep(*SWEEP_ARGS, **SWEEP_OPTIONS)
    victim = _chunk_files(cache_dir)[1]
    data = victim.read_bytes()
    if damage == "truncate":
        victim.write_bytes(data[: len(data) // 2])
    elif damage == "garbage":
        victim.write_bytes(os.urandom(len(data)))
    elif damage == "empty":
        victim.write_bytes(b"")
    else:
        arrays = dict(np.load(victim))
        np.savez(victim, **{name: value[:1] if value.ndim else value for name, value in arrays.items()})
    with pytest.warns(cache.CacheWarning, match="recomputing") as caught:
        second = tetherlib.sweep(*SWEEP_ARGS, **SWEEP_OPTIONS)
    assert len(caught) == 1 and victim.name in str(caught[0].message)
    assert (second.chunks_computed, second.chunks_reused) == (1, 2)
    np.testing.assert_array_equal(second.average_deployment, first.average_deployment)
    # Rewritten whole: the next call reads every chunk back, silently.
    third = tetherlib.sweep(*SWEEP_ARGS, **SWEEP_OPTIONS)
    assert third.chunks_reused == 3


def test_cli_sweep_with_truncated_cache_file_warns_on_one_line(cache_dir, tmp_path):
    out = tmp_path / "maps.npz"
    command = [sys.executable, "-m", "tetherlib", "sweep", "--lp0", "0.5:2:3:log", "--tension", "0.5,2",
               "--step-deg", "30", "--chunk-pairs", "2", "--out", str(out), "--quiet", "--json"]
    env = dict(os.environ, TETHERLIB_CACHE_DIR=str(cache_dir))
    first = subprocess.run(command, capture_output=True, text=True, env=env, timeout=300)
    assert first.returncode == 0, first.stderr
    expected = tetherlib.Sweep.from_npz(out)
    victim = _chunk_files(cache_dir)[0]
    victim.write_bytes(victim.read_bytes()[:100])  # what a full disk or a kill mid-copy leaves
    again = subprocess.run(command, capture_output=True, text=True, env=env, timeout=300)
    assert again.returncode == 0, again.stderr
    lines = again.stderr.strip().splitlines()
    assert len(lines) == 1 and "warning" in lines[0] and victim.name in lines[0], again.stderr
    assert "Traceback" not in again.stderr
    report = json.loads(again.stdout)
    assert (report["chunks_computed"], report["chunks_reused"]) == (1, 2)
    np.testing.assert_array_equal(tetherlib.Sweep.from_npz(out).average_deployment, expected.average_deployment)


def test_keys_follow_the_kernel_sources(tmp_path, monkeypatch):
    key = cache.cache_key("sweep-chunk", lp0=[1.0], rtol=1e-8)
    copy = tmp_path / "core"
    shutil.copytree(cache.KERNEL_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(cache, "KERNEL_DIR", copy)
    assert cache.cache_key("sweep-chunk", lp0=[1.0], rtol=1e-8) == key  # the contents count, not the path
    edited = tmp_path / "edited" / "core"
    shutil.copytree(copy, edited)
    stepper = edited / "stepper.py"
    stepper.write_text(stepper.read_text().replace("SAFETY = 0.9", "SAFETY = 0.8"))
    assert stepper.read_text() != (copy / "stepper.py").read_text()
    monkeypatch.setattr(cache, "KERNEL_DIR", edited)
    assert cache.cache_key("sweep-chunk", lp0=[1.0], rtol=1e-8) != key
    # A new kernel file counts too.
    added = tmp_path / "added" / "core"
    shutil.copytree(copy, added)
    (added / "extra.py").write_text("X = 1\n")
    monkeypatch.setattr(cache, "KERNEL_DIR", added)
    assert cache.cache_key("sweep-chunk", lp0=[1.0], rtol=1e-8) != key
    # And every sweep chunk is keyed through cache_key (so through the kernel hash).
    monkeypatch.setattr(cache, "KERNEL_DIR", edited)
    monkeypatch.setenv("TETHERLIB_CACHE_DIR", str(tmp_path / "c"))
    tetherlib.sweep([1.0], [1.0], step_deg=30, progress=False)
    monkeypatch.setattr(cache, "KERNEL_DIR", copy)
    assert tetherlib.sweep([1.0], [1.0], step_deg=30, progress=False).chunks_computed == 1


@pytest.mark.parametrize("umask", [0o022, 0o027, 0o002])
def test_cache_and_output_files_get_the_usual_permissions(cache_dir, tmp_path, umask):
    previous = os.umask(umask)
    try:
        result = tetherlib.sweep([1.0, 2.0], [1.0], step_deg=30, progress=False)
        result.to_npz(tmp_path / "out.npz")
    finally:
        os.umask(previous)
    expected = 0o666 & ~umask
    for path in [*_chunk_files(cache_dir), tmp_path / "out.npz"]:
        assert os.stat(path).st_mode & 0o777 == expected, (path, oct(os.stat(path).st_mode))


STALE_RUN = """
import json, tetherlib
result = tetherlib.deployment_map(2.0, 1.4, step_deg=30)
swept = tetherlib.sweep([1.0, 2.0], [1.0], step_deg=30, progress=False)
print(json.dumps({"package": tetherlib.__file__, "steps": int(result.steps.sum()), "ad": result.average_deployment.hex(),
                  "sweep": [value.hex() for value in swept.average_deployment.ravel()],
                  "computed": swept.chunks_computed}))
"""


@pytest.mark.slow
def test_an_edited_kernel_takes_effect_with_numbas_cache_warm_and_no_old_sweep_is_served(tmp_path):
    """A kernel constant edited in a copy of the package whose numba cache is warm: the next run integrates with
    the new value (as a copy with an empty cache does), and recomputes the sweep cached under the old kernels."""
    package = pathlib.Path(tetherlib.__file__).parent
    ignore = shutil.ignore_patterns("__pycache__", "studies", "*.nbi", "*.nbc")
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "NUMBA_DISABLE_JIT", "PYTHONPATH")}
    env["TETHERLIB_CACHE_DIR"] = str(tmp_path / "sweeps")

    def run(root):
        done = subprocess.run([sys.executable, "-c", STALE_RUN], cwd=tmp_path, env=dict(env, PYTHONPATH=str(root)),
                              capture_output=True, text=True, timeout=300, check=True)
        report = json.loads(done.stdout)
        assert report["package"] == str(root / "tetherlib" / "__init__.py")
        return report

    def edit(root):
        stepper = root / "tetherlib" / "core" / "stepper.py"
        text = stepper.read_text()
        assert text.count("SAFETY = 0.9\n") == 1
        stepper.write_text(text.replace("SAFETY = 0.9\n", "SAFETY = 0.8\n"))

    warm, fresh = tmp_path / "warm", tmp_path / "fresh"
    shutil.copytree(package, warm / "tetherlib", ignore=ignore)
    first = run(warm)
    assert list((warm / "tetherlib" / "core" / "__pycache__").glob("*.nbi")) and first["computed"] >= 1
    again = run(warm)
    assert again == dict(first, computed=0)  # the sweep read back from its cache
    edit(warm)
    edited = run(warm)
    assert edited["steps"] != first["steps"] and edited["computed"] == first["computed"]
    shutil.copytree(package, fresh / "tetherlib", ignore=ignore)
    edit(fresh)
    assert run(fresh) == dict(edited, package=str(fresh / "tetherlib" / "__init__.py"), computed=0)


SHARED_RUN = """
import json, tetherlib
from tetherlib.core import _numba
compiled = []
with _numba.compiles_announced(lambda: compiled.append(True)):
    result = tetherlib.deployment_map(2.0, 1.4, step_deg=30)
print(json.dumps({"package": tetherlib.__file__, "compiled": bool(compiled), "steps": int(result.steps.sum()),
                  "ad": result.average_deployment.hex()}))
"""


@pytest.mark.slow
def test_two_copies_of_the_package_share_numbas_cache_and_an_edited_copy_does_not(tmp_path):
    """Two copies of the package in different folders, their files with different times, one NUMBA_CACHE_DIR (a
    fresh clone beside an old one): the second loads the dispatcher the first compiled, with the same bits; a copy
    with one kernel constant edited compiles its own and integrates with the new value; the first still loads."""
    package = pathlib.Path(tetherlib.__file__).parent
    ignore = shutil.ignore_patterns("__pycache__", "studies", "*.nbi", "*.nbc")
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_DISABLE_JIT", "PYTHONPATH")}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba")
    copies = {name: tmp_path / name for name in ("old", "clone", "edited")}
    for name, root in copies.items():
        shutil.copytree(package, root / "tetherlib", ignore=ignore)
    for path in (copies["old"] / "tetherlib").rglob("*.py"):
        os.utime(path, (1.0e9, 1.0e9))  # 2001: another mtime than the clone's, as after a fresh clone
    stepper = copies["edited"] / "tetherlib" / "core" / "stepper.py"
    assert stepper.read_text().count("SAFETY = 0.9\n") == 1
    stepper.write_text(stepper.read_text().replace("SAFETY = 0.9\n", "SAFETY = 0.8\n"))

    def run(name):
        done = subprocess.run([sys.executable, "-c", SHARED_RUN], cwd=tmp_path,
                              env=dict(env, PYTHONPATH=str(copies[name])), capture_output=True, text=True,
                              timeout=300, check=True)
        report = json.loads(done.stdout)
        assert report.pop("package") == str(copies[name] / "tetherlib" / "__init__.py")
        return report

    old = run("old")
    assert old["compiled"] and list((tmp_path / "numba").rglob("*.nbi"))
    assert run("clone") == dict(old, compiled=False)
    edited = run("edited")
    assert edited["compiled"] and edited["steps"] != old["steps"]
    assert run("old") == dict(old, compiled=False)
    assert not list((copies["old"] / "tetherlib").rglob("*.nbi"))  # under NUMBA_CACHE_DIR only


@pytest.mark.slow
def test_kernels_compiled_as_plain_njit_functions_are_never_loaded_where_they_are_compiled_in_place(tmp_path):
    """A map with ``TETHERLIB_PLAIN_NJIT=1`` (the fallback for a numba whose internals are not as expected: other
    machine code, numba's default error model, no vector lanes), then one in the usual mode, same sources, same
    cache folder (the package's ``__pycache__``; the folder under ``NUMBA_CACHE_DIR`` has the same file names): the
    usual run compiles its own dispatcher, which the next usual run loads, with the same bits."""
    package = pathlib.Path(tetherlib.__file__).parent
    ignore = shutil.ignore_patterns("__pycache__", "studies", "*.nbi", "*.nbc")
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", "NUMBA_DISABLE_JIT", "PYTHONPATH", "TETHERLIB_PLAIN_NJIT")}
    shutil.copytree(package, tmp_path / "copy" / "tetherlib", ignore=ignore)
    env["PYTHONPATH"] = str(tmp_path / "copy")

    def run(**extra):
        done = subprocess.run([sys.executable, "-c", SHARED_RUN], cwd=tmp_path, env=dict(env, **extra),
                              capture_output=True, text=True, timeout=300, check=True)
        report = json.loads(done.stdout)
        report.pop("package")
        return report

    plain = run(TETHERLIB_PLAIN_NJIT="1")
    assert plain["compiled"]
    inline = run()
    assert inline == dict(plain, compiled=True)
    assert run() == dict(plain, compiled=False)
