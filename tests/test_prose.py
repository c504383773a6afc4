"""Every number in the book's prose is computed or quoted (issue 29).

A number the book derives reaches a sentence through myst-nb's ``glue`` (or is printed by the cell that
computed it); a number the paper, or another cited source, prints is quoted as such where it stands.
:func:`test_every_number_in_the_prose_is_glued_or_quoted` reads every markdown cell of every notebook of
book/ (chapters, appendices, front page, figure index), the figure captions stored in the cells' metadata
and the markdown pages book/*.md, and applies this rule:

1. Removed before looking: code (fenced blocks other than the MyST directives that hold prose, and inline
   code), directive options (``:name: …``), target labels (``(sec-x)=``), display mathematics (``$$…$$``,
   ``\\[…\\]``, ``\\begin{…}…\\end{…}``), roles (``{glue:text}`…```, ``{numref}`…```, ``{doc}`…```,
   ``{cite:p}`…``` …), the address of a link, HTML tags, references to a numbered thing ("Fig. 3",
   "Eqs. (1)–(3)", "(A8)", "Table 1 row 3", "§9.2", "Chapter 13": the word stays, its number goes), years
   (1900–2099), version numbers and licence names ("CC BY 4.0"). Inline mathematics is read as text once
   its commands, exponents and subscripts are gone ("$g = 9.8$ m/s²" reads "g = 9.8 m/s²"); a power of ten
   is a number ("$10^{-5}$", "10⁻⁵" read "1e-5").
2. What is left is *flagged* when it is a decimal numeral (a fractional part or an exponent: "0.1",
   "2.85", "1e-5") or a number with a unit or a percent sign after it ("5°", "1200 km", "50 mN", "10 %",
   the "3" of "3–6 m/s", "0.01 pp"). A plain integer without a unit is a count or a structural number
   ("two", "37 × 37", "1369 IPs", "the 30 values") and is not flagged.
3. A flagged number passes when it is in :data:`STRUCTURAL` (a value fixed by the geometry or by a
   definition: the pole at ±90°, full deployment at 100 %), or in :data:`QUOTED` (a value a source prints,
   with that source) *and* the paragraph, list item or table row (with its header) it stands in says it is
   quoted: for the paper one of "paper", "print", "Section I–VI", "Table 1", "nomenclature", "caption",
   for another source the marker its entry names.

Anything else fails: glue it from the code that computes it (or from the constant the code uses), or quote
it with its source.  The other tests here check that every glued name is glued by its notebook, that no
caption or markdown cell shows a raw underscore outside mathematics and code, and that the notation page
defines each symbol once.
"""

import json
import pathlib
import re
from html.parser import HTMLParser

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]

#: directives whose body is prose the page shows (their argument, a title or a caption, too)
PROSE_DIRECTIVES = {"table", "dropdown", "note", "admonition", "warning", "tip", "important", "figure",
                    "margin", "sidebar", "topic", "seealso", "attention", "caution", "hint"}

UNIT = (r"(?:%|pp\b|percentage points?\b|°|deg\b|degrees?\b|km\b|mm\b|cm\b|m/s²|m/s\b|m³/s²|m³/\(kg s²\)|m\b|"
        r"min\b|minutes?\b|s\b|seconds?\b|kg/m³|kg/m\b|kg\b|g/m\b|g\b|mN/kg|N/kg|mN\b|kN\b|N\b|GPa\b|kB\b|"
        r"rad\b|orbits?\b|metres?\b|newtons?\b|°/min)")
NUMBER = r"(?:\d{1,3}(?:,\d{3})+|\d+)(?:\.\d+)?(?:[eE][-+−]?\d+)?"
_NUMERAL = re.compile(rf"(?<![\w.\-/]){NUMBER}(?![\w])")
_AFTER_UNIT = re.compile(rf"\s*[\])]?\s*({UNIT})")
_AFTER_RANGE = re.compile(rf"\s*(?:–|—|-|to|and|,|or)\s*[\[(]?{NUMBER}\s*[\])]?\s*{UNIT}")

