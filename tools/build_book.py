"""Build the book: local JavaScript assets, every chapter run by papermill into a staging copy, HTML.

    python tools/build_book.py            # what `make book` runs
    python tools/build_book.py --execute-only --parameters book/02_dimensional.ipynb step_deg=30
    python tools/build_book.py --fast     # every chapter with its fast parameters (FAST below)

Chapters run side by side (``--jobs``, default: up to 2 worker processes, one per core), the slowest
first (:func:`next_chapter`: the longer of the clean-clone time and the last build's), a chapter that
reuses another's results only after it; each prints one line when done, the build one summary line (the HTML
builder's output is shown only when it fails).  The sweep cache is ``$TETHERLIB_CACHE_DIR``
(default ``.cache/tetherlib``, the Makefile's), so ``make book`` and ``make test`` share it.  A
finished build records when it started and how (``_staging/.executed.json``, ``_build/book-build.json``):
:func:`fresh_build` tells the tests whether the book is newer than every source it is built from.

Steps (each fails loudly):

1. copy MathJax, require.js, the widget manager and anywidget's bundle from
   ``node_modules`` (``npm ci``) and site-packages into ``book/_static_local/offline``;
2. copy ``_config.yml``, ``_toc.yml``, ``_ext/`` and ``book/`` into ``_staging/`` and run
   every chapter there with papermill (outputs and widget state saved into the
   staged notebooks; the sources stay without outputs), with progress bars off
   (``TQDM_DISABLE=1``, ``TETHERLIB_PROGRESS=0`` in the kernel's environment) and the chapters' ``studies``
   package imported from ``book/studies`` itself (``PYTHONPATH``, not staged); in the staged copies every code cell
   but the ``parameters`` cells is tagged ``hide-input`` (Jupyter Book's toggle), the images' heights
   are left to their aspect ratio (:func:`unpin_image_heights`), and a
   chapter whose outputs hold a stderr stream is reported;
3. ``jupyter-book build _staging -W -n --keep-going`` with execution off, into ``_build/html``.

The kernels talk to papermill over local (IPC) sockets in a private temporary folder, not TCP, so
ipykernel has nothing to warn about.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

import book_kernel  # tools/book_kernel.py

ROOT = Path(__file__).resolve().parents[1]
STAGING = ROOT / "_staging"
STATIC = ROOT / "book" / "_static_local" / "offline"
NODE = ROOT / "node_modules"
EXECUTED = STAGING / ".executed.json"
"""What the last run of the chapters did: when it started, with which parameters, each chapter's outcome."""
BUILT = ROOT / "_build" / "book-build.json"
"""When the HTML in ``_build/html`` was started and how (written once it is complete)."""
STUDIES_PATH = ROOT / "book"
"""Where the chapters' kernels import the ``studies`` package from (``book/studies``): the sources, as the
editable ``tetherlib`` is, not a staged copy, so that their bytecode and numba's cache of their kernels
(``book/studies/__pycache__``) are the ones the tests and ``make lab`` use too."""
CACHE = ROOT / ".cache" / "tetherlib"
"""The sweep cache when ``TETHERLIB_CACHE_DIR`` is not set (the Makefile's default too)."""
EXPECTED_SECONDS = {
    "book/13_massive_tether": 176, "book/14_eccentric_orbit": 150, "book/07_convergence": 129, "book/11_gravity": 120,
    "book/intro": 55,
    "book/08_friction": 47, "book/10_dispersion": 31, "book/03_nondimensional": 29, "book/a1_ad_offset": 26,
    "book/04_applications": 20, "book/06_full_deployment": 17, "book/a5_dispersion_details": 15,
    "book/02_dimensional": 13, "book/12_duration": 12, "book/01_model": 11, "book/09_design": 10,
    "book/a2_convergence_details": 20, "book/a3_gravity_thresholds": 8, "book/05_explorer": 7,
    "book/a4_design_cli": 7, "book/figure_index": 4,
}
"""Seconds each chapter is expected to take in a clean-clone build (empty caches, two side by side; A2 and A3
after 07 and 11): the order of a build with no recorded timings, and the least any chapter is expected to take.  A chapter not listed counts as :data:`UNKNOWN_SECONDS`."""
UNKNOWN_SECONDS = 10.0
AFTER = {
    "book/a2_convergence_details": ("book/07_convergence",),
    "book/a3_gravity_thresholds": ("book/11_gravity",),
    "book/03_nondimensional": ("book/intro", "book/07_convergence"),
    "book/04_applications": ("book/intro",),
    "book/05_explorer": ("book/intro",),
    "book/06_full_deployment": ("book/intro",),
    "book/08_friction": ("book/intro",),
}
"""Chapters that reuse what another computes (the on-disk cache) start only once it has finished, so the two
never compute the same sweep side by side: A2 the tolerance studies and grid sweeps of 07, A3 the REBOUND
threshold search of 11, 03–06 and 08 the 101 × 101 log-spaced maps of the front page (08 at k̃ = 0), 03 the
30 × 30 grid of 07 at the library's tolerances."""


