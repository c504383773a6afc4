"""One numbering scheme for the figures and tables of the pages outside the numbered chapters.

Sphinx numbers a chapter's figures and tables after its section number (Fig. 3.2, Table 3.1), but
those of every page without one (the front page, the reference pages, the appendices) in a single
sequence of bare numbers across all of them (Fig. 2 … Fig. 11, Table 1 … Table 5), which collides
with the paper's own Figs. 2–11 and Table 1 that the chapters cite.  After Sphinx has assigned its
numbers (``env-get-updated``), this extension renumbers those pages' items:

* an appendix (a page whose title starts "Appendix X", X a capital letter) after its letter:
  Fig. B.1, Table B.2, counted within the appendix;
* a page listed in ``tetherlib_number_prefixes`` (docname: prefix) after that prefix, counted across
  every page that shares it;
* a page listed in ``tetherlib_unnumbered`` not at all: its figures and tables keep their captions
  and lose their numbers (a {numref} to one of them is then an error, as for any unnumbered item).

Any other page outside the numbered chapters that holds a numbered item is reported with a warning
(the book is built with ``-W``), so a new page cannot slip back into the bare sequence.  The numbers
stay tuples, ``("B", 1)``, which Sphinx's HTML writer and ``{numref}`` join with dots as they join
``(3, 1)``.
"""

import re

from sphinx.util import logging

logger = logging.getLogger(__name__)

APPENDIX = re.compile(r"Appendix ([A-Z])\b")
"""A page titled "Appendix X…" is appendix X."""


def appendix_letter(title):
    """The letter of an appendix from its page title ("Appendix B: Convergence in detail" -> "B"), else None."""
    found = APPENDIX.match(title.strip())
    return found.group(1) if found else None


def renumber(numbers, chapter_pages, titles, prefixes, unnumbered):
    """Renumber, in place, the figures and tables of the pages outside the numbered chapters.

    Parameters
    ----------
    numbers : dict
        Sphinx's ``env.toc_fignumbers``: docname -> figtype -> node id -> number (a tuple), the pages
        in the order of the table of contents.
    chapter_pages : set of str
        Docnames that carry a section number (their items keep Sphinx's numbers).
    titles : dict
        Docname -> page title (plain text).
    prefixes : dict
        Docname -> prefix for pages that are neither chapters nor appendices.
    unnumbered : collection of str
        Docnames whose items get no number at all.

    Returns
    -------
    (list of str, list of str)
        The docnames whose numbers changed, and those left in the bare sequence (no prefix known).
    """
    counters, changed, orphans = {}, [], []
    for docname, by_type in numbers.items():
        if docname in chapter_pages or not any(by_type.values()):
            continue
        if docname in unnumbered:
            by_type.clear()
            changed.append(docname)
            continue
        prefix = appendix_letter(titles.get(docname, "")) or prefixes.get(docname)
        if prefix is None:
            orphans.append(docname)
            continue
        for figtype, ids in by_type.items():
            count = counters.get((prefix, figtype), 0)
            for node_id in sorted(ids, key=ids.get):        # Sphinx's numbers run in the page's order
                count += 1
                ids[node_id] = (str(prefix), count)
            counters[(prefix, figtype)] = count
        changed.append(docname)
    return changed, orphans


def _renumber(app, env):
    chapter_pages = {docname for docname, numbers in env.toc_secnumbers.items() if numbers}
    titles = {docname: title.astext() for docname, title in env.titles.items()}
    changed, orphans = renumber(env.toc_fignumbers, chapter_pages, titles,
                                dict(app.config.tetherlib_number_prefixes), set(app.config.tetherlib_unnumbered))
    for docname in orphans:
        logger.warning("%s is outside the numbered chapters and has numbered figures or tables: title it "
                       "'Appendix X: ...' or list it in tetherlib_number_prefixes or tetherlib_unnumbered "
                       "(_config.yml)", docname, location=docname)
    return changed


def setup(app):
    app.add_config_value("tetherlib_number_prefixes", {}, "env")
    app.add_config_value("tetherlib_unnumbered", [], "env")
    # after Sphinx's own TocTreeCollector (priority 500), which assigns the numbers this rewrites
    app.connect("env-get-updated", _renumber, priority=900)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