_REFERENCE_WORD = (r"(?:Figs?\.|Figures?|Eqs?\.|Equations?|Tables?|Sections?|§|[Cc]hapters?|[Aa]ppendi(?:x|ces)|"
                   r"rows?|columns?|steps?|Refs?\.|version)")
_REF_ITEM = r"\(?[A-Z]?\d+(?:\.\d+)*[a-z]?\)?"
_REFERENCE = re.compile(rf"{_REFERENCE_WORD}\s*{_REF_ITEM}(?:\s*(?:–|-|,|and|to|or)\s*{_REF_ITEM})*")
_EQUATION_NUMBER = re.compile(r"\((?:A\d+|\d+)\)")
_YEAR = re.compile(r"(?<![\d.,])(?:19|20)\d\d(?![\d.,]\d)")
_VERSION = re.compile(r"\b\d+\.\d+\.\d+\b")
_SUPERSCRIPT = "⁰¹²³⁴⁵⁶⁷⁸⁹⁻"
_POWER = re.compile(r"(?:(\d+(?:\.\d+)?)\s*[×·]\s*)?(?<![\d.])10([⁻]?[⁰¹²³⁴⁵⁶⁷⁸⁹]+)")
_LICENCE = re.compile(r"(?:Attribution|CC BY|CC-BY|MIT)\s*\d+\.\d+")

_ROLE = re.compile(r"\{[\w:.\-]+\}`[^`]*`")
_CODE = re.compile(r"``[^`]+``|`[^`]*`")
_LINK = re.compile(r"\[([^\]]*)\]\([^)]*\)")
_HTML = re.compile(r"<[^>]+>")
_DISPLAY_MATH = re.compile(r"\$\$.*?\$\$|\\\[.*?\\\]|\\begin\{(\w+\*?)\}.*?\\end\{\1\}", re.S)
_INLINE_MATH = re.compile(r"(?<!\\)\$([^$]+)\$")


def _math_as_text(latex):
    """Inline LaTeX as plain text: text arguments kept, powers of ten as "1e-5", other exponents, subscripts
    and commands dropped."""
    latex = re.sub(r"(\d+(?:\.\d+)?)\s*\\(?:times|cdot)\s*10\^\{?([-−]?\d+)\}?", r"\1e\2", latex)
    latex = re.sub(r"(?<![\d.])10\^\{?([-−]?\d+)\}?", r"1e\1", latex)
    text = re.sub(r"\\(?:text|mathrm|mathit|operatorname|mathbf|boldsymbol)\s*\{([^{}]*)\}", r" \1 ", latex)
    for _ in range(3):  # nested braces of exponents and subscripts; "m_B" stays one word, not "m" (a unit)
        text = re.sub(r"[\^_]\{[^{}]*\}", "SUB", text)
    text = re.sub(r"[\^_]\\?[A-Za-z0-9]", "SUB", text)
    text = re.sub(r"\\[A-Za-z]+\d*", " ", text)  # \tfrac12 goes with its command
    text = re.sub(r"\\.", " ", text)
    return text.replace("{", " ").replace("}", " ")


def _strip_fences(markdown):
    """Drop code and non-prose directive blocks; keep prose directives' titles and bodies."""
    kept, fence = [], []
    for line in markdown.splitlines():
        match = re.match(r"^\s*(`{3,}|~{3,}|:{3,})\s*(\{([\w:\-]+)\})?\s*(.*)$", line)
        if match and fence and match.group(1)[0] == fence[-1][0][0] and len(match.group(1)) >= len(
                fence[-1][0]) and not match.group(2) and not match.group(4):
            fence.pop()
            continue
        if match and (match.group(2) or match.group(1)[0] in "`~"):
            prose = match.group(3) in PROSE_DIRECTIVES and all(keep for _, keep in fence)
            fence.append((match.group(1), prose))
            if prose:
                kept.append(match.group(4))
            continue
        if fence and not fence[-1][1]:
            continue
        if re.match(r"^\s*:[\w\-]+:", line) or re.match(r"^\s*\([\w\-]+\)=\s*$", line):
            continue
        kept.append(line)
    return "\n".join(kept)