FAST = {
    "book/intro": {"step_deg": 30.0, "log_points": 5},
    "book/01_model": {},
    "book/02_dimensional": {"step_deg": 30.0, "grid_points": 3},
    "book/03_nondimensional": {"step_deg": 30.0, "log_points": 5, "grid_points": 6},
    "book/04_applications": {"step_deg": 30.0, "log_points": 5},
    "book/05_explorer": {"step_deg": 30.0, "log_points": 5},
    "book/06_full_deployment": {"step_deg": 30.0, "log_points": 5, "points": 3},
    "book/07_convergence": {"step_deg": 30.0, "fine_step_deg": 15.0},
    "book/08_friction": {"step_deg": 30.0, "log_points": 5},
    "book/09_design": {"step_deg": 30.0, "points": 5},
    "book/10_dispersion": {"step_deg": 30.0, "fine_step_deg": 10.0, "samples": 200},
    "book/11_gravity": {"step_deg": 30.0, "sensitivity_step_deg": 30.0, "points": 3, "refinements": 1},
    "book/12_duration": {"step_deg": 15.0},
    "book/13_massive_tether": {"step_deg": 30.0, "elastic_step_deg": 90.0, "segments": 2, "refinements": 1,
                               "elastic_missions": 1},
    "book/14_eccentric_orbit": {"step_deg": 30.0, "rebound_step_deg": 45.0, "rule_step_deg": 45.0,
                                "anomaly_step_deg": 90.0, "refinements": 1},
    "book/figure_index": {"step_deg": 30.0},
    "book/a1_ad_offset": {"step_deg": 30.0},
    "book/a2_convergence_details": {"step_deg": 30.0, "fine_step_deg": 15.0},
    "book/a3_gravity_thresholds": {"step_deg": 30.0, "sensitivity_step_deg": 30.0, "points": 3, "refinements": 1},
    "book/a4_design_cli": {"step_deg": 30.0, "points": 5},
    "book/a5_dispersion_details": {"step_deg": 30.0, "fine_step_deg": 10.0, "samples": 200},
}
"""Papermill parameters that make each chapter fast (coarse grids): the draft ``--fast`` builds, which the
chapter and browser tests check when no full build is fresh (``tests/conftest.py`` ``book_build``), and
what ``tests/test_book.py`` runs each chapter with.  Every chapter of the table of contents must be here."""


def chapters():
    """Notebook paths of the table of contents, in order."""
    toc = yaml.safe_load((ROOT / "_toc.yml").read_text())
    files = [toc["root"]]
    for part in toc.get("parts", [{"chapters": toc.get("chapters", [])}]):
        files += [entry["file"] for entry in part["chapters"]]
    return [ROOT / f"{name}.ipynb" for name in files if (ROOT / f"{name}.ipynb").exists()]


