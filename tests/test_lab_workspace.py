"""``make lab``'s working copy (tools/lab_workspace.py) and the chapters in a real JupyterLab.

The first tests check the working copy's rules on a small book of two notebooks, the pre-save hook, the
ignore rules and tools/jupyterlab's glue formatting against myst-nb's.  The browser tests then run a real
``make lab`` on a workspace inside ``lab/`` (git-ignored, as ``make lab``'s own), open chapter 01 and the
explorer in headless Chromium, run both with "Run All Cells", let autosave write them, and check: the
chapters render as the book does (no raw directive, glue or fence line; every glued value filled in as
myst-nb formats it; tables and figures numbered once each; no unresolved reference), no news pop-up,
no dead widget after a kernel restart and a reload, ``git status`` as it was before and the book's
notebooks still stored without outputs (``tests/test_book.py``'s check, run as ``make test`` runs it).
The explorer's copy has a coarser background map (``log_points``) and one cell appended that sets a pair
with ``view.set`` and compares what it reads back, in the same cell, with :func:`tetherlib.deployment_map`.
"""

import hashlib
import json
import re
import secrets
import shutil
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from conftest import make_lab, page_with_errors, run_lab_cell

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import lab_workspace  # noqa: E402  (tools/, not a package)

sys.path.pop(0)

EXTENSION = ROOT / "tools" / "jupyterlab" / "labextensions" / "tetherlib-book" / "static" / "remoteEntry.js"
SHOTS = ROOT / "test-artifacts" / "browser"
PAIR = (2.0231589, 2.8700001)
READ_BACK = ("import numpy as _np\nimport tetherlib\n"
             f"view.set({PAIR[0]!r}, {PAIR[1]!r})\n"
             f"_expected = tetherlib.deployment_map({PAIR[0]!r}, {PAIR[1]!r}, view.step_deg)\n"
             "print('read back', (view.current_ad == _expected.average_deployment,\n"
             "                    view.current_pfd == _expected.full_deployment,\n"
             "                    bool(_np.array_equal(view.final_length, _expected.final_length)),\n"
             "                    bool(_np.array_equal(view.outcome, _expected.outcome))))")
RAW = re.compile(r"^\s*(\{table\}|:::|```\{|~~~\{)|\{glue[:}]", re.M)
"""A line of MyST that was not rendered: a directive's fence, or a glue role anywhere."""


def notebook(*sources):
    cells = [{"cell_type": kind, "id": f"c{k}", "metadata": {}, "source": text,
              **({"outputs": [], "execution_count": None} if kind == "code" else {})}
             for k, (kind, text) in enumerate(sources)]
    return json.dumps({"cells": cells, "metadata": {}, "nbformat": 4, "nbformat_minor": 5}, indent=1) + "\n"


@pytest.fixture
def small_book(tmp_path, monkeypatch):
    book = tmp_path / "book"
    book.mkdir()
    (book / "01_a.ipynb").write_text(notebook(("markdown", "# A"), ("code", "x = 1")))
    (book / "02_b.ipynb").write_text(notebook(("markdown", "# B"), ("code", "y = 2")))
    monkeypatch.setattr(lab_workspace, "BOOK", book)
    return book


def saved_with_outputs(path):
    """The copy as JupyterLab saves it after a run: outputs, counts, kernel metadata, sources as lists."""
    data = json.loads(path.read_text())
    for cell in data["cells"]:
        cell["source"] = cell["source"].splitlines(True)
        if cell["cell_type"] == "code":
            cell["execution_count"] = 1
            cell["outputs"] = [{"output_type": "stream", "name": "stdout", "text": ["1\n"]}]
    data["metadata"]["kernelspec"] = {"name": "python3", "display_name": "Python 3 (ipykernel)", "language": "python"}
    path.write_text(json.dumps(data))


def edit(path, text):
    data = json.loads(path.read_text())
    data["cells"][1]["source"] = text
    path.write_text(json.dumps(data))


