"""The figure index (book/figure_index.ipynb): every paper figure and Table 1, the book's numbers computed."""

import math

from studies import paper


def test_index_covers_figures_3_to_22_and_table_1():
    entries = paper.figure_index(step_deg=30.0)
    names = {e.figure for e in entries}
    assert names == {f"Fig. {n}" for n in range(3, 23)} | {"Table 1"}
    assert all(e.chapter in ("02_dimensional", "03_nondimensional", "04_applications") for e in entries)


def test_index_numbers_are_the_maps_at_the_papers_pairs():
    entries = {e.figure: e for e in paper.figure_index(step_deg=30.0) if e.figure != "Table 1"}
    # Figs. 3–11 at Eq. (7) of Table 1's configurations; Fig. 11 and Fig. 21 deploy fully on any IP grid
    by_figure = {c.figure: c for c in paper.TABLE_1}
    assert entries["Fig. 9"].pair == by_figure["Fig. 9"].nondimensional
    assert entries["Fig. 11"].book_ad == entries["Fig. 11"].book_pfd == 100.0
    assert entries["Fig. 21"].pair == (2.02, 1.40) and entries["Fig. 21"].book_pfd == 100.0
    # the 75 mN case is Fig. 8 in the running text, and the index says the captions read it the other way
    assert by_figure["Fig. 8"].tension_N == 0.075 and "Fig. 7 by the captions" in entries["Fig. 8"].shows
    table = next(e for e in paper.figure_index(step_deg=30.0) if e.figure == "Table 1")
    assert table.pair is None and math.isnan(table.book_ad)


def test_index_matches_table_1_on_the_papers_grid():
    """On the paper's 5° grid the PFDs of Figs. 3–11 are Table 1's, to its two decimals."""
    for entry in paper.figure_index(step_deg=5.0)[:9]:
        configuration = next(c for c in paper.TABLE_1 if c.figure == entry.figure)
        assert round(entry.book_pfd, 2) == configuration.paper_pfd, entry.figure


def test_index_links_to_figures_the_chapters_define():
    """Every anchor of the index is the name of a figure or table in its chapter's notebook (a figure's
    cell metadata or a {table} directive), so the book's link lands on the figure itself."""
    import json
    import pathlib

    book = pathlib.Path(__file__).resolve().parents[1] / "book"
    for entry in paper.figure_index(step_deg=30.0):
        cells = json.loads((book / f"{entry.chapter}.ipynb").read_text())["cells"]
        names = [c.get("metadata", {}).get("mystnb", {}).get("figure", {}).get("name") for c in cells]
        source = "".join("".join(c["source"]) for c in cells)
        assert entry.anchor in names or f'name="{entry.anchor}"' in source or f":name: {entry.anchor}" in source, \
            (entry.figure, entry.anchor)
        assert entry.anchor.startswith(("fig-" + entry.chapter[:2], "tab-" + entry.chapter[:2]))