def copy_assets():
    if not NODE.exists():
        subprocess.run(["npm", "ci", "--no-audit", "--no-fund"], cwd=ROOT, check=True)
    import anywidget

    shutil.rmtree(STATIC, ignore_errors=True)
    (STATIC / "mathjax").mkdir(parents=True)
    (STATIC / "html-manager" / "dist").mkdir(parents=True)
    (STATIC / "anywidget").mkdir(parents=True)
    shutil.copy(NODE / "requirejs" / "require.js", STATIC / "require.js")
    for script in ("require-config.js", "render-widgets.js"):
        shutil.copy(ROOT / "book" / "js" / script, STATIC / script)
    manager = NODE / "@jupyter-widgets" / "html-manager" / "dist"
    for path in manager.iterdir():
        if path.name == "embed-amd.js" or path.suffix in {".woff", ".woff2", ".ttf", ".eot", ".svg"}:
            shutil.copy(path, STATIC / "html-manager" / "dist" / path.name)
    shutil.copy(Path(anywidget.__file__).parent / "nbextension" / "index.js", STATIC / "anywidget" / "index.js")
    mathjax = NODE / "mathjax" / "es5"
    shutil.copy(mathjax / "tex-mml-chtml.js", STATIC / "mathjax")
    for folder in ("input", "output", "ui", "a11y", "sre", "adaptors"):
        shutil.copytree(mathjax / folder, STATIC / "mathjax" / folder)


def stage():
    shutil.rmtree(STAGING, ignore_errors=True)
    STAGING.mkdir()
    for name in ("_config.yml", "_toc.yml"):
        shutil.copy(ROOT / name, STAGING / name)
    shutil.copytree(ROOT / "_ext", STAGING / "_ext")
    # not book/studies: the chapters import it from the sources (STUDIES_PATH)
    shutil.copytree(ROOT / "book", STAGING / "book", ignore=shutil.ignore_patterns(".ipynb_checkpoints", "studies"))


def add_launch_hint(source, target):
    """Append to the executed ``target`` one collapsed "Reproduce this chapter" block: the papermill
    command that reruns ``source`` and a table of its parameters (default, value in this build, meaning).
    The block is the chapter's last cell, so no rerun machinery stands before its science."""
    import nbformat
    import papermill

    parameters = papermill.inspect_notebook(str(source))
    if not parameters:
        return
    notebook = nbformat.read(str(target), as_version=4)
    used = _injected_values(notebook)
    relative = source.relative_to(ROOT)
    flags = " ".join(f"-p {name} {spec['default']}" for name, spec in parameters.items())

    def cell(text):
        return str(text).replace("|", "\\|").strip()

    rows = "\n".join(f"| `{name}` | `{cell(spec['default'])}` | `{cell(used.get(name, spec['default']))}` "
                     f"| {cell(spec['help']) or '–'} |" for name, spec in parameters.items())
    text = ("::::{dropdown} Reproduce this chapter\n:class-container: reproduce\n\n"
            "From the repository root, after `make book` has set up `.venv`, this reruns the chapter with papermill "
            "(change any `-p name value` to explore):\n\n"
            f"```bash\n.venv/bin/papermill -k python3 --cwd book {relative} out.ipynb {flags}\n```\n\n"
            "~~~{table} The parameters of this chapter: default, value in this build, meaning.\n"
            f":name: {parameters_table_name(source)}\n\n"
            "| parameter | default | in this build | meaning |\n|---|---|---|---|\n"
            f"{rows}\n~~~\n::::")
    notebook.cells.append(nbformat.v4.new_markdown_cell(text))
    nbformat.write(notebook, str(target))


def parameters_table_name(source):
    """The label of the parameters table of :func:`add_launch_hint` for the chapter ``source``
    (``book/a2_convergence_details.ipynb`` -> ``tab-a2-convergence-details-parameters``): the table is
    numbered as every table of the book is (Table 6.6, Table B.8), and a label is what Sphinx numbers."""
    return "tab-" + Path(source).stem.lower().replace("_", "-") + "-parameters"


