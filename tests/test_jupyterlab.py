"""Chapter 05's explorer in a real JupyterLab, started by ``make lab`` from the project's environment.

The server runs on a free port of 127.0.0.1 with a temporary root folder, configuration and token;
headless Chromium (Debian's, through playwright) opens a copy of chapter 05, runs it with the menu's
"Run All Cells", types a pair into the explorer, sets another from Python in a cell, and reads
back in the page and in the kernel: the pair exactly, AD and PFD as :func:`tetherlib.deployment_map`
gives them to the digits shown, and no console error; then it types a cell that hands the kernel a
0.5° grid, which only the kernel computes. The copy differs from the chapter only in a
coarser background map (``log_points``) and three cells appended at its end.
"""

import ast
import contextlib
import json
import os
import re
import time
from pathlib import Path

import pytest
from conftest import make_lab, page_with_errors, run_lab_cell

import tetherlib

pytestmark = [pytest.mark.browser]

ROOT = Path(__file__).resolve().parents[1]
CHAPTER = ROOT / "book" / "05_explorer.ipynb"
SHOTS = ROOT / "test-artifacts" / "browser"
TYPED = (2.02, 2.87)
FROM_PYTHON = (2.0231589, 2.8700001)   # what the log sliders of the old explorer could not hold
SET_CELL = f"view.lp0, view.tension = {FROM_PYTHON[0]!r}, {FROM_PYTHON[1]!r}"
READ_CELL = "view.lp0, view.tension, view.computed_for, view.current_ad, view.current_pfd"
PREFIX_CELL = "import sys\nsys.prefix"


def lab_copy(folder):
    """Chapter 05 with a 11 × 11 background map and the test's cells at the end, in ``folder``."""
    notebook = json.loads(CHAPTER.read_text())
    parameters = next(c for c in notebook["cells"] if "parameters" in c["metadata"].get("tags", []))
    source = "".join(parameters["source"])
    assert re.search(r"^log_points = \d+", source, re.M)
    parameters["source"] = re.sub(r"^log_points = \d+", "log_points = 11", source, flags=re.M)
    for k, text in enumerate((SET_CELL, READ_CELL, PREFIX_CELL)):
        notebook["cells"].append({"cell_type": "code", "execution_count": None, "id": f"lab-test-{k}",
                                  "metadata": {}, "outputs": [], "source": text})
    (folder / CHAPTER.name).write_text(json.dumps(notebook))


@contextlib.contextmanager
def jupyterlab(tmp_path):
    """``make lab`` on a temporary root folder; yields (base URL, token); stops the server on leaving."""
    root = tmp_path / "root"
    root.mkdir()
    lab_copy(root)
    # every cell in the page (no windowing), no news or update checks
    settings = {"@jupyterlab/notebook-extension/tracker": {"windowingMode": "none"},
                "@jupyterlab/apputils-extension/notification": {"fetchNews": "false", "checkForUpdates": False}}
    path = os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))
    with make_lab(root, tmp_path, settings, environment={"PYTHONPATH": path}) as (url, token, _):
        yield url, token


def code_cell(page, text):
    return page.locator(".jp-CodeCell", has=page.locator(".jp-InputArea-editor", has_text=text.splitlines()[0]))


def run_cell(page, text):
    """Run the code cell holding ``text`` (click into it, Shift+Enter); returns its output text."""
    cell = code_cell(page, text)
    run_lab_cell(page, cell)
    outputs = cell.locator(".jp-OutputArea-output")
    return outputs.last.text_content() if outputs.count() else ""


def edit_cell(page, text, code):
    """Replace the code of the cell holding ``text`` by ``code``, typed, and run it."""
    cell = code_cell(page, text)
    prompt = cell.locator(".jp-InputPrompt").element_handle()   # the cell's text is about to change
    before = prompt.text_content()
    cell.locator(".jp-InputArea-editor").click()
    page.keyboard.press("Control+A")
    page.keyboard.type(code)
    page.keyboard.press("Shift+Enter")
    page.wait_for_function("([p, before]) => { const t = p.textContent; return t !== before && !t.includes('*'); }",
                           arg=[prompt, before], timeout=20000)


def shown_pair(page, lp0, tension):
    page.wait_for_function("([lp0, tension]) => { const r = document.querySelector('.tetherlib-explorer');"
                           " const m = r && r.tetherlibLastMap; return m && m.lp0 === lp0 && m.tension === tension; }",
                           arg=[lp0, tension], timeout=20000)


def assert_readout(view, lp0, tension, step_deg):
    expected = tetherlib.deployment_map(lp0, tension, step_deg)
    assert view.locator(".tl-ad").text_content() == f"AD = {expected.average_deployment:.2f} %"
    assert view.locator(".tl-pfd").text_content() == f"PFD = {expected.full_deployment:.2f} %"
    return expected