def _power(match):
    exponent = match.group(2).translate(str.maketrans(_SUPERSCRIPT, "0123456789-"))
    return f"{match.group(1) or '1'}e{exponent}"


def plain_text(markdown):
    """The text of a markdown cell as the rule reads it (see the module's docstring)."""
    text = _strip_fences(markdown)
    text = _DISPLAY_MATH.sub(" ", text)
    text = _ROLE.sub(" ", text)
    text = _CODE.sub(lambda m: re.sub(r"[\d.]+", "", m.group(0)), text)  # `ode45` stays a word: "`ode`"
    text = _INLINE_MATH.sub(lambda m: _math_as_text(m.group(1)), text)
    text = _LINK.sub(r"\1", text)
    text = _HTML.sub(" ", text)
    text = _POWER.sub(_power, text)
    text = _LICENCE.sub(" ", text)
    text = _REFERENCE.sub(lambda m: re.sub(r"\d+(?:\.\d+)*", "#", m.group(0)), text)  # "Table 1" → "Table #"
    text = _EQUATION_NUMBER.sub(" ", text)
    text = _VERSION.sub(" ", text)
    return _YEAR.sub(" ", text)


def blocks(text):
    """Paragraphs, list items and table rows (each row with its table's header) of plain text."""
    found, paragraph, header = [], [], None
    for line in text.splitlines() + [""]:
        stripped = line.strip()
        if stripped.startswith("|"):
            if paragraph:
                found.append(" ".join(paragraph))
                paragraph = []
            if re.fullmatch(r"\|[\s|:\-]*\|", stripped):
                continue
            if header is None:
                header = stripped
                found.append(stripped)
            else:
                found.append(header + " " + stripped)
            continue
        header = None
        if not stripped or re.match(r"^([*\-+]|\d+\.)\s", stripped):
            if paragraph:
                found.append(" ".join(paragraph))
            paragraph = [stripped] if stripped else []
            continue
        paragraph.append(stripped)
    return [b for b in found if b.strip()]


def _written(numeral, unit):
    """A flagged number as the lists below key it: "90°", "76.98 %", "2.85 km"."""
    return f"{numeral}{unit}" if unit.startswith("°") else f"{numeral} {unit}"


def flagged(block):
    """The numbers of one block that the rule flags, as written ("2.85 km", "0.1", "5°")."""
    found = []
    for match in _NUMERAL.finditer(block):
        numeral, rest = match.group(0).replace("−", "-"), block[match.end():]
        unit = _AFTER_UNIT.match(rest)
        ranged = _AFTER_RANGE.match(rest)
        decimal = "." in numeral or "e" in numeral.lower()
        if unit:
            found.append(_written(numeral, unit.group(1)))
        elif ranged:
            found.append(_written(numeral, re.search(UNIT + "$", ranged.group(0)).group(0)))
        elif decimal:
            found.append(numeral)
    return found


def notebooks():
    """Every notebook of book/: chapters, appendices, front page and figure index."""
    return sorted((ROOT / "book").glob("*.ipynb"))


def sources():
    """(where, markdown) for every markdown cell, figure caption and markdown page of the book."""
    for path in notebooks():
        notebook = json.loads(path.read_text())
        for index, cell in enumerate(notebook["cells"]):
            if cell["cell_type"] == "markdown":
                yield f"{path.name} cell {index}", "".join(cell["source"])
            caption = cell.get("metadata", {}).get("mystnb", {}).get("figure", {}).get("caption")
            if caption:
                yield f"{path.name} cell {index} caption", caption
    for path in sorted((ROOT / "book").glob("*.md")):
        yield path.name, path.read_text()


# --- the reviewed lists --------------------------------------------------------------------------------

PAPER = r"paper|\bprint|Section [IVX]|Table #|nomenclature|caption"
"""Words that mark a number as the paper's where it stands (step 3 of the module's rule)."""