def test_the_working_copy_keeps_a_readers_edits(small_book, tmp_path):
    """prepare copies what is missing, replaces an unedited copy of a changed chapter, keeps an edited one
    (outputs and metadata are not edits); refresh replaces an edited copy only when told yes, keeping it."""
    workspace = tmp_path / "lab"
    said = []
    assert lab_workspace.prepare(workspace, out=said.append) == {"01_a.ipynb": "copied", "02_b.ipynb": "copied"}
    assert (workspace / "01_a.ipynb").read_bytes() == (small_book / "01_a.ipynb").read_bytes()
    assert (workspace / "README.md").exists() and said
    assert lab_workspace.prepare(workspace, out=said.append) == {}

    saved_with_outputs(workspace / "01_a.ipynb")           # run and saved: not an edit
    edit(workspace / "02_b.ipynb", "y = 3  # mine")          # an edit
    assert lab_workspace.prepare(workspace, out=said.append) == {}
    for name in ("01_a.ipynb", "02_b.ipynb"):               # the book changes both
        edit(small_book / name, "z = 0")
    said.clear()
    assert lab_workspace.prepare(workspace, out=said.append) == {"01_a.ipynb": "updated", "02_b.ipynb": "kept"}
    assert "z = 0" in (workspace / "01_a.ipynb").read_text() and "mine" in (workspace / "02_b.ipynb").read_text()
    assert any("02_b.ipynb: your edits kept" in line for line in said)

    asked = []
    done = lab_workspace.refresh(workspace, ["02_b"], ask=lambda q: asked.append(q) or False, out=said.append)
    assert done == {"02_b.ipynb": "kept"} and len(asked) == 1 and "mine" in (workspace / "02_b.ipynb").read_text()
    done = lab_workspace.refresh(workspace, [], ask=lambda q: True, out=said.append)
    assert done == {"01_a.ipynb": "replaced", "02_b.ipynb": "replaced"}
    assert (workspace / "02_b.ipynb").read_bytes() == (small_book / "02_b.ipynb").read_bytes()
    kept = list((workspace / lab_workspace.REPLACED).glob("02_b-*.ipynb"))
    assert len(kept) == 1 and "mine" in kept[0].read_text()

    (workspace / "01_a.ipynb").unlink()                      # deleted: back afresh
    assert lab_workspace.prepare(workspace, out=said.append) == {"01_a.ipynb": "copied"}
    (workspace / "02_b.ipynb").unlink()
    (workspace / "02_b.ipynb").write_text(notebook(("markdown", "# mine")))
    (workspace / lab_workspace.RECORD).unlink()              # files it did not make count as edited
    said.clear()
    assert lab_workspace.prepare(workspace, out=said.append) == {"01_a.ipynb": "foreign", "02_b.ipynb": "foreign"}
    assert "mine" in (workspace / "02_b.ipynb").read_text() and any("not a copy make lab made" in x for x in said)
    (workspace / lab_workspace.RECORD).unlink()
    assert lab_workspace.refresh(workspace, ["02_b.ipynb"], ask=lambda q: False, out=said.append) == {
        "02_b.ipynb": "kept"}
    with pytest.raises(SystemExit, match="not a chapter"):
        lab_workspace.refresh(workspace, ["03_c"], ask=lambda q: False, out=said.append)


def test_widgets_are_saved_as_a_note_without_state():
    view = {"output_type": "display_data", "metadata": {},
            "data": {"text/plain": "MapView()", lab_workspace.WIDGET_VIEW: {"model_id": "abc", "version_major": 2}}}
    figure = {"output_type": "display_data", "metadata": {}, "data": {"image/png": "iVBOR", "text/plain": "<Figure>"}}
    model = {"type": "notebook", "content": {
        "metadata": {"widgets": {"application/vnd.jupyter.widget-state+json": {"state": {}}}},
        "cells": [{"cell_type": "code", "outputs": [view, figure]}, {"cell_type": "markdown", "source": "x"}]}}
    lab_workspace.without_widget_state(model=model, path="05_explorer.ipynb", contents_manager=None)
    assert "widgets" not in model["content"]["metadata"]
    outputs = model["content"]["cells"][0]["outputs"]
    assert outputs[0]["data"] == {"text/plain": lab_workspace.WIDGET_NOTE}
    assert outputs[1] == {"output_type": "display_data", "metadata": {},
                          "data": {"image/png": "iVBOR", "text/plain": "<Figure>"}}
    lab_workspace.without_widget_state(model={"type": "file", "content": "text"}, path="a.txt", contents_manager=None)


