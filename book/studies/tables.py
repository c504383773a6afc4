"""Numbered tables for the chapters' computed Markdown.

The chapters display their computed tables as Markdown, which myst-nb renders like the text. Sphinx
numbers a table (Table 6.2, Table B.1; ``_ext/numbering.py``) only when it stands in MyST's
``{table}`` directive with a caption and a name, and only then can the text cite it with
``{numref}``; a bare pipe table, in a collapsed block or not, has no number a reader could cite.
:func:`numbered` puts the one table of a piece of Markdown into that directive.
"""

import re

NAME = re.compile(r"tab-[a-z0-9]+(-[a-z0-9]+)*")
"""A table's name: ``tab-NN-slug`` (``tab-06-hardest``, ``tab-a2-ladder``)."""


def numbered(text, name, caption):
    """``text`` with its one Markdown pipe table in a captioned, named MyST ``{table}`` directive.

    Parameters
    ----------
    text : str
        Markdown holding exactly one pipe table (consecutive lines that start with ``|``); paragraphs
        before and after it stay where they are, outside the directive.
    name : str
        The table's label, ``tab-NN-slug``, for ``{numref}``.
    caption : str
        One line of Markdown (roles and math allowed); the number is put before it.

    Returns
    -------
    str
        The Markdown, for ``IPython.display.Markdown`` or a collapsed block.

    Raises
    ------
    ValueError
        If ``text`` holds no table or more than one, the caption is empty or spans lines, or the name
        is not ``tab-NN-slug``.
    """
    if not NAME.fullmatch(name):
        raise ValueError(f"table name {name!r} is not of the form tab-NN-slug")
    if not caption.strip() or "\n" in caption:
        raise ValueError("a table's caption is one non-empty line")
    lines = text.split("\n")
    rows = [i for i, line in enumerate(lines) if line.lstrip().startswith("|")]
    if not rows:
        raise ValueError("no Markdown table in the text")
    first, last = rows[0], rows[-1]
    if rows != list(range(first, last + 1)):
        raise ValueError("more than one Markdown table in the text: number each one separately")
    # a tilde fence: the caption may hold roles such as {numref}`...`, which a backtick fence's info
    # string may not (as tetherlib.plotting.markdown_table)
    block = [f"~~~{{table}} {caption.strip()}", f":name: {name}", ""] + lines[first:last + 1] + ["~~~"]
    before, after = lines[:first], lines[last + 1:]
    if before and before[-1].strip():
        before.append("")
    if after and after[0].strip():
        after.insert(0, "")
    return "\n".join(before + block + after)
