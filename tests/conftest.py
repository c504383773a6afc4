import contextlib
import json
import os
import pathlib
import secrets
import signal
import socket
import subprocess
import sys
import time
import urllib.request
import warnings

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
HTML = ROOT / "_build" / "html"
# The book's sweep cache, read before the tests isolate theirs: a draft built here shares it with
# `make book` (the Makefile exports it; tools/build_book.py defaults to the same folder).
BOOK_CACHE_DIR = os.environ.get("TETHERLIB_CACHE_DIR", str(ROOT / ".cache" / "tetherlib"))
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"]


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


def free_port():
    """A TCP port of 127.0.0.1 that is free now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def run_lab_cell(page, cell, timeout_ms=20000):
    """Run the JupyterLab code cell ``cell`` (a locator) as a reader does, a click into it and Shift+Enter, and wait
    until its prompt shows it ran."""
    prompt = cell.locator(".jp-InputPrompt")
    before = prompt.text_content()
    cell.locator(".jp-InputArea-editor").click()
    page.keyboard.press("Shift+Enter")
    page.wait_for_function("([p, before]) => { const t = p.textContent; return t !== before && !t.includes('*'); }",
                           arg=[prompt.element_handle(), before], timeout=timeout_ms)


@contextlib.contextmanager
def page_with_errors(browser, width=1280, height=1000):
    """A page of a new browser context, and the list its console errors and uncaught exceptions go to; the context
    is closed on leaving."""
    context = browser.new_context(viewport={"width": width, "height": height})
    try:
        page = context.new_page()
        errors = []
        page.on("console", lambda message: message.type == "error" and errors.append(message.text))
        page.on("pageerror", lambda error: errors.append(str(error)))
        yield page, errors
    finally:
        context.close()


@contextlib.contextmanager
def make_lab(root, tmp, settings, make_arguments=(), environment=None, start_timeout_s=30):
    """``make lab`` serving folder ``root`` as a reader starts it, JupyterLab's state kept under ``tmp``.

    ``settings``: {plugin id: values}, written as JupyterLab user settings; ``make_arguments``: more
    ``NAME=value`` for make; ``environment``: more environment variables.  Yields (base URL, token, log path);
    on leaving, make and the server it started are stopped (their process group, nothing else).
    """
    folder = tmp / "settings"
    for name, values in settings.items():
        path = folder / f"{name}.jupyterlab-settings"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(values))
    port, token = free_port(), secrets.token_hex(16)
    env = dict(os.environ, JUPYTER_CONFIG_DIR=str(tmp / "config"), JUPYTER_RUNTIME_DIR=str(tmp / "runtime"),
               JUPYTER_DATA_DIR=str(tmp / "data"), **(environment or {}))
    arguments = (f"--no-browser --ServerApp.ip=127.0.0.1 --port={port} --IdentityProvider.token={token} "
                 f"--LabApp.user_settings_dir={folder} --LabApp.extension_manager=readonly")
    log_path = tmp / "server.log"
    log = log_path.open("w")
    server = subprocess.Popen(["make", "-s", "--no-print-directory", "-o", ".venv/.installed-stamp", "lab",
                               f"LAB_ROOT={root}", *make_arguments, f"LAB_ARGS={arguments}"],
                              cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    url = f"http://127.0.0.1:{port}/"
    try:
        deadline = time.monotonic() + start_timeout_s
        while True:
            try:
                urllib.request.urlopen(f"{url}api/status?token={token}", timeout=1)
                break
            except OSError:
                if server.poll() is not None or time.monotonic() > deadline:
                    pytest.fail("make lab did not start:\n" + log_path.read_text()[-2000:])
                time.sleep(0.2)
        yield url, token, log_path
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        try:
            server.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(server.pid, signal.SIGKILL)
            server.wait()
        log.close()


# The built book served on 127.0.0.1 and one headless Chromium, shared by every browser test module
# (tests/test_browser.py, tests/test_explorer_browser.py): playwright's sync API runs one instance per thread.
@contextlib.contextmanager
def serve_directory(directory):
    """``directory`` served over HTTP on a free port of 127.0.0.1; yields the base URL."""
    port = free_port()
    server = subprocess.Popen([sys.executable, "-m", "http.server", str(port), "--bind", "127.0.0.1",
                               "--directory", str(directory)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}/"
    try:
        for _ in range(100):
            try:
                urllib.request.urlopen(url, timeout=1)
                break
            except OSError:
                time.sleep(0.1)
        yield url
    finally:
        server.terminate()
        server.wait(timeout=10)


def build_book_module():
    """tools/build_book.py as a module (``tools`` is on pytest's ``pythonpath``, pyproject.toml)."""
    import build_book

    return build_book


@pytest.fixture(scope="session")
def book_build(pytestconfig):
    """The build the book tests check, never a second full one: what `make book` (or a draft) last built
    if it is newer than every source of the book, else a draft at the fast parameters built now
    (``tools/build_book.py --fast``, a few minutes, with the book's cache).

    A dict (``tools/build_book.py`` :func:`fresh_build`): ``mode``, ``chapters`` (each chapter's outcome),
    ``html`` (``_build/html`` complete).  ``TETHERLIB_REUSE_BOOK=1`` takes ``_build/html`` as it is,
    however old, and leaves the chapters to ``tests/test_book.py`` (``chapters`` empty).
    """
    if os.environ.get("TETHERLIB_REUSE_BOOK") == "1" and (HTML / "index.html").exists():
        return dict(mode="reused", chapters={}, html=True)
    tool = build_book_module()
    found = tool.fresh_build()
    if found is None or not (found["html"] or any(o["error"] for o in found["chapters"].values())):
        environment = dict(os.environ, TETHERLIB_CACHE_DIR=BOOK_CACHE_DIR)
        capture = pytestconfig.pluginmanager.getplugin("capturemanager")
        with capture.global_and_fixture_disabled():  # the reader sees why the tests pause, chapter by chapter
            print("\nno book newer than its sources (`make book` builds one): building a draft at the chapters' "
                  "fast parameters", flush=True)
            subprocess.run([sys.executable, str(ROOT / "tools" / "build_book.py"), "--fast"], cwd=ROOT,
                           env=environment)
        found = tool.fresh_build()
        if found is None:
            pytest.fail("tools/build_book.py --fast did not run the chapters (its output is above)")
    return found


@pytest.fixture(scope="session")
def site(book_build):
    if not book_build["html"]:
        failed = [name for name, outcome in book_build["chapters"].items() if outcome["error"]]
        pytest.fail(f"the book did not build (failed chapters: {', '.join(failed) or 'none; see the output above'})")
    with serve_directory(HTML) as url:
        yield url


@pytest.fixture(scope="session")
def browser():
    if not pathlib.Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium (make test does)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        instance = playwright.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield instance
        instance.close()


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    """A fresh, empty sweep cache folder for one test (TETHERLIB_CACHE_DIR points at it)."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("TETHERLIB_CACHE_DIR", str(folder))
    return folder


def cli_in_this_process(args, capsys):
    """``tetherlib args`` through :func:`tetherlib.cli.main`, the code ``python -m tetherlib`` runs, without a fresh
    interpreter and numba's cache load: (exit status, stdout, stderr).  Warnings are shown as a fresh
    interpreter shows them (deprecations hidden), so that one printed on stderr counts as an extra line."""
    from tetherlib import cli

    capsys.readouterr()
    with warnings.catch_warnings():
        warnings.resetwarnings()
        for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
            warnings.simplefilter("ignore", category)
        try:
            status = cli.main(list(args))
        except SystemExit as error:  # argparse's own errors
            status = error.code
    out = capsys.readouterr()
    return status, out.out, out.err


def assert_every_entry_point_refuses(call, options, message):
    """``options`` given to the entry point ``call`` ("map", "trajectory", "sweep", "attitudes") is a one-line
    ``ValueError`` matching ``message``."""
    import tetherlib

    calls = {
        "map": lambda: tetherlib.deployment_map(1.0, 1.0, step_deg=30, **options),
        "trajectory": lambda: tetherlib.trajectory(1.0, 1.0, 0.0, 0.0, **options),
        "sweep": lambda: tetherlib.sweep([1.0], [1.0], step_deg=30, progress=False, cache=False, **options),
        "attitudes": lambda: tetherlib.deploy_attitudes(1.0, 1.0, [0.0], [0.0], **options),
    }
    with pytest.raises(ValueError, match=message) as error:
        calls[call]()
    assert "\n" not in str(error.value)