STRUCTURAL = {
    "0°": "the local vertical: the IP (0°, 0°), a zero angle",
    "90°": "the orbit normal and the edges of the IP square, θ₀, φ₀ = ±90°",
    "180°": "the period of θ in Eqs. (1)–(6), and the other name of a direction, (θ + 180°, 180° − φ)",
    "0 %": "no deployment: the lowest PFD, the lowest shade",
    "100 %": "full deployment, by definition (AD = PFD = 100 %)",
}
"""Values fixed by the geometry or by a definition, not by a computation or a source."""

QUOTED = {
    # the paper's nomenclature and Eq. (8)
    "9.8 m/s²": ("paper, Nomenclature: g = 9.8 m/s²", PAPER),
    "6.6742e-11 m³/(kg s²)": ("paper, Nomenclature: G", PAPER),
    "5.98e24 kg": ("paper, Nomenclature: M_e", PAPER),
    "1200 km": ("paper, Section IV (Table 1's missions) and Section VI.B and Eq. (8): h = 1200 km", PAPER),
    "3 km": ("paper, Section VI.B and Eq. (8): L_f = 3 km", PAPER),
    # Section III
    "1e-5": ("paper, Section III: L(0) ≈ 10⁻⁵ (of L_f in the book's reading)", PAPER),
    "1e-5 m": ("paper, Section III: L(0) ≈ 10⁻⁵, unit unstated, read as metres", PAPER),
    "5°": ("paper, Section III: the grid of initial positions, 5° apart", PAPER),
    # Section IV and Table 1
    "2.85 km": ("paper, Section IV and Table 1: L_f = 2.85 km", PAPER),
    "70 kg": ("paper, Section IV: the total end-body mass, 70 kg", PAPER),
    "12 kg": ("paper, Section IV: each end body at least 12 kg", PAPER),
    "10 kg": ("paper, Section IV: m̄ ∈ [10, 17.5] kg; Section VI.A's initial m̄", PAPER),
    "17.5 kg": ("paper, Section IV and Table 1: m̄ = 17.5 kg, equal end bodies", PAPER),
    "50 mN": ("paper, Section IV and Table 1: T₀ ∈ [50, 200] mN, rows at 50 mN", PAPER),
    "75 mN": ("paper, Table 1 and Section IV.B: the 75 mN row (Figs. 7/8)", PAPER),
    "100 mN": ("paper, Table 1 and Section IV.B: the 100 mN rows", PAPER),
    "200 mN": ("paper, Section IV: T₀ ∈ [50, 200] mN", PAPER),
    "3 m/s": ("paper, Section IV: L̇₀ ∈ [3, 6] m/s; Table 1's Fig. 9 row", PAPER),
    "4 m/s": ("paper, Table 1: the 4 m/s rows", PAPER),
    "5 m/s": ("paper, Table 1 and Section IV.C: the 5 m/s rows, full deployment from 5 m/s", PAPER),
    "6 m/s": ("paper, Section IV: L̇₀ ∈ [3, 6] m/s; Section VI.A's stiffer spring", PAPER),
    "5 kg": ("paper, Section IV: the example's misprinted m̄ = 5 kg", PAPER),
    "100 km": ("paper, Section IV: the example's misprinted h = 100 km", PAPER),
    "15 kg": ("paper, Section IV: the example's m̄ = 15 kg, as the sentence before says", PAPER),
    # Section V
    "0.21343": ("paper, Section V: the lower bound of T̃₀", PAPER),
    "218.31": ("paper, Section V: the upper bound of T̃₀", PAPER),
    "0.25929": ("paper, Section V: the lower bound of L̃′₀", PAPER),
    "62.87": ("paper, Section V: the upper bound of L̃′₀ (a slip, chapter 3)", PAPER),
    "0.1": ("paper, Section V: T̃₀ ∈ [0.1, 220], the rounded range of its maps", PAPER),
    "0.2": ("paper, Section V: L̃′₀ ≥ 0.2, the rounded range of its maps", PAPER),
    # Section VI.A (case A) and Figs. 16-21
    "1000 km": ("paper, Section VI.A: case A at h = 1000 km (and Section IV's example)", PAPER),
    "2.4 km": ("paper, Section VI.A: L_f = 2.4 km", PAPER),
    "185 mN": ("paper, Section VI.A: the initial T₀ = 185 mN", PAPER),
    "90 mN": ("paper, Section VI.A: the friction lowered to 90 mN", PAPER),
    "1.01": ("paper, Section VI.A: the initial pair (1.01, 5.02)", PAPER),
    "5.02": ("paper, Section VI.A: the initial pair (1.01, 5.02)", PAPER),
    "2.02": ("paper, Section VI.A, Figs. 18–21: the pairs (2.02, 2.87) and (2.02, 1.40)", PAPER),
    "2.87": ("paper, Section VI.A, Figs. 18–20: the pair (2.02, 2.87)", PAPER),
    "1.40": ("paper, Section VI.A: the pair (2.02, 1.40) of Fig. 21", PAPER),
    "25 %": ("paper, Section VI.A: the initial design's AD below 25 % (Figs. 16–17)", PAPER),
    # Section VI.B (case B) and Fig. 22
    "1.4": ("paper, Section VI.B: the chosen point (2, 1.4); Fig. 21's caption (1.4, 2.02)", PAPER),
    "1.1": ("paper, Section VI.B: the other full point (2, 1.1)", PAPER),
    "1.048": ("paper, Section VI.B: the printed low end of L̃′₀", PAPER),
    "2.8714": ("paper, Eq. (8): Ω L_f = 2.8714 m/s", PAPER),
    "5.75 m/s": ("paper, Section VI.B: L̇₀ = 5.75 m/s", PAPER),
    "67.3 mN": ("paper, Section VI.B: T₀ = 67.3 mN", PAPER),
    # MATLAB's ode45 (Shampine and Reichelt 1997, the MATLAB documentation)
    "1e-3": ("MATLAB ode45's default RelTol, 10⁻³", r"`ode`|RelTol"),
    "1e-6": ("MATLAB ode45's default AbsTol, 10⁻⁶", r"`ode`|AbsTol"),
    # the Dyneema fact sheet (references.bib: dsm2010dyneema)
    "109 GPa": ("DSM Dyneema SK75 fact sheet: tensile modulus 109–132 GPa", r"fact sheet"),
    "132 GPa": ("DSM Dyneema SK75 fact sheet: tensile modulus 109–132 GPa", r"fact sheet"),
}
"""Values the book quotes: for each, where it is printed and the words that mark a quotation of it."""


