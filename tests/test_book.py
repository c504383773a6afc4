"""The book's chapters: stored without outputs, runnable by papermill with fast parameters, bad parameters fail early."""

import json
import os
import pathlib
import subprocess
import sys

import pytest
import yaml
from build_book import FAST  # tools/build_book.py (pytest's pythonpath)
from conftest import build_book_module

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_progress_bars_follow_the_environment(monkeypatch):
    """The book's build switches tqdm bars off through the environment (tools/build_book.py)."""
    from tetherlib.sweeps import show_progress

    for name in ("TETHERLIB_PROGRESS", "TQDM_DISABLE"):
        monkeypatch.delenv(name, raising=False)
    assert show_progress(True) and not show_progress(False)
    monkeypatch.setenv("TETHERLIB_PROGRESS", "0")
    assert not show_progress(True)
    monkeypatch.delenv("TETHERLIB_PROGRESS")
    monkeypatch.setenv("TQDM_DISABLE", "1")
    assert not show_progress(True)


def test_chapter_kernels_import_the_studies_from_the_book(tmp_path, monkeypatch):
    """The chapters' kernels find ``studies`` in book/studies itself, whatever their working directory
    (tools/build_book.py ``kernel_environment``), and a worker that runs several chapters adds it once."""
    build_book = build_book_module()
    monkeypatch.setenv("PYTHONPATH", "/elsewhere")
    environment = build_book.kernel_environment()
    assert environment["PYTHONPATH"].split(os.pathsep) == [str(ROOT / "book"), "/elsewhere"]
    assert environment["TQDM_DISABLE"] == "1" and environment["TETHERLIB_PROGRESS"] == "0"
    monkeypatch.setenv("PYTHONPATH", environment["PYTHONPATH"])
    assert build_book.kernel_environment() == environment
    found = subprocess.run([sys.executable, "-c", "import studies; print(studies.__file__)"], cwd=tmp_path,
                           env=dict(os.environ, **environment), capture_output=True, text=True, check=True)
    assert found.stdout.strip() == str(ROOT / "book" / "studies" / "__init__.py")


