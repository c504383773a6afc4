"""One numbering scheme: the appendices' and the front page's figures and tables (_ext/numbering.py), the
chapters' computed tables numbered (book/studies/tables.py), the build's own table and figure outputs
(tools/build_book.py). The built book itself is checked by tests/test_browser.py."""

import importlib.util
import pathlib
import subprocess
import sys
import textwrap

import pytest
from conftest import build_book_module

from studies import tables

ROOT = pathlib.Path(__file__).resolve().parents[1]


def numbering_module():
    spec = importlib.util.spec_from_file_location("numbering", ROOT / "_ext" / "numbering.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_appendix_letters_come_from_the_titles():
    numbering = numbering_module()
    assert numbering.appendix_letter("Appendix B: Convergence in detail") == "B"
    assert numbering.appendix_letter("  Appendix E: Dispersion in detail") == "E"
    assert numbering.appendix_letter("Notation") is None
    assert numbering.appendix_letter("Appendices") is None
    assert numbering.appendix_letter("An appendix B") is None


def test_pages_outside_the_chapters_get_their_own_numbers():
    """Sphinx's bare sequence across the unnumbered pages (Fig. 1 on the front page, Tables 1-2 on a
    reference page, Figs. 2-3 and Table 3 in appendix A, Fig. 4 in B) becomes Fig. 0.1; none; A.1, A.2,
    Table A.1; B.1: counted per appendix, in the page's order. A chapter keeps Sphinx's numbers; a page
    with no prefix is reported, its numbers untouched."""
    numbering = numbering_module()
    numbers = {
        "book/intro": {"figure": {"fig-intro": (1,)}},
        "book/01_model": {"figure": {"fig-01-a": (1, 1)}, "table": {"tab-01-a": (1, 1)}},
        "book/notation": {"table": {"tab-notation": (1,), "tab-abbreviations": (2,)}},
        "book/a1": {"figure": {"fig-a1-late": (3,), "fig-a1-early": (2,)}, "table": {"tab-a1": (3,)}},
        "book/a2": {"figure": {"fig-a2": (4,)}},
        "book/stray": {"table": {"tab-stray": (4,)}},
        "book/empty": {},
    }
    titles = {"book/intro": "A book", "book/01_model": "The model", "book/notation": "Notation",
              "book/a1": "Appendix A: the offset", "book/a2": "Appendix B: Convergence", "book/stray": "Stray"}
    changed, orphans = numbering.renumber(numbers, {"book/01_model"}, titles, {"book/intro": "0"}, {"book/notation"})
    assert numbers["book/intro"] == {"figure": {"fig-intro": ("0", 1)}}
    assert numbers["book/01_model"] == {"figure": {"fig-01-a": (1, 1)}, "table": {"tab-01-a": (1, 1)}}
    assert numbers["book/notation"] == {}
    assert numbers["book/a1"] == {"figure": {"fig-a1-early": ("A", 1), "fig-a1-late": ("A", 2)},
                                  "table": {"tab-a1": ("A", 1)}}
    assert numbers["book/a2"] == {"figure": {"fig-a2": ("B", 1)}}
    assert numbers["book/stray"] == {"table": {"tab-stray": (4,)}}
    assert changed == ["book/intro", "book/notation", "book/a1", "book/a2"] and orphans == ["book/stray"]
    # a second pass (Sphinx calls the handler on every update, its numbers kept) changes nothing
    before = {name: {kind: dict(ids) for kind, ids in by_type.items()} for name, by_type in numbers.items()}
    numbering.renumber(numbers, {"book/01_model"}, titles, {"book/intro": "0"}, {"book/notation"})
    assert numbers == before


def test_a_sphinx_build_numbers_an_appendix_after_its_letter(tmp_path):
    """The extension in a real (small) Sphinx build: a numbered chapter's Fig. 1.1, the appendix's
    Fig. C.1 and Table C.1, and a {numref} to the appendix's figure that says so; a page outside the
    chapters with no prefix fails the build (-W)."""
    source = tmp_path / "source"
    source.mkdir()
    (source / "conf.py").write_text(textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(ROOT / "_ext")!r})
        extensions = ["numbering"]
        numfig = True
        numfig_secnum_depth = 1
        tetherlib_number_prefixes = {{"front": "0"}}
        """))
    figure = ".. figure:: {image}\n\n   {caption}\n"
    (source / "index.rst").write_text(".. toctree::\n   :numbered:\n\n   chapter\n\n.. toctree::\n\n   front\n   appendix\n")
    (source / "chapter.rst").write_text("Chapter\n=======\n\n" + figure.format(image="a.png", caption="In the chapter.")
                                        + "\nSee :numref:`fig-c`.\n")
    (source / "front.rst").write_text("Front\n=====\n\n" + figure.format(image="a.png", caption="On the front page."))
    (source / "appendix.rst").write_text(
        "Appendix C: extra\n=================\n\n.. _fig-c:\n\n" + figure.format(image="a.png", caption="In C.")
        + "\n.. table:: A table in C.\n\n   = =\n   a b\n   = =\n")
    (source / "a.png").write_bytes(b"")
    out = tmp_path / "html"
    done = subprocess.run([sys.executable, "-m", "sphinx", "-b", "html", "-q", "-W", str(source), str(out)],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    chapter, appendix, front = ((out / f"{name}.html").read_text() for name in ("chapter", "appendix", "front"))
    assert "Fig. 1.1" in chapter and "Fig. C.1" in chapter          # the {numref} to the appendix
    assert "Fig. C.1" in appendix and "Table C.1" in appendix and "Fig. 0.1" in front
    (source / "stray.rst").write_text("Stray\n=====\n\n" + figure.format(image="a.png", caption="Nowhere."))
    (source / "index.rst").write_text((source / "index.rst").read_text() + "   stray\n")
    done = subprocess.run([sys.executable, "-m", "sphinx", "-b", "html", "-q", "-W", "-E", str(source), str(out)],
                          capture_output=True, text=True)
    assert done.returncode != 0 and "stray is outside the numbered chapters" in done.stderr, done.stderr


def test_a_computed_table_goes_into_a_numbered_directive():
    text = "A sentence.\n| a | b |\n|---|---|\n| 1 | 2 |\nAfter."
    wrapped = tables.numbered(text, "tab-06-example", "An example, with {numref}`tab-06-other`.")
    assert wrapped == ("A sentence.\n\n~~~{table} An example, with {numref}`tab-06-other`.\n:name: tab-06-example\n\n"
                       "| a | b |\n|---|---|\n| 1 | 2 |\n~~~\n\nAfter.")
    assert tables.numbered("| a |\n|---|", "tab-a2-x", "Alone.").startswith("~~~{table} Alone.\n:name: tab-a2-x\n\n| a |")
    for text, name, caption in (("no table", "tab-06-x", "C."), ("| a |\n|---|\n\n| b |\n|---|", "tab-06-x", "C."),
                                ("| a |\n|---|", "Table 6", "C."), ("| a |\n|---|", "tab-06-x", ""),
                                ("| a |\n|---|", "tab-06-x", "two\nlines")):
        with pytest.raises(ValueError):
            tables.numbered(text, name, caption)


def test_the_build_numbers_its_parameters_table_and_frees_image_heights(tmp_path):
    """tools/build_book.py: the "Reproduce this chapter" table has a name (so it is numbered like every
    table), and an image output keeps its width and loses its height (a fixed height squashes a figure
    that a phone's column narrows)."""
    import nbformat

    build_book = build_book_module()
    assert build_book.parameters_table_name("book/a2_convergence_details.ipynb") == \
        "tab-a2-convergence-details-parameters"
    image = nbformat.v4.new_output("display_data", data={"image/png": "iVBORw0KGgo=", "text/plain": "<Figure>"},
                                   metadata={"image/png": {"width": 701, "height": 373}})
    path = tmp_path / "chapter.ipynb"
    nbformat.write(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("plot()", outputs=[image])]), str(path))
    build_book.unpin_image_heights(path)
    output = nbformat.read(str(path), as_version=4).cells[0].outputs[0]
    assert output.metadata == {"image/png": {"width": 701}}
