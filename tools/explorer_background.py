"""Write (or check) the explorer's shipped background log map, ``tetherlib/data/explorer_background.npz``.

    .venv/bin/python tools/explorer_background.py           # compute (or read from the sweep cache) and write it
    .venv/bin/python tools/explorer_background.py --check   # exit 1 unless the file equals a fresh sweep

The file holds :func:`tetherlib.explorer.background_sweep` at its defaults (101 × 101 log-spaced pairs
of the paper's ranges, 5° IP grids, the library's tolerances): its axes, AD and PFD, the sweep's settings
and the hash of the kernel sources that computed it (:func:`tetherlib.core.kernel.source_hash`), so that
:func:`tetherlib.explorer.background` uses it only for the map it is.  With it the explorer opens without
computing 10 201 deployment maps.  Rerun this after any change of the
kernels (``tests/test_explorer.py`` fails until then); the sweep is cached (``$TETHERLIB_CACHE_DIR``), so
a rerun with nothing changed takes seconds.
"""

import argparse
import os
import sys

import numpy as np

from tetherlib import explorer
from tetherlib.core.kernel import source_hash


def arrays(grid):
    """The file's arrays for the sweep ``grid``."""
    out = {"lp0": grid.lp0, "tension": grid.tension, "average_deployment": grid.average_deployment,
           "full_deployment": grid.full_deployment, "kernel_sources": np.asarray(source_hash())}
    out.update({f"setting_{name}": np.asarray(value) for name, value in grid.settings.items()})
    return out


def differences(shipped, grid):
    """What differs between the shipped arrays (:func:`tetherlib.explorer.shipped_background`) and a sweep."""
    if shipped is None:
        return [f"{explorer.BACKGROUND_FILE} is missing or unreadable"]
    found = []
    for name in ("lp0", "tension", "average_deployment", "full_deployment"):
        if not np.array_equal(shipped[name], getattr(grid, name), equal_nan=True):
            found.append(f"{name} differs from a fresh sweep")
    if shipped["settings"] != grid.settings:
        found.append(f"settings {shipped['settings']} != the sweep's {grid.settings}")
    if shipped["kernel_sources"] != source_hash():
        found.append("computed by other kernel sources than these")
    return found


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="compare the file with a fresh sweep; write nothing")
    args = parser.parse_args(argv)
    grid = explorer.background_sweep(progress=True)
    if args.check:
        found = differences(explorer.shipped_background(), grid)
        print("\n".join(found) or f"{explorer.BACKGROUND_FILE.name} equals a fresh sweep")
        return 1 if found else 0
    explorer.BACKGROUND_FILE.parent.mkdir(exist_ok=True)
    temporary = explorer.BACKGROUND_FILE.with_suffix(".tmp.npz")
    np.savez_compressed(temporary, **arrays(grid))
    os.replace(temporary, explorer.BACKGROUND_FILE)   # a reader never sees half a file
    print(f"wrote {explorer.BACKGROUND_FILE} ({explorer.BACKGROUND_FILE.stat().st_size / 1024:.0f} kB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
