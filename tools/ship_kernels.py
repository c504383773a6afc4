"""Write (or check) the package's own compiled kernels, ``tetherlib/data/kernels``: the first default map's dispatcher.

    .venv/bin/python tools/ship_kernels.py           # compile it in a fresh cache and ship its files
    .venv/bin/python tools/ship_kernels.py --check   # exit 1 unless the shipped files are those of these sources

A fresh clone or install then takes its first map from these files instead of compiling for about 2 s, on a CPU
like the one this ran on (same name and features; numba, Python and the sources the same:
:data:`tetherlib.core._numba.SHIPPED_KERNELS`).  Rerun it after any edit to ``tetherlib/core/*.py``, as
``tools/explorer_background.py``: the files of other sources are never loaded, and ``tests/test_shipped_kernels.py``
fails until they are current.
"""

import argparse
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tetherlib.core import _numba  # noqa: E402
from tetherlib.core.kernel import compile_mode, source_hash  # noqa: E402

SHIPPED = pathlib.Path(_numba.SHIPPED_KERNELS)
DISPATCHER = "deploy_lanes_linear"
"""The dispatcher of a default map (linear gravity, Cartesian form): the only one shipped."""


def shipped_name_part():
    """What the shipped files' names hold for the current sources: the dispatcher, the sources' digest, the mode."""
    return f"{DISPATCHER}_{source_hash()[:16]}_{compile_mode()}"


def current():
    """Whether ``tetherlib/data/kernels`` holds an index and data of the current sources, and nothing else."""
    names = sorted(path.name for path in SHIPPED.glob("*")) if SHIPPED.is_dir() else []
    return bool(names) and all(shipped_name_part() in name for name in names) and any(
        name.endswith(".nbi") for name in names) and any(name.endswith(".nbc") for name in names)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 unless the shipped files are current")
    parser.add_argument("--force", action="store_true", help="compile and ship even if the shipped files are current")
    args = parser.parse_args()
    if args.check:
        if not current():
            raise SystemExit(f"{SHIPPED.relative_to(ROOT)} is not of these sources: run tools/ship_kernels.py")
        print(f"{SHIPPED.relative_to(ROOT)}: current ({shipped_name_part()})")
        return
    if current() and not args.force:  # a compilation's bytes differ from run to run: no churn in git
        print(f"{SHIPPED.relative_to(ROOT)}: already of these sources ({shipped_name_part()}); --force to rebuild")
        return
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, TETHERLIB_SHIPPED_KERNELS="0", PYTHONPATH=str(ROOT))
        env.pop("NUMBA_DISABLE_JIT", None)
        subprocess.run([sys.executable, "-c", "import tetherlib; tetherlib.deployment_map(1.8332, 2.1891)"],
                       env=env, check=True, cwd=ROOT)
        folder = pathlib.Path(cache) / _numba.KERNEL_CACHE_FOLDER
        files = sorted(path for path in folder.glob("*") if shipped_name_part() in path.name)
        if not any(path.suffix == ".nbi" for path in files):
            raise SystemExit(f"no cache files named {shipped_name_part()} in {folder}: {sorted(folder.glob('*'))}")
        staging = SHIPPED.with_name(SHIPPED.name + ".new")
        shutil.rmtree(staging, ignore_errors=True)
        staging.mkdir(parents=True)
        for path in files:
            shutil.copyfile(path, staging / path.name)
        shutil.rmtree(SHIPPED, ignore_errors=True)
        staging.rename(SHIPPED)
    print(f"wrote {', '.join(sorted(p.name for p in SHIPPED.glob('*')))} to {SHIPPED.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
