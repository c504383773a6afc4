"""What chapter 05's explorer shows beside its own numbers: the paper's Table 1, and its starting mission.

The explorer (:func:`tetherlib.explorer.explore`) knows nothing of the paper; the book hands it the
rows of Table 1 (:data:`studies.paper.TABLE_1`) as references, so that the page prints the paper's AD
and PFD beside the ones it computes wherever its pair is a row's, and row 3's mission as the one its
panel starts from.  The pairs are Eq. (7) of each row with the library's constants, as everywhere in
the book.
"""

from studies.paper import TABLE_1

STARTING_ROW = 3
"""The Table 1 row the explorer starts from (the paper's Fig. 5, which the book's front page shows too)."""


def table_1_references():
    """Table 1 as the explorer's ``references``: one dict per distinct configuration, in the paper's order.

    Each is ``{"label", "lp0", "tension", "ad", "pfd"}``: the label names the row (or rows: rows 6 and 8
    are one configuration) and its figure, the pair is the row's by Eq. (7), ``ad`` and ``pfd`` are the
    paper's printed values.
    """
    merged = {}
    for number, row in enumerate(TABLE_1, start=1):
        pair = row.nondimensional
        if pair in merged:
            merged[pair]["rows"].append(number)
            merged[pair]["figures"].append(row.figure)
            continue
        merged[pair] = {"rows": [number], "figures": [row.figure], "ad": row.paper_ad, "pfd": row.paper_pfd}
    references = []
    for (lp0, tension), found in merged.items():
        rows = " and ".join(str(number) for number in found["rows"])
        numbers = [figure.removeprefix("Fig. ") for figure in found["figures"]]
        figures = f"Fig. {numbers[0]}" if len(numbers) == 1 else f"Figs. {', '.join(numbers)}"
        label = f"the paper's Table 1, row{'s' if len(found['rows']) > 1 else ''} {rows} ({figures})"
        references.append({"label": label, "lp0": lp0, "tension": tension, "ad": found["ad"], "pfd": found["pfd"]})
    return references


def starting_row():
    """The :class:`studies.paper.Configuration` of Table 1's row :data:`STARTING_ROW` (its printed AD and PFD too)."""
    return TABLE_1[STARTING_ROW - 1]


def starting_mission():
    """The mission panel's starting values (:data:`tetherlib.explorer.MISSION`'s keys): Table 1, row 3."""
    row = starting_row()
    return {"altitude_km": row.altitude_m / 1e3, "length_km": row.length_m / 1e3, "tension_mN": row.tension_N * 1e3,
            "mass_kg": row.mass_kg, "speed_mps": row.speed_mps}