def stray_numbers(markdown):
    """The numbers of a markdown text that the module's rule rejects, with the block each stands in."""
    found = []
    for block in blocks(plain_text(markdown)):
        for number in flagged(block):
            if number in STRUCTURAL:
                continue
            if number in QUOTED and re.search(QUOTED[number][1], block, re.IGNORECASE):
                continue
            found.append((number, block))
    return found


def test_every_number_in_the_prose_is_glued_or_quoted():
    """The rule of the module's docstring, over every markdown text of the book."""
    stray = [f"{where}: {number!r} in “{block[:120]}…”" for where, markdown in sources()
             for number, block in stray_numbers(markdown)]
    assert not stray, "numbers typed by hand (glue them, or quote them with their source):\n" + "\n".join(stray)


def test_the_rule_catches_typed_numbers():
    """The rule can fail: a typed number of each kind is caught, and only where it is neither glued nor quoted."""
    caught = lambda text: [number for number, _ in stray_numbers(text)]
    assert caught("The margin is 2.0 %, the spring 4.7 m/s.") == ["2.0 %", "4.7 m/s"]
    assert caught("AD settles from rtol = $10^{-5}$.") == ["1e-5"]
    assert caught("The choice (50 mN, 17.5 kg, 5.75 m/s) works.") == ["50 mN", "17.5 kg", "5.75 m/s"]
    assert caught("The paper's choice (50 mN, 17.5 kg, 5.75 m/s) works.") == []
    assert caught("a ratio of 0.3257") == ["0.3257"]
    assert caught("a ratio of {glue:text}`ch08_example_k:.4f`, Fig. 7, Eq. (6), Table 1.1, §9.2, 2019") == []
    assert caught("in 37 × 37 = 1369 IPs, two of them; $3\\cos^2\\theta$; `rtol=1e-3`") == []
    assert caught("$\\varphi_0 = \\pm 90°$ and PFD = 100 %") == []
    assert caught("```python\nx = 0.25\n```\n:::{dropdown} Misprints (0.5 mm)\nbody\n:::") == ["0.5 mm"]