def test_git_ignores_the_working_copy_and_checkpoints():
    paths = ["lab/05_explorer.ipynb", "lab/.replaced/05_explorer-1.ipynb", "book/.ipynb_checkpoints/01_model-checkpoint.ipynb",
             ".ipynb_checkpoints/x.ipynb", "docs/.ipynb_checkpoints/book-checkpoint.md"]
    found = subprocess.run(["git", "check-ignore", *paths], cwd=ROOT, capture_output=True, text=True)
    assert found.stdout.split() == paths
    assert subprocess.run(["git", "check-ignore", "-q", "book/05_explorer.ipynb"], cwd=ROOT).returncode == 1


def test_glue_is_formatted_as_myst_nb_formats_it():
    """tools/jupyterlab's formatter against myst-nb's format_plain_text, on every format the chapters use
    and the cases where rounding is hard (ties of the exact binary value, carries, signed zeros)."""
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed (make test installs npm's packages with it)")
    from myst_nb.core.variables import format_plain_text

    specs = {"", ".0e", ".1e", ".2e", ".0f", ".1f", ".2f", ".3f", ".4f", "+.0f", "+.2f", "+.3f", "+.4f", ",.0f",
             ".0%", ".1%", ".2g", ".3g", "g", ".1f"}
    for path in (ROOT / "book").glob("*.ipynb"):
        specs |= set(re.findall(r"\{glue:text\}`[^`:]+:([^`]*)`", path.read_text()))
    values = ["0.125", "0.375", "2.5", "-0.0", "0.0", "-0.0001", "9.99", "9.995", "99.95", "1e-13", "1.5e-13",
              "0.00012345", "123456789.0", "1234567.891", "5e-324", "1.7976931348623157e+308", "0.1", "12", "-7",
              "77.05614", "16.581446311176", "0.9999999999999999", "1e+16", "inf", "-inf", "nan", "'case B'", "'x'", "True"]
    cases = [[value, spec] for value in values for spec in sorted(specs)
             if not (value.startswith("'") and spec) and not (value == "True" and spec)]
    script = ("global.window = {}; require(process.argv[1]); const f = window._JUPYTERLAB['tetherlib-book'].internals"
              ".formatGlued; process.stdout.write(JSON.stringify(JSON.parse(process.argv[2]).map(c => f(c[0], c[1]))));")
    result = subprocess.run([node, "-e", script, str(EXTENSION), json.dumps(cases)], capture_output=True, text=True,
                            check=True)
    got = json.loads(result.stdout)
    expected = [format_plain_text(value, spec) for value, spec in cases]
    wrong = [(case, g, e) for case, g, e in zip(cases, got, expected) if g != e]
    assert not wrong, wrong[:10]


# ---- the real JupyterLab ---------------------------------------------------------------------------------------

def git_state():
    status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=ROOT, capture_output=True,
                            text=True, check=True).stdout
    book = {path.name: hashlib.sha256(path.read_bytes()).hexdigest() for path in sorted((ROOT / "book").glob("*.ipynb"))}
    return status, book


def explorer_copy(workspace):
    """The reader's edit the test makes: a coarser background map and the read-back cell at the end."""
    path = workspace / "05_explorer.ipynb"
    data = json.loads(path.read_text())
    parameters = next(c for c in data["cells"] if "parameters" in c["metadata"].get("tags", []))
    source = "".join(parameters["source"])
    assert re.search(r"^log_points = \d+", source, re.M)
    parameters["source"] = re.sub(r"^log_points = \d+", "log_points = 11", source, flags=re.M)
    data["cells"].append({"cell_type": "code", "execution_count": None, "id": "lab-test-read-back", "metadata": {},
                          "outputs": [], "source": READ_BACK})
    path.write_text(json.dumps(data, indent=1))