def unpin_image_heights(target):
    """Drop the height from the metadata of every image output of the staged notebook ``target``.

    IPython's "retina" figures (:func:`tetherlib.plotting.use_book_style`) record the width and the height
    the image is to be shown at, and MyST-NB writes both into the ``<img>`` as an inline style. An inline
    height wins over the stylesheet's ``height: auto``, so where the column is narrower than the image
    (a phone) ``max-width: 100%`` shrinks its width and leaves its height: the figure is squashed. The width
    alone keeps the size on a wide page, and the height then follows the image's own aspect ratio."""
    import nbformat

    notebook = nbformat.read(str(target), as_version=4)
    changed = False
    for cell in notebook.cells:
        for output in cell.get("outputs", []):
            for mime, options in output.get("metadata", {}).items():
                if mime.startswith("image/") and isinstance(options, dict) and "height" in options:
                    del options["height"]
                    changed = True
    if changed:
        nbformat.write(notebook, str(target))


def _injected_values(notebook):
    """The values papermill injected into an executed notebook (its ``injected-parameters`` cell)."""
    import ast

    values = {}
    for cell in notebook.cells:
        if cell.cell_type == "code" and "injected-parameters" in cell.metadata.get("tags", []):
            for node in ast.parse(cell.source).body:
                if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
                    try:
                        values[node.targets[0].id] = ast.literal_eval(node.value)
                    except ValueError:
                        values[node.targets[0].id] = ast.unparse(node.value)
    return values


KEEP_TAGS = {"parameters", "injected-parameters"}


def collapse_code(target):
    """Tag every code cell of ``target`` ``hide-input`` (Jupyter Book's toggle), except cells that already
    carry a ``remove-*`` or ``hide-*`` tag. The parameters cells (papermill's interface, listed in the
    "Reproduce this chapter" block) are moved to the end of the chapter and hidden whole (``hide-cell``
    for the ``parameters`` cell, ``remove-cell`` for papermill's ``injected-parameters``): they never
    stand open before the science. The staged notebook is already executed, so moving a cell changes
    only where it is shown. Returns the indices of code cells with a stderr output."""
    import nbformat

    notebook = nbformat.read(str(target), as_version=4)
    stderr = []
    for index, cell in enumerate(notebook.cells):
        if cell.cell_type != "code":
            continue
        tags = cell.metadata.setdefault("tags", [])
        if any(o.get("output_type") == "stream" and o.get("name") == "stderr" for o in cell.get("outputs", [])):
            stderr.append(index)
        if "injected-parameters" in tags:
            tags[:] = [t for t in tags if not t.startswith(("hide-", "remove-"))] + ["remove-cell"]
        elif "parameters" in tags:
            tags[:] = [t for t in tags if not t.startswith(("hide-", "remove-"))] + ["hide-cell"]
        elif not any(t.startswith(("remove-", "hide-")) for t in tags):
            tags.append("hide-input")
    interface = [c for c in notebook.cells if c.cell_type == "code" and KEEP_TAGS & set(c.metadata["tags"])]
    if interface and not any(c.get("outputs") for c in interface):
        moved = {id(c) for c in interface}
        notebook.cells = [c for c in notebook.cells if id(c) not in moved] + interface
    nbformat.write(notebook, str(target))
    return stderr


def fast_parameters():
    """The fast parameters of every chapter (:data:`FAST`), keyed by notebook path."""
    return {ROOT / f"{name}.ipynb": values for name, values in FAST.items()}


def book_kernel_command(command):
    """``command`` (a kernelspec's ``python -m ipykernel_launcher ...``) with tools/book_kernel.py as the
    launcher, which defers an import that costs every kernel seconds; any other command unchanged."""
    command = list(command)
    for i in range(len(command) - 1):
        if command[i:i + 2] == ["-m", "ipykernel_launcher"]:
            return command[:i] + [str(ROOT / "tools" / "book_kernel.py")] + command[i + 2:]
    return command