def _glue_calls(notebook):
    code = "\n".join("".join(c["source"]) for c in notebook["cells"] if c["cell_type"] == "code")
    return re.findall(r"\b(?:glue|save)\(\s*['\"]([\w.-]+)['\"]", code)


def _glued_names(notebook):
    return set(_glue_calls(notebook))


def _glue_references(text):
    return set(re.findall(r"\{glue(?::\w+)?\}`([\w.-]+)(?::[^`]*)?`", text))


def test_every_glued_name_is_glued_by_its_notebook():
    """A ``{glue:…}`name``` in a notebook's markdown, captions or generated text names a value its own code glues."""
    missing = []
    for path in notebooks():
        notebook = json.loads(path.read_text())
        used = set()
        for cell in notebook["cells"]:
            used |= _glue_references("".join(cell["source"]))
            used |= _glue_references(cell.get("metadata", {}).get("mystnb", {}).get("figure", {}).get("caption", ""))
        missing += [f"{path.name}: {name}" for name in sorted(used - _glued_names(notebook))]
    assert not missing, "glued in the text but never glued by the code:\n" + "\n".join(missing)


def test_no_notebook_glues_a_name_twice():
    """Each glued name is glued by one call of its notebook (myst-nb warns on a duplicate key, and the book is
    built with warnings as errors)."""
    twice = []
    for path in notebooks():
        calls = _glue_calls(json.loads(path.read_text()))
        twice += [f"{path.name}: {name}" for name in sorted(set(calls)) if calls.count(name) > 1]
    assert not twice, "\n".join(twice)


_RAW_UNDERSCORE = re.compile(r"(?<![\w\\])[A-Za-z]+_[A-Za-z0-9]+")


def raw_underscores(text):
    """Words like ``R_e`` or ``P_full`` outside mathematics, code, roles and directive options."""
    text = _strip_fences(text)
    for pattern in (_DISPLAY_MATH, _ROLE, _CODE, _INLINE_MATH, _LINK, _HTML):
        text = pattern.sub(" ", text)
    return _RAW_UNDERSCORE.findall(text)


def test_no_raw_underscores_in_the_text_or_captions():
    """A subscript is typeset ($R_e$, or R₀ in Unicode), never shown as "R_e" (issue 29, item 4)."""
    found = [f"{where}: {word}" for where, markdown in sources() for word in raw_underscores(markdown)]
    assert not found, "\n".join(found)
    assert raw_underscores("the radius R_e and $R_e$, `L_f`") == ["R_e"]


def notation_symbols(text):
    """(symbol, row) for each symbol of the notation page's symbol tables: the LaTeX of each ``$…$`` of a
    row's first cell, spaces removed."""
    found = []
    for line in text.splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")] if line.lstrip().startswith("|") else []
        if len(cells) < 4 or set(cells[0]) <= set("-: ") or cells[0] == "symbol":
            continue
        for symbol in re.findall(r"\$([^$]+)\$", cells[0]):
            found.append((re.sub(r"\s+", "", symbol), line))
    return found


def defined_twice(text):
    """The symbols that two rows of the notation page's tables define."""
    rows = {}
    for symbol, row in notation_symbols(text):
        rows.setdefault(symbol, set()).add(row)
    return sorted(symbol for symbol, found in rows.items() if len(found) > 1)