def test_build_collapses_code_and_moves_the_parameters_to_the_end(tmp_path, monkeypatch):
    """Every code cell of a staged chapter is tagged hide-input, except cells that already carry a
    remove-*/hide-* tag; the parameters cells go to the end, hidden (hide-cell; papermill's injected
    cell remove-cell), after the "Reproduce this chapter" block; stderr outputs are reported."""
    import nbformat

    build_book = build_book_module()
    cells = [nbformat.v4.new_markdown_cell("# Title"),
             nbformat.v4.new_code_cell("x = 1  # the x", metadata={"tags": ["parameters"]}),
             nbformat.v4.new_code_cell("x = 2", metadata={"tags": ["injected-parameters"]}),
             nbformat.v4.new_code_cell("y = 2"),
             nbformat.v4.new_code_cell("z = 3", metadata={"tags": ["remove-input"]}),
             nbformat.v4.new_code_cell("w = 4", outputs=[nbformat.v4.new_output("stream", name="stderr", text="!")])]
    monkeypatch.setattr(build_book, "ROOT", tmp_path)  # the chapter's source, outside the real book/
    source = tmp_path / "book" / "chapter.ipynb"
    source.parent.mkdir()
    path = tmp_path / "chapter.ipynb"
    notebook = nbformat.v4.new_notebook(cells=cells)
    nbformat.write(notebook, str(path))
    kernel = {"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}}
    nbformat.write(nbformat.v4.new_notebook(cells=cells[:2], metadata=kernel), str(source))
    build_book.add_launch_hint(source, path)
    assert build_book.collapse_code(path) == [5]
    staged = nbformat.read(str(path), as_version=4).cells
    assert [c.source[:5] for c in staged] == ["# Tit", "y = 2", "z = 3", "w = 4", "::::{", "x = 1", "x = 2"]
    assert [c.metadata.get("tags", []) for c in staged if c.cell_type == "code"] == [
        ["hide-input"], ["remove-input"], ["hide-input"], ["parameters", "hide-cell"],
        ["injected-parameters", "remove-cell"]]
    reproduce = staged[4].source
    assert reproduce.startswith("::::{dropdown} Reproduce this chapter")
    assert "-p x 1" in reproduce and "| `x` | `1` | `2` | the x |" in reproduce


def test_a_build_is_fresh_only_while_no_source_is_newer(tmp_path, monkeypatch):
    """tools/build_book.py ``fresh_build``: the staged chapters and the HTML count only while every source
    is older than the build's start; each on its own."""
    import os

    build_book = build_book_module()
    source = tmp_path / "chapter.ipynb"
    source.write_text("{}")
    os.utime(source, (1000.0, 1000.0))
    monkeypatch.setattr(build_book, "sources", lambda: [source])
    monkeypatch.setattr(build_book, "ROOT", tmp_path)
    monkeypatch.setattr(build_book, "EXECUTED", tmp_path / "executed.json")
    monkeypatch.setattr(build_book, "BUILT", tmp_path / "built.json")
    assert build_book.fresh_build() is None
    chapters = {"book/01_model": {"error": None, "seconds": 1.0, "stderr": [], "parameters": {}}}
    build_book._write_json(build_book.EXECUTED, dict(started=2000.0, mode="fast", chapters=chapters))
    assert build_book.fresh_build() == dict(mode="fast", html=False, chapters=chapters)
    build_book._write_json(build_book.BUILT, dict(started=2000.0, mode="fast"))
    assert build_book.fresh_build()["html"] is False  # no index.html
    (tmp_path / "_build" / "html").mkdir(parents=True)
    (tmp_path / "_build" / "html" / "index.html").write_text("")
    assert build_book.fresh_build() == dict(mode="fast", html=True, chapters=chapters)
    build_book._write_json(build_book.EXECUTED, dict(started=3000.0, mode="custom", chapters={}))
    assert build_book.fresh_build() == dict(mode="fast", html=True, chapters={})  # a one-chapter run since
    os.utime(source, (2500.0, 2500.0))  # a source edited after the build started
    assert build_book.fresh_build() is None


def toc_notebooks():
    toc = yaml.safe_load((ROOT / "_toc.yml").read_text())
    entries = [toc["root"]] + [c["file"] for part in toc.get("parts", []) for c in part["chapters"]]
    return [e for e in entries if (ROOT / f"{e}.ipynb").exists()]


NOTEBOOKS = toc_notebooks()


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_stored_without_outputs_and_parameterised(name):
    notebook = json.loads((ROOT / f"{name}.ipynb").read_text())
    code = [c for c in notebook["cells"] if c["cell_type"] == "code"]
    assert all(not c.get("outputs") and c.get("execution_count") is None for c in code)
    tags = [c.get("metadata", {}).get("tags", []) for c in code]
    assert "parameters" in tags[0], "the first code cell must be tagged 'parameters'"
    assert "check_parameters(" in "".join(code[1]["source"]), "the second code cell must validate the parameters"


def test_every_chapter_has_fast_parameters():
    assert set(NOTEBOOKS) - {"book/intro"} <= set(FAST)


def _run(name, parameters, tmp_path):
    import papermill

    return papermill.execute_notebook(str(ROOT / f"{name}.ipynb"), str(tmp_path / "out.ipynb"),
                                      parameters=parameters, kernel_name="python3",
                                      cwd=str(ROOT / "book"), progress_bar=False)


def executed_errors(path):
    """Error outputs and papermill's failure marks in an executed notebook (empty when it ran cleanly)."""
    notebook = json.loads(pathlib.Path(path).read_text())
    found = []
    if notebook.get("metadata", {}).get("papermill", {}).get("exception"):
        found.append("papermill recorded an exception")
    for index, cell in enumerate(notebook["cells"]):
        for output in cell.get("outputs", []):
            if output.get("output_type") == "error":
                found.append(f"cell {index}: {output.get('ename')}: {output.get('evalue')}")
        status = cell.get("metadata", {}).get("papermill", {}).get("status")
        if cell["cell_type"] == "code" and status not in (None, "completed"):
            found.append(f"cell {index}: papermill status {status}")
    return found


@pytest.mark.book
@pytest.mark.parametrize("name", sorted(FAST))
def test_chapter_runs_with_fast_parameters(name, book_build, tmp_path):
    """Every chapter runs through papermill without an error.

    Checked in the build the book tests use (tests/conftest.py ``book_build``: `make book`'s when it is
    newer than every source, at the full parameters, else a draft at these fast ones), so no chapter runs
    twice; a chapter that build did not run runs here with its fast parameters.
    """
    outcome = book_build["chapters"].get(name)
    if outcome is None:
        _run(name, FAST[name], tmp_path)
        assert executed_errors(tmp_path / "out.ipynb") == []
        return
    assert outcome["error"] is None, f"{name} failed in the {book_build['mode']} build: {outcome['error']}"
    if book_build["mode"] == "fast":
        assert outcome["parameters"] == FAST[name]
    staged = ROOT / "_staging" / f"{name}.ipynb"
    assert executed_errors(staged) == []
    code = [c for c in json.loads(staged.read_text())["cells"] if c["cell_type"] == "code" and "".join(c["source"]).strip()]
    assert code and all(c.get("execution_count") for c in code), f"{name}: a code cell did not run"


def test_executed_errors_finds_a_failed_cell(tmp_path):
    """The check above can fail: an error output and papermill's marks are reported."""
    import nbformat

    good = nbformat.v4.new_code_cell("x = 1", execution_count=1, metadata={"papermill": {"status": "completed"}})
    bad = nbformat.v4.new_code_cell("1 / 0", execution_count=2, metadata={"papermill": {"status": "failed"}},
                                    outputs=[nbformat.v4.new_output("error", ename="ZeroDivisionError",
                                                                    evalue="division by zero", traceback=[])])
    path = tmp_path / "executed.ipynb"
    nbformat.write(nbformat.v4.new_notebook(cells=[good]), str(path))
    assert executed_errors(path) == []
    nbformat.write(nbformat.v4.new_notebook(cells=[good, bad], metadata={"papermill": {"exception": True}}), str(path))
    assert executed_errors(path) == ["papermill recorded an exception", "cell 1: ZeroDivisionError: division by zero",
                                     "cell 1: papermill status failed"]


@pytest.mark.book
def test_bad_parameter_fails_in_the_first_cell(tmp_path):
    import papermill

    with pytest.raises(papermill.PapermillExecutionError) as error:
        _run("book/02_dimensional", {**FAST["book/02_dimensional"], "altitude_km": -100.0}, tmp_path)
    assert error.value.ename == "ValueError"
    assert error.value.evalue == "altitude_km must be in [0, inf), got -100.0"
    executed = json.loads((tmp_path / "out.ipynb").read_text())
    code = [c for c in executed["cells"] if c["cell_type"] == "code"]
    failing = [i for i, c in enumerate(code) if any(o.get("output_type") == "error" for o in c.get("outputs", []))]
    # cells: parameters, injected parameters, then the check: the first computing cell fails.
    assert failing == [2]


def _simulate(build_book, expected, workers=2):
    """The build's list schedule (build_book.next_chapter) on ``workers``, with each chapter taking its
    expected time: {name: (start, end)}."""
    pending, running, spans, clock = set(expected), {}, {}, 0.0
    while pending or running:
        while len(running) < workers and (name := build_book.next_chapter(pending, set(running), expected)):
            pending.discard(name)
            running[name] = clock + expected[name]
            spans[name] = (clock, running[name])
        clock = min(running.values())
        for name in [n for n, end in running.items() if end == clock]:
            del running[name]
    return spans


def test_the_longest_chapters_start_first_and_reusers_after_what_they_reuse():
    """tools/build_book.py starts chapters longest first (by the clean-clone table when no build has been
    recorded) and a chapter that reuses another's cached results only once that one has finished, so
    nothing is computed twice side by side; on two workers the schedule is within 10 % of the bound
    max(half the total, the longest chain)."""
    build_book = build_book_module()
    expected = {name: float(build_book.EXPECTED_SECONDS.get(name, build_book.UNKNOWN_SECONDS))
                for name in NOTEBOOKS}
    spans = _simulate(build_book, expected)
    assert set(spans) == set(NOTEBOOKS)
    first = sorted(spans, key=lambda name: (spans[name][0], name))
    assert {"book/13_massive_tether", "book/07_convergence", "book/11_gravity"} <= set(first[:4])
    for name, before in build_book.AFTER.items():
        for other in before:
            assert spans[other][1] <= spans[name][0], f"{name} started before {other} had finished"
    makespan = max(end for _, end in spans.values())
    assert makespan <= 1.1 * max(sum(expected.values()) / 2, max(expected.values()))
    flipped = dict(expected, **{"book/figure_index": 1000.0})  # a recorded time overrides the table's
    assert _simulate(build_book, flipped)["book/figure_index"][0] == 0.0


def test_book_kernel_command_swaps_only_the_ipykernel_launcher():
    build_book = build_book_module()
    launcher = str(ROOT / "tools" / "book_kernel.py")
    assert build_book.book_kernel_command(["python", "-m", "ipykernel_launcher", "-f", "c.json"]) == [
        "python", launcher, "-f", "c.json"]
    assert build_book.book_kernel_command(["julia", "-i", "k.jl", "c.json"]) == ["julia", "-i", "k.jl", "c.json"]


def test_book_kernel_defers_the_iri_grammar_and_still_checks_iris():
    """tools/book_kernel.py: importing nbformat (myst-nb's glue does) no longer builds the RFC 3987 grammar;
    the first use builds it, and jsonschema's ``iri`` check then accepts and rejects as before."""
    import subprocess
    import sys

    script = (
        "import sys; sys.path.insert(0, 'tools'); import book_kernel; book_kernel.defer()\n"
        "import nbformat, jsonschema\n"
        "assert 'rfc3987_syntax.syntax_helpers' not in sys.modules\n"
        "check = jsonschema.FormatChecker()\n"
        "assert check.conforms('http://example.org/é', 'iri') and not check.conforms('no iri', 'iri')\n"
        "assert 'rfc3987_syntax.syntax_helpers' in sys.modules\n")
    done = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