def kernel_manager_class(folder, log):
    """A jupyter_client kernel manager whose kernels (:func:`book_kernel_command`) listen on IPC sockets in
    ``folder`` (not TCP) and write their own process output (ipykernel's log lines, such as the
    "KeyboardInterrupt caught in kernel" of the interrupt jupyter_client sends at shutdown) to the file
    ``log``, not the terminal.  What the chapter's cells print still goes into the notebook."""
    from jupyter_client import AsyncKernelManager
    from traitlets import default

    class LocalSocketKernelManager(AsyncKernelManager):
        @default("transport")
        def _default_transport(self):
            return "ipc"

        def _ip_default(self):
            return os.path.join(folder, "kernel")

        async def _async_launch_kernel(self, kernel_cmd, **kw):
            kernel_cmd = book_kernel_command(kernel_cmd)
            Path(log).parent.mkdir(parents=True, exist_ok=True)
            with open(log, "ab") as out:
                return await super()._async_launch_kernel(kernel_cmd, **dict(kw, stdout=out, stderr=out))

    return LocalSocketKernelManager


KERNEL_LOGS = STAGING / ".kernel-logs"
"""Each chapter's kernel process output (not its cells'), ``NAME.log``."""


def kernel_log(notebook):
    return KERNEL_LOGS / f"{Path(notebook).stem}.log"


def kernel_environment():
    """What a chapter's kernel gets on top of this process's environment: no progress bars in the built pages
    (:func:`tetherlib.sweeps.show_progress`) and :data:`STUDIES_PATH` first on ``PYTHONPATH``."""
    folder = str(STUDIES_PATH)
    others = [path for path in os.environ.get("PYTHONPATH", "").split(os.pathsep) if path and path != folder]
    return dict(TQDM_DISABLE="1", TETHERLIB_PROGRESS="0", PYTHONPATH=os.pathsep.join([folder, *others]))


def execute(notebook, target, parameters=None, log_output=False):
    """Run ``notebook`` with papermill into ``target`` (in the notebook's folder as working directory).

    The kernel's own process output goes to :func:`kernel_log`."""
    import papermill

    os.environ.update(kernel_environment())  # the kernel inherits them
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="tetherlib-kernel-") as sockets:
        papermill.execute_notebook(str(notebook), str(target), parameters=parameters or {}, kernel_name="python3",
                                   cwd=str(Path(notebook).parent), progress_bar=False, log_output=log_output,
                                   kernel_manager_class=kernel_manager_class(sockets, kernel_log(notebook)))
    return time.perf_counter() - started


def run_chapter(notebook, target, parameters):
    """Execute one chapter into the staging copy and prepare it for the HTML build (in a worker process).

    Returns a dict: ``seconds``, ``stderr`` (indices of code cells with a stderr output) and ``error``
    (None, or one line naming the failing cell and its exception).
    """
    book_kernel.defer()  # before papermill imports nbformat (as in the kernels: tools/book_kernel.py)
    import papermill

    started = time.perf_counter()
    try:
        seconds = execute(notebook, target, parameters)
    except papermill.PapermillExecutionError as failure:
        return dict(seconds=time.perf_counter() - started, stderr=[],
                    error=f"cell {failure.cell_index}: {failure.ename}: {failure.evalue}")
    except Exception as failure:  # a kernel that died or did not start: report it with the chapter
        first = f"{type(failure).__name__}: {failure}".splitlines()[0]
        return dict(seconds=time.perf_counter() - started, stderr=[],
                    error=f"{first} (the kernel's output: {kernel_log(notebook).relative_to(ROOT)})")
    add_launch_hint(notebook, target)
    unpin_image_heights(target)
    return dict(seconds=seconds, stderr=collapse_code(target), error=None)


def _timings_file():
    return Path(os.environ["TETHERLIB_CACHE_DIR"]) / "book-timings.json"


def _previous_timings():
    try:
        return json.loads(_timings_file().read_text())
    except (OSError, ValueError):
        return {}