def test_the_notation_page_defines_each_symbol_once_with_unit_and_place():
    """Every symbol of book/notation.md's tables appears in one row only, and each row gives a meaning, a
    unit (– for none) and where the symbol is defined (a link to the section)."""
    text = (ROOT / "book" / "notation.md").read_text()
    symbols = notation_symbols(text)
    assert len(symbols) > 80
    assert not defined_twice(text), f"defined twice on the notation page: {defined_twice(text)}"
    for symbol, row in symbols:
        meaning, unit, place = [cell.strip() for cell in row.strip().strip("|").split("|")][1:4]
        assert meaning and unit, row
        assert re.search(r"\{(ref|doc|numref)\}`", place), f"no link to where {symbol} is defined: {row}"


def test_the_duplicate_check_can_fail():
    row = "| $\\mu$ | {} | m³/s² | {{ref}}`sec-01-constants` |"
    page = "\n".join([row.format("Earth's gravitational parameter"), row.format("the tether's mass")])
    assert [s for s, _ in notation_symbols(page)] == ["\\mu", "\\mu"]
    assert defined_twice(page) == ["\\mu"]
    assert defined_twice(row.format("Earth's gravitational parameter")) == []


class _ShownText(HTMLParser):
    """The text of a built page's tables, captions and dropdown titles, without mathematics or code."""

    KEPT = {"table", "figcaption", "caption", "summary"}
    SKIPPED = {"code", "pre", "script", "style"}

    def __init__(self):
        super().__init__()
        self.kept, self.skipped, self.math, self.parts = 0, 0, 0, []

    def handle_starttag(self, tag, attrs):
        classes = dict(attrs).get("class") or ""
        self.kept += tag in self.KEPT
        self.skipped += tag in self.SKIPPED
        if tag == "span":
            self.math = self.math + 1 if ("math" in classes.split() or self.math) else 0

    def handle_endtag(self, tag):
        self.kept -= tag in self.KEPT and self.kept > 0
        self.skipped -= tag in self.SKIPPED and self.skipped > 0
        if tag == "span" and self.math:
            self.math -= 1

    def handle_data(self, data):
        if self.kept and not self.skipped and not self.math:
            self.parts.append(data)


def shown_underscores(html):
    """Raw underscores ("R_e", "P_full") in the tables, captions and dropdown titles of a built page."""
    parser = _ShownText()
    parser.feed(html)
    text = " ".join(parser.parts)
    text = re.sub(r"\\\(.*?\\\)|\\\[.*?\\\]|\$[^$]*\$", " ", text)  # math MathJax has not typeset yet
    return _RAW_UNDERSCORE.findall(text)


@pytest.mark.book
def test_built_tables_and_captions_show_no_raw_underscores(book_build):
    """In the built HTML (tests/conftest.py ``book_build``), no table, caption or dropdown title, including
    those the chapters' code writes, shows a raw underscore (issue 29, item 4)."""
    if not book_build["html"]:
        pytest.fail("the book did not build")
    pages = sorted((ROOT / "_build" / "html" / "book").glob("*.html"))
    assert pages
    found = [f"{page.name}: {word}" for page in pages for word in shown_underscores(page.read_text())]
    assert not found, "\n".join(found)
    page = ('<table><tr><td>R_e <span class="math notranslate">\\(L_f\\)</span> <code>rtol_x</code></td></tr>'
            '</table><p>outside_table</p><figcaption>P_full</figcaption>')
    assert shown_underscores(page) == ["R_e", "P_full"]


def test_prose_helpers_write_numbers_as_the_text_does():
    """book/studies/prose.py: powers of ten typeset, lists joined with "and"."""
    from studies import prose

    assert prose.power_of_ten(1e-5) == "10⁻⁵"
    assert prose.power_of_ten(1e3) == "10³"
    assert prose.power_of_ten(3.16e-4) == "3.2 × 10⁻⁴"
    assert prose.power_of_ten(9.96e-6) == "1.0 × 10⁻⁵"    # the mantissa rounds up to 10
    assert prose.words([]) == "" and prose.words(["a"]) == "a" and prose.words("abc") == "a, b and c"
    assert prose.pairs([(2.0, 1.1), (2.0, 1.4)]) == "(2, 1.1) and (2, 1.4)"
    with pytest.raises(ValueError):
        prose.power_of_ten(0.0)