@pytest.fixture(scope="module")
def lab(browser, tmp_path_factory):
    """``make lab`` on ``lab/.pytest-<hex>`` (made like ``lab/``, then removed); yields a dict with the page."""
    tmp = tmp_path_factory.mktemp("lab")
    before = git_state()
    made_lab = not (ROOT / "lab").exists()
    workspace = ROOT / "lab" / f".pytest-{secrets.token_hex(4)}"
    lab_workspace.prepare(workspace, out=lambda line: None)
    explorer_copy(workspace)
    for name in ("01_model.ipynb", "05_explorer.ipynb"):
        (workspace / name).chmod(0o644)
    (workspace / "02_dimensional.ipynb").unlink()       # make lab copies it again
    settings = {"@jupyterlab/notebook-extension/tracker": {"windowingMode": "none"},
                "@jupyterlab/docmanager-extension/plugin": {"autosaveInterval": 3}}
    try:
        with make_lab(workspace, tmp, settings, [f"LAB_WORKSPACES={tmp / 'workspaces'}"],
                      start_timeout_s=60) as (url, token, log_path), page_with_errors(browser) as (page, errors):
            yield dict(page=page, url=url, token=token, workspace=workspace, before=before, errors=errors,
                       log=log_path)
    finally:
        shutil.rmtree(workspace, ignore_errors=True)
        if made_lab:
            shutil.rmtree(ROOT / "lab", ignore_errors=True)


def open_and_run_all(lab, name, done, timeout_s):
    page = lab["page"]
    page.goto(f"{lab['url']}lab/tree/{name}?reset&token={lab['token']}")
    page.wait_for_selector(".jp-NotebookPanel:not(.lm-mod-hidden) .jp-Notebook .jp-Cell", timeout=60000)
    page.locator(".jp-StatusBar-Item", has_text=re.compile(r"Python 3 \(ipykernel\) \| Idle")).wait_for(timeout=60000)
    page.locator(".lm-MenuBar-itemLabel", has_text=re.compile("^Run$")).click()
    page.locator(".lm-Menu-itemLabel", has_text=re.compile("^Run All Cells$")).click()
    page.wait_for_function(done, timeout=timeout_s * 1000)


ALL_RUN = ("() => { const p = [...document.querySelectorAll('.jp-NotebookPanel:not(.lm-mod-hidden) .jp-CodeCell "
           ".jp-InputPrompt')].map(e => e.textContent); return p.length && p.every(t => /\\[\\d+\\]/.test(t)); }")


def rendered_text(page):
    return page.locator(".jp-NotebookPanel:not(.lm-mod-hidden) .jp-Notebook").evaluate(
        "n => [...n.querySelectorAll('.jp-MarkdownCell .myst, .jp-OutputArea-output')].map(e => e.innerText).join('\\n')")