def _write_json(path, value):
    """Write ``value`` as JSON to ``path`` atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text(json.dumps(value, indent=1, sort_keys=True))
    os.replace(temporary, path)


def run_chapters(selected, mode, jobs, started):
    """Run ``selected`` (dict notebook path -> papermill parameters), ``jobs`` at a time (:func:`next_chapter`).

    Prints one line per chapter as it finishes; records what happened in :data:`EXECUTED`, with
    ``started`` (epoch seconds, taken before the sources were staged).
    Returns the dict of outcomes, keyed by the chapter's name (``book/02_dimensional``).
    """
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    recorded = _previous_timings().get(mode, {})
    expected = {_name(notebook): max(EXPECTED_SECONDS.get(_name(notebook), UNKNOWN_SECONDS),
                                     recorded.get(_name(notebook), 0.0)) for notebook in selected}
    by_name = {_name(notebook): notebook for notebook in selected}
    pending, running, outcomes, jobs = set(by_name), {}, {}, max(1, jobs)
    with ProcessPoolExecutor(max_workers=min(jobs, len(selected)),
                             mp_context=multiprocessing.get_context("spawn")) as pool:
        while pending or running:
            while len(running) < jobs and (name := next_chapter(pending, set(running.values()), expected)):
                pending.discard(name)
                notebook = by_name[name]
                running[pool.submit(run_chapter, notebook, STAGING / notebook.relative_to(ROOT),
                                    selected[notebook])] = name
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in finished:
                name = running.pop(future)
                notebook = by_name[name]
                outcome = dict(future.result(), parameters=selected[notebook])
                outcomes[name] = outcome
                if outcome["error"]:
                    print(f"FAILED {notebook.relative_to(ROOT)} after {outcome['seconds']:.1f} s: "
                          f"{outcome['error']}", flush=True)
                else:
                    print(f"ran {notebook.relative_to(ROOT)} in {outcome['seconds']:.1f} s", flush=True)
    _write_json(EXECUTED, dict(started=started, mode=mode, chapters=outcomes))
    if mode in ("full", "fast"):
        every = _previous_timings()
        every.setdefault(mode, {}).update({name: o["seconds"] for name, o in outcomes.items() if not o["error"]})
        _write_json(_timings_file(), every)
    return outcomes


def next_chapter(pending, running, expected):
    """The chapter of ``pending`` to start next while ``running`` run, or None if none may start yet.

    A chapter may start once none of the chapters it reuses (:data:`AFTER`) is pending or running;
    of those, the one heading the longest chain of expected seconds (``expected``: name -> seconds; its own
    time plus that of the longest chain of chapters waiting for it) goes first, the longest first when
    nothing waits (Graham's LPT list schedule, with precedence).
    """
    waiting = pending | set(running)

    def chain(name):
        return expected.get(name, UNKNOWN_SECONDS) + max(
            (chain(other) for other in waiting if name in AFTER.get(other, ())), default=0.0)

    ready = [name for name in pending if not waiting & set(AFTER.get(name, ()))]
    return max(ready, key=lambda name: (chain(name), name), default=None)


def _name(notebook):
    return Path(notebook).relative_to(ROOT).with_suffix("").as_posix()


def sources():
    """Every file the book is built from: the chapters and their assets, the configuration, the library,
    the requirements, this script and the chapters' kernel launcher (not the folders the build itself writes)."""
    found = [ROOT / name for name in ("_config.yml", "_toc.yml", "references.bib", "requirements.txt",
                                      "package-lock.json", "pyproject.toml", "tools/build_book.py",
                                      "tools/book_kernel.py")]
    for folder, patterns in (("book", ("*",)), ("_ext", ("*",)), ("tetherlib", ("*.py", "*.js", "*.npz"))):
        for pattern in patterns:
            found += [path for path in (ROOT / folder).rglob(pattern)
                      if path.is_file() and not {"__pycache__", ".ipynb_checkpoints"} & set(path.parts)
                      and STATIC not in path.parents]
    return [path for path in found if path.exists()]


def _record(path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def fresh_build():
    """What the last build left that is newer than every source (:func:`sources`), or None if nothing is.

    A dict: ``mode`` ("full": ``make book``; "fast": a draft at the fast parameters), ``chapters`` (each
    chapter's outcome, see :func:`run_chapter`, if the staged notebooks are that fresh; else empty) and
    ``html`` (True when ``_build/html`` is complete and that fresh).
    """
    newest = max(path.stat().st_mtime for path in sources())
    executed, built = _record(EXECUTED), _record(BUILT)
    chapters_fresh = executed.get("mode") in ("full", "fast") and executed["started"] > newest
    html = (built.get("mode") in ("full", "fast") and built["started"] > newest
            and (ROOT / "_build" / "html" / "index.html").exists())
    if not (chapters_fresh or html):
        return None
    return dict(mode=built["mode"] if html else executed["mode"], html=html,
                chapters=executed["chapters"] if chapters_fresh else {})


JUPYTER_BOOK = (f"import sys; sys.path.insert(0, {str(ROOT / 'tools')!r}); import book_kernel; sys.path.pop(0); "
                "book_kernel.defer(); from jupyter_book.cli.main import main; sys.argv[0] = 'jupyter-book'; "
                "sys.exit(main())")
"""The ``jupyter-book`` command, with the import tools/book_kernel.py defers deferred."""


def build_html():
    """``jupyter-book build`` of the staging copy; its output is printed only if it fails."""
    command = [sys.executable, "-c", JUPYTER_BOOK, "build", str(STAGING), "--path-output", str(ROOT), "-W", "-n",
               "--keep-going"]
    environment = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    shutil.rmtree(ROOT / "_build", ignore_errors=True)
    done = subprocess.run(command, env=environment, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if done.returncode:
        sys.stdout.write(done.stdout)
        raise SystemExit(f"jupyter-book build failed (exit {done.returncode}); its output is above")


def parse_parameters(pairs):
    values = {}
    for pair in pairs:
        name, _, text = pair.partition("=")
        values[name] = yaml.safe_load(text)
    return values


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--execute-only", action="store_true", help="stage and run chapters, no HTML")
    parser.add_argument("--parameters", nargs="+", metavar=("NOTEBOOK", "NAME=VALUE"),
                        help="run only NOTEBOOK, with these papermill parameters")
    parser.add_argument("--fast", action="store_true",
                        help="run every chapter with its fast parameters (FAST in this script): a quick draft")
    parser.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                        help="chapters run side by side (default: %(default)s)")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    started_at = time.time()
    os.environ.setdefault("TETHERLIB_CACHE_DIR", str(CACHE))
    copy_assets()
    stage()
    selected = chapters()
    fast = fast_parameters() if args.fast else {}
    parameters = {}
    mode = "fast" if args.fast else "full"
    if args.parameters:
        selected = [ROOT / args.parameters[0]]
        parameters = parse_parameters(args.parameters[1:])
        mode = "custom"
    outcomes = run_chapters({notebook: {**fast.get(notebook, {}), **parameters} for notebook in selected},
                            mode, args.jobs, started_at)
    noisy = [f"{name}.ipynb (code cells {o['stderr']})" for name, o in outcomes.items() if o["stderr"]]
    if noisy:
        print("warning: stderr outputs (fix them at their source) in " + ", ".join(noisy), flush=True)
    failed = [name for name, o in outcomes.items() if o["error"]]
    if failed:
        print(f"book not built: {', '.join(failed)} failed", flush=True)
        return 1
    if args.execute_only:
        print(f"chapters run in {time.perf_counter() - started:.0f} s into {STAGING}")
        return 0
    build_html()
    if mode != "custom":
        _write_json(BUILT, dict(started=started_at, mode=mode, finished=time.time(),
                                seconds=time.time() - started_at))
    print(f"book built in {time.perf_counter() - started:.0f} s ({len(outcomes)} chapters, {args.jobs} at a time): "
          f"{ROOT / '_build' / 'html' / 'index.html'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