def test_the_explorer_in_jupyterlab(browser, tmp_path):
    started = time.monotonic()
    phases = {}
    def phase(name):
        phases[name] = time.monotonic() - started - sum(phases.values())
    with jupyterlab(tmp_path) as (url, token), page_with_errors(browser) as (page, errors):
        phase("server")
        try:
            page.goto(f"{url}lab/tree/{CHAPTER.name}?token={token}")
            page.wait_for_selector(".jp-Notebook .jp-CodeCell", timeout=60000)
            phase("page")
            # the notebook's kernel (its kernelspec: python3) has started and is idle
            page.locator(".jp-StatusBar-Item", has_text=re.compile(r"Python 3 \(ipykernel\) \| Idle")).wait_for(
                timeout=60000)
            phase("kernel")
            page.locator(".lm-MenuBar-itemLabel", has_text=re.compile("^Run$")).click()
            page.locator(".lm-Menu-itemLabel", has_text=re.compile("^Run All Cells$")).click()
            page.wait_for_function("() => { const r = document.querySelector('.tetherlib-explorer');"
                                   " return r && r.tetherlibLastMap; }", timeout=120000)
            phase("run all")
            view = page.locator(".tetherlib-explorer")
            assert view.count() == 1, "one explorer"
            assert "VBox(" not in page.content() and "MapView object" not in page.content()
            step_deg = page.evaluate("() => document.querySelector('.tetherlib-explorer').tetherlibLastMap.stepDeg")
            # the kernel is the project's environment
            code_cell(page, PREFIX_CELL).locator(".jp-OutputArea-output").wait_for(timeout=20000)
            prefix = ast.literal_eval(code_cell(page, PREFIX_CELL).locator(".jp-OutputArea-output").text_content())
            assert os.path.realpath(prefix) == os.path.realpath(ROOT / ".venv")

            # a typed pair is the pair computed and shown
            boxes = view.locator("input[type=number]")
            for box, value in zip((boxes.nth(0), boxes.nth(1)), TYPED):
                box.fill(str(value))
                box.dispatch_event("change")
            shown_pair(page, *TYPED)
            assert_readout(view, *TYPED, step_deg)
            # computed in the page over Web Workers made from anywidget's blob-URL module
            assert page.evaluate("() => document.querySelector('.tetherlib-explorer').tetherlibLastMap.workers") >= 1
            lp0, tension, computed_for, ad, pfd = ast.literal_eval(run_cell(page, READ_CELL))
            expected = tetherlib.deployment_map(*TYPED, step_deg)
            assert (lp0, tension) == TYPED and (computed_for["lp0"], computed_for["tension"]) == TYPED
            assert ad == pytest.approx(expected.average_deployment, abs=1e-9) and pfd == expected.full_deployment

            # a pair set from Python: the page redraws at exactly that pair and does not send it back rounded
            run_cell(page, SET_CELL)
            shown_pair(page, *FROM_PYTHON)
            assert [boxes.nth(0).input_value(), boxes.nth(1).input_value()] == [repr(v) for v in FROM_PYTHON]
            assert_readout(view, *FROM_PYTHON, step_deg)
            lp0, tension, computed_for, ad, pfd = ast.literal_eval(run_cell(page, READ_CELL))
            expected = tetherlib.deployment_map(*FROM_PYTHON, step_deg)
            assert (lp0, tension) == FROM_PYTHON and (computed_for["lp0"], computed_for["tension"]) == FROM_PYTHON
            assert ad == pytest.approx(expected.average_deployment, abs=1e-9) and pfd == expected.full_deployment

            # what only the kernel computes: a 0.5° grid, by tetherlib.deployment_map, drawn by the page
            edit_cell(page, READ_CELL, 'view.engine, view.step_deg = "kernel", 0.5')
            page.wait_for_function("() => { const m = document.querySelector('.tetherlib-explorer').tetherlibLastMap;"
                                   " return m.by === 'kernel' && m.n === 361; }", timeout=30000)
            assert view.locator(".tl-point").text_content().startswith("computed by the kernel")
            assert_readout(view, *FROM_PYTHON, 0.5)
            assert page.locator(".jp-OutputArea-output progress, .jp-OutputArea-output .widget-progress").count() == 0
            assert errors == [], errors
            phase("pairs")
            print("\nJupyterLab: " + ", ".join(f"{name} {seconds:.1f} s" for name, seconds in phases.items()))
        except Exception:
            SHOTS.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(SHOTS / "jupyterlab_failure.png"), full_page=True)
            raise