def saved(path, condition, timeout_s=30):
    """The notebook autosave wrote, once ``condition`` holds for it."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            data = json.loads(path.read_text())
            if condition(data):
                return data
        except ValueError:
            pass
        if time.monotonic() > deadline:
            pytest.fail(f"autosave did not write {path.name} within {timeout_s} s")
        time.sleep(0.5)


def glued_values(data):
    """Every glue role's text as myst-nb formats it, from a saved notebook's own glue outputs."""
    from myst_nb.core.variables import format_plain_text

    values = {}
    for cell in data["cells"]:
        for output in cell.get("outputs", []):
            scrap = output.get("metadata", {}).get("scrapbook")
            if scrap:
                values[scrap["name"]] = "".join(output["data"][scrap.get("mime_prefix", "") + "text/plain"])
    shown = []
    for cell in data["cells"]:
        if cell["cell_type"] == "markdown":
            for body in re.findall(r"\{glue:text\}`([^`]+)`", "".join(cell["source"])):
                key, _, spec = body.rpartition(":") if ":" in body else (body, "", "")
                shown.append(format_plain_text(values[key], spec))
    return shown


def check_rendered_as_the_book(page, data, name):
    text = rendered_text(page)
    raw = [line for line in text.splitlines() if RAW.search(line)]
    assert not raw, f"{name}: raw MyST shown: {raw[:5]}"
    notebook = page.locator(".jp-NotebookPanel:not(.lm-mod-hidden) .jp-Notebook")
    shown = notebook.evaluate("n => [...n.querySelectorAll('.tl-glue')].map(e => e.textContent)")
    assert sorted(shown) == sorted(glued_values(data)), name
    assert notebook.locator(".tl-glue-pending, span[title='Cross Reference Not Found']").count() == 0, name
    numbers = notebook.evaluate("n => [...n.querySelectorAll(\"figcaption a[title^='Link to this'], "
                                ".tl-caption-number\")].map(e => e.textContent)")
    assert len(numbers) == len(set(numbers)), f"{name}: numbered twice: {numbers}"
    assert all(re.fullmatch(r"(Table|Fig\.)\xa0\d+\.\d+:", number) for number in numbers), numbers
    return numbers


@pytest.mark.slow
@pytest.mark.browser
def test_make_lab_works_on_a_copy_that_renders_as_the_book(lab):
    page, workspace = lab["page"], lab["workspace"]
    try:
        assert (workspace / "02_dimensional.ipynb").exists(), "make lab copies the chapters that have no copy"
        assert (workspace / lab_workspace.RECORD).exists()

        open_and_run_all(lab, "01_model.ipynb", ALL_RUN, 240)
        model = saved(workspace / "01_model.ipynb", lambda d: all(c.get("execution_count") for c in d["cells"]
                                                                     if c["cell_type"] == "code"))
        numbers = check_rendered_as_the_book(page, model, "01_model")
        assert "Table\xa01.1:" in numbers and "Fig.\xa01.1:" in numbers

        open_and_run_all(lab, "05_explorer.ipynb", "() => { const r = document.querySelector('.tetherlib-explorer');"
                         " return r && r.tetherlibLastMap; }", 240)
        page.wait_for_function(ALL_RUN.replace("p.every", "p.slice(0, -1).every"), timeout=60000)
        explorer = saved(workspace / "05_explorer.ipynb",
                         lambda d: any(lab_workspace.WIDGET_NOTE in json.dumps(c.get("outputs")) for c in d["cells"])
                         and all(c.get("execution_count") for c in d["cells"] if c["cell_type"] == "code"))
        assert "widgets" not in explorer["metadata"]
        assert lab_workspace.WIDGET_VIEW not in json.dumps(explorer)
        check_rendered_as_the_book(page, explorer, "05_explorer")
        assert page.get_by_text("official Jupyter news").count() == 0, "the news pop-up shows"

        # a kernel restart and a reload: the saved explorer shows the note, not a dead widget
        sessions = json.load(urllib.request.urlopen(f"{lab['url']}api/sessions?token={lab['token']}", timeout=10))
        for session in sessions:
            request = urllib.request.Request(f"{lab['url']}api/kernels/{session['kernel']['id']}/restart?token="
                                             f"{lab['token']}", method="POST", data=b"")
            urllib.request.urlopen(request, timeout=60)
        page.reload()
        page.get_by_text(lab_workspace.WIDGET_NOTE).first.wait_for(timeout=60000)
        assert "model not found" not in page.content() and "Error displaying widget" not in page.content()

        errors = [e for e in lab["errors"] if not e.startswith("Cross reference target was not found")]
        assert errors == [], errors
    except Exception:
        SHOTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(SHOTS / "lab_workspace_failure.png"), full_page=True)
        raise
    # nothing of it in the repository: git sees what it saw before, and the book's notebooks pass make test's check
    assert git_state() == lab["before"]
    check = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_book.py",
                            "-k", "stored_without_outputs_and_parameterised"], cwd=ROOT, capture_output=True, text=True)
    assert check.returncode == 0, check.stdout[-2000:]


@pytest.mark.slow
@pytest.mark.browser
def test_a_pair_set_from_python_reads_back_in_the_same_cell(lab):
    """The read-back cell (set, read, compare with ``==`` in one cell) as the first Run All saved it, under a
    second Run All after the kernel's restart, and run again on its own once the page has answered."""
    page = lab["page"]
    page.goto(f"{lab['url']}lab/tree/05_explorer.ipynb?token={lab['token']}")
    cell = page.locator(".jp-CodeCell", has=page.locator(".jp-InputArea-editor", has_text="import numpy as _np"))
    cell.wait_for(timeout=60000)
    shown = cell.locator(".jp-OutputArea").inner_text()
    assert "read back (True, True, True, True)" in shown, f"under Run All: {shown[-1500:]}"
    open_and_run_all(lab, "05_explorer.ipynb", ALL_RUN, 240)     # the kernel was restarted: run it again
    shown = cell.locator(".jp-OutputArea").inner_text()
    assert "read back (True, True, True, True)" in shown, f"under Run All again: {shown[-1500:]}"
    run_lab_cell(page, cell, timeout_ms=60000)
    shown = cell.locator(".jp-OutputArea").inner_text()
    assert shown.strip().endswith("read back (True, True, True, True)"), f"run again: {shown[-1500:]}"
