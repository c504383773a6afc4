"""The built book in headless Chromium, offline: every chapter renders, nothing leaves 127.0.0.1.

Checks the book ``make book`` built when ``_build/html`` is newer than every source it is built
from, else a draft built at the chapters' fast parameters (``tools/build_book.py --fast``), never a
second full build (``tests/conftest.py``: ``book_build``, ``site``; ``TETHERLIB_REUSE_BOOK=1`` takes
``_build/html`` as it is). Needs Debian's ``chromium``
(``make test`` installs it); playwright drives it through ``executable_path`` and never
downloads a browser. Screenshots go to ``test-artifacts/browser/``. The ``site`` and ``browser``
fixtures live in ``tests/conftest.py`` (shared with ``tests/test_explorer_browser.py``).
"""

import json
import re
from pathlib import Path
from urllib.parse import urlparse

import pytest
from conftest import serve_directory

ROOT = Path(__file__).resolve().parents[1]
SHOTS = ROOT / "test-artifacts" / "browser"

pytestmark = [pytest.mark.browser, pytest.mark.slow]


def toc_pages():
    """Every page of the table of contents, as (path of its HTML, part caption), the root first."""
    import yaml

    toc = yaml.safe_load((ROOT / "_toc.yml").read_text())
    pages = [(f"{toc['root']}.html", None)]
    for part in toc.get("parts", []):
        pages += [(f"{entry['file']}.html", part.get("caption")) for entry in part["chapters"]]
    return pages


def chapter_pages():
    return [path for path, _ in toc_pages()[1:]]


#: Parts whose pages are exempt from the word limits (investigations a reader may skip).
EXEMPT_PARTS = {"Appendices"}
#: Pages that are not prose: exempt from the word limits (the bibliography is a list of sources, the
#: notation page one of symbols).
EXEMPT_PAGES = {"book/references.html", "book/notation.html"}
#: What a reader sees at load on one page (text, tables, captions), and in the whole book, at most.
MAX_PAGE_WORDS = 2500
MAX_BOOK_WORDS = 17500  # 15 000 for chapters 1-13 and the appendices, plus chapter 14's 2 500 (issue 32)


def word_limited(path):
    return path not in EXEMPT_PAGES and dict(toc_pages()).get(path) not in EXEMPT_PARTS


class Recorder:
    """Console errors, page errors, failed and non-local requests of one page."""

    def __init__(self, context, page):
        self.requests, self.external, self.failed, self.bad_status = [], [], [], []
        self.console_errors, self.page_errors = [], []
        context.route("**/*", self._route)
        context.on("request", lambda request: self.requests.append(request.url))
        context.on("requestfailed", lambda request: self.failed.append(request.url))
        context.on("response", lambda response: response.status >= 400 and self.bad_status.append(response.url))
        page.on("console", lambda message: message.type == "error" and self.console_errors.append(message.text))
        page.on("pageerror", lambda error: self.page_errors.append(str(error)))

    @staticmethod
    def local(url):
        parsed = urlparse(url)
        return parsed.scheme in ("data", "blob", "about") or parsed.hostname == "127.0.0.1"

    def _route(self, route):
        if self.local(route.request.url):
            route.continue_()
        else:
            self.external.append(route.request.url)
            route.abort()

    def assert_clean(self):
        assert self.external == [], f"requests leaving 127.0.0.1: {self.external}"
        assert self.failed == [] and self.bad_status == [], f"failed: {self.failed} {self.bad_status}"
        assert self.console_errors == [], f"console errors: {self.console_errors}"
        assert self.page_errors == [], f"page errors: {self.page_errors}"


def open_page(browser, url):
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    page = context.new_page()
    recorder = Recorder(context, page)
    page.goto(url, wait_until="load")
    page.wait_for_load_state("networkidle")
    return context, page, recorder


def assert_rendered(page):
    """Every equation typeset by MathJax, every image and every widget drawn."""
    # equations of the page itself (a page without any loads no MathJax, even if the navigation shows a
    # title with math in it)
    if page.locator("article .math").count():
        page.wait_for_function("() => window.MathJax && MathJax.startup && MathJax.startup.promise", timeout=30000)
        page.evaluate("() => MathJax.startup.promise")
        untypeset = page.evaluate("() => [...document.querySelectorAll('article .math')]"
                                  ".filter(e => !e.querySelector('mjx-container')).map(e => e.textContent.slice(0, 60))")
        assert untypeset == [], f"equations not rendered: {untypeset}"
        assert page.locator("mjx-merror").count() == 0
    broken = page.evaluate("() => [...document.querySelectorAll('main img')]"
                           ".filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.src.slice(0, 80))")
    assert broken == [], f"images not rendered: {broken}"
    if page.locator(".jupyter-widgets-view, script[type='application/vnd.jupyter.widget-view+json']").count():
        page.wait_for_function("() => document.querySelectorAll('.widget-error, .jupyter-widgets-error').length === 0")


# What a reader must never see, looked for in the rendered page (JavaScript, run in the page).
# Each returns a list of short descriptions of what it found; test_checks_catch_a_bad_page proves
# that every one of them can fail.
PAGE_CHECKS_JS = r"""
(options) => {
  const maxWords = (options && options.maxWords) || 0;       // 0: no word limit on this page
  const column = document.querySelector('article.bd-article') || document.querySelector('main') || document.body;
  const columnRight = column.getBoundingClientRect().right;
  const short = (e) => (e.textContent || '').replace(/\s+/g, ' ').trim().slice(0, 70);
  const problems = {stderr: [], machine_path: [], progress_bar: [], clipped: [], unresolved_reference: [],
                    raw_value: [], open_code: [], search_boxes: [], uncaptioned_image: [], table_cut: [],
                    rerun_machinery: [], unresolved_citation: [], too_many_words: [], unnumbered_table: [],
                    number_scheme: [], wrong_number: [], doubled_number: [], doubled_label: []};
  const shown = (e) => e.getClientRects().length > 0 && e.checkVisibility({checkVisibilityCSS: true});
  for (const e of column.querySelectorAll('.output.stderr, .output.traceback, .stderr')) {
    problems.stderr.push(short(e));
  }
  // absolute paths of the build machine (relative ones such as .venv/bin/papermill are instructions)
  const machine = /(^|[\s"'(=:])\/(work|root|home|tmp|usr|opt|var)\/[\w.-]|site-packages|\\Users\\|[A-Z]:\\\\/;
  const text = column.innerText || '';
  for (const line of text.split('\n')) { if (machine.test(line)) problems.machine_path.push(line.trim().slice(0, 90)); }
  for (const e of column.querySelectorAll('progress, .widget-hprogress, .widget-progress, .progress-bar')) {
    problems.progress_bar.push('progress element: ' + short(e));
  }
  const bar = /\d+%\|[\u2588\u258f\u258e\u258d\u258c\u258b\u258a\u2589 #]*\|\s*\d+\/\d+/;
  for (const e of column.querySelectorAll('.cell_output')) { if (bar.test(e.textContent || '')) problems.progress_bar.push('tqdm text: ' + short(e)); }
  for (const script of document.querySelectorAll('script[type^="application/vnd.jupyter.widget-state+json"]')) {
    if (/ProgressModel/.test(script.textContent)) problems.progress_bar.push('a progress widget in the saved widget state');
  }
  // a display equation, table or text block wider than the room it has, with no way to scroll to the rest
  const scrolls = (e) => ['auto', 'scroll'].includes(getComputedStyle(e).overflowX);
  const candidates = column.querySelectorAll('mjx-container[display="true"], div.math, table, pre, .cell_output img, .cell_output svg, .jupyter-widgets');
  for (const e of candidates) {
    if (!e.getClientRects().length) continue;            // not displayed (e.g. a collapsed input)
    let scroller = null;
    for (let a = e; a && a !== column.parentElement; a = a.parentElement) { if (scrolls(a)) { scroller = a; break; } }
    const name = e.tagName.toLowerCase() + (e.className && typeof e.className === 'string' ? '.' + e.className.split(' ')[0] : '');
    if (scroller) {
      if (scroller.getBoundingClientRect().right > columnRight + 1) problems.clipped.push(name + ' (its scroll box overflows the column): ' + short(e));
      continue;
    }
    const right = e.getBoundingClientRect().right;
    if (e.scrollWidth > e.clientWidth + 1 && e.clientWidth > 0) problems.clipped.push(name + ' cut (' + e.scrollWidth + ' > ' + e.clientWidth + ' px): ' + short(e));
    else if (right > columnRight + 1) problems.clipped.push(name + ' overflows the column by ' + Math.round(right - columnRight) + ' px: ' + short(e));
  }
  // a cross-reference Sphinx could not resolve is rendered as an .xref outside any link
  for (const e of column.querySelectorAll('.xref, .std-ref, .std-doc')) {
    if (!e.closest('a')) problems.unresolved_reference.push(short(e));
  }
  for (const a of column.querySelectorAll('a[href^="#"]')) {
    const id = decodeURIComponent(a.getAttribute('href').slice(1));
    if (id && !document.getElementById(id)) problems.unresolved_reference.push('#' + id);
  }
  // computed values that did not become prose: raw booleans and "(s)" plurals outside code
  for (const e of column.querySelectorAll('.cell_output p, .cell_output li, .cell_output td, .cell_output th')) {
    if (e.closest('pre, code')) continue;
    const t = e.textContent || '';
    if (/\b(True|False|None)\b|\w\(s\)/.test(t)) problems.raw_value.push(short(e));
  }
  // every code cell behind the toggle, except the parameters cells (the chapter's interface)
  for (const cell of column.querySelectorAll('div.cell')) {
    if (!cell.querySelector(':scope > .cell_input')) continue;
    const tags = cell.className;
    if (!/tag_(parameters|injected-parameters|hide-input|hide-cell|remove-input|remove-cell)/.test(tags)) {
      problems.open_code.push(short(cell.querySelector('.cell_input')));
    }
  }
  // one search box per page (pydata-sphinx-theme adds a second one to the header unless configured)
  const boxes = [...document.querySelectorAll('.search-button-field, form.bd-search')]
    .filter(e => e.getClientRects().length && getComputedStyle(e).visibility !== 'hidden' && !e.closest('.search-button__wrapper'));
  if (boxes.length > 1) problems.search_boxes.push(boxes.length + ' search boxes');
  // every image is a numbered, captioned figure (MyST-NB's figure metadata or a {figure} directive)
  for (const img of column.querySelectorAll('img')) {
    const figure = img.closest('figure');
    const number = figure && figure.querySelector(':scope > figcaption .caption-number');
    if (!number) problems.uncaptioned_image.push((img.getAttribute('alt') || img.getAttribute('src') || '').slice(0, 70));
  }
  // a table wider than the column at this width: cut, or readable only by scrolling
  for (const table of column.querySelectorAll('table')) {
    if (!shown(table)) continue;
    const box = table.closest('.pst-scrollable-table-container') || table;
    if (table.scrollWidth > box.clientWidth + 1 || box.scrollWidth > box.clientWidth + 1 ||
        table.getBoundingClientRect().right > columnRight + 1)
      problems.table_cut.push(table.scrollWidth + ' px in ' + box.clientWidth + ' px: ' + short(table));
  }
  // the rerun recipe (a papermill command, the parameters cell) shown open before the chapter's last section
  const sections = [...column.querySelectorAll('section > section')].filter(e => e.querySelector(':scope > h2'));
  const lastTop = sections.length ? sections[sections.length - 1].getBoundingClientRect().top : -Infinity;
  const machinery = [...column.querySelectorAll('pre, code')].filter(e => /papermill/.test(e.textContent))
    .concat([...column.querySelectorAll('div.cell.tag_parameters, div.cell.tag_injected-parameters')]
      .map(c => c.querySelector('.cell_input')).filter(Boolean));
  for (const e of machinery) {
    if (shown(e) && e.getBoundingClientRect().top < lastTop) problems.rerun_machinery.push(short(e));
  }
  // citations: a role MyST did not process, or a key sphinxcontrib-bibtex did not find (it renders
  // such a citation as an empty span.bibtex-citation, "[]", with no link to the bibliography)
  for (const m of (column.innerText || '').matchAll(/\{cite(:[a-z]+)?\}`[^`]*`/g)) problems.unresolved_citation.push(m[0]);
  for (const e of column.querySelectorAll('span.bibtex-citation')) {
    if (!e.querySelector('a[href]')) problems.unresolved_citation.push('no entry for a citation: ' + (e.textContent || '').trim());
  }
  // numbering (options.numberPrefix: what this page's figure and table numbers start with, "5" or "B";
  // "" on a page that numbers nothing; null: not checked). Every table of the document is numbered,
  // collapsed or not (a widget's own tables are its interface, not the document's)...
  const prefix = options && typeof options.numberPrefix === 'string' ? options.numberPrefix : undefined;
  if (prefix) {
    for (const table of column.querySelectorAll('table')) {
      if (table.closest('.jupyter-widgets, .widget-subarea, .cell_output [class*="widget"]')) continue;
      if (!table.querySelector(':scope > caption .caption-number')) {
        problems.unnumbered_table.push((table.closest('details') ? '(collapsed) ' : '') + short(table));
      }
    }
  }
  // ... in one scheme: a chapter's Fig. 5.2 and Table 5.1, an appendix's Fig. B.1, never a bare "Fig. 3"
  // that reads as the paper's Fig. 3
  if (typeof prefix === 'string') {
    const scheme = new RegExp('^' + prefix.replace(/[.*+?^${}()|[\]\\]/g, '\\$&') + '\\.\\d+$');
    for (const n of column.querySelectorAll('.caption-number')) {
      const label = (n.textContent || '').trim();
      const number = label.replace(/^(Fig\.|Table|Listing)\s+/, '');
      if (!prefix) problems.number_scheme.push(label + ' (this page numbers nothing)');
      else if (!scheme.test(number)) problems.number_scheme.push(label + ' (expected ' + prefix + '.n)');
    }
  }
  // a reference on the page ("Fig. 5.2") that names another number than its target's caption
  for (const a of column.querySelectorAll('a[href^="#"]')) {
    const text = (a.textContent || '').trim();
    if (!/^(Fig\.|Table|Listing) \S+$/.test(text)) continue;
    const target = document.getElementById(decodeURIComponent(a.getAttribute('href').slice(1)));
    const number = target && target.querySelector('.caption-number');
    if (number && number.textContent.trim() !== text) problems.wrong_number.push(text + ' links to ' + number.textContent.trim());
  }
  // a chapter number typed into a title that Sphinx numbers as well ("5. 5. Explorer") in the tab's
  // title, the page's heading, the navigation and the previous/next links
  const doubled = /(^|\s)(\d+(\.\d+)*\.)\s+\2(\s|$)/;
  const titles = [document.title, ...[...document.querySelectorAll(
    'article h1, nav a, .bd-sidebar-primary a, .prev-next-area a, .prev-next-title, .bd-breadcrumbs li')]
    .map(e => e.textContent || '')];
  for (const t of titles) {
    const line = t.replace(/\s+/g, ' ').trim();
    if (doubled.test(line)) problems.doubled_number.push(line.slice(0, 70));
  }
  // a label repeated next to itself ("(Section IV) (Section IV)": a link whose title carries it, and
  // the same label typed after the link)
  for (const e of column.querySelectorAll('p, li, h1, h2, h3, h4, figcaption, caption, summary')) {
    const m = (e.textContent || '').replace(/\s+/g, ' ').match(/(\([^()]{2,40}\))\s*\1/);
    if (m) problems.doubled_label.push(m[0]);
  }
  // words a reader sees at load: text, tables, captions; not code, math or collapsed blocks
  if (maxWords) {
    const skip = 'pre, code, script, style, mjx-container, .math, .headerlink, .prev-next-area, nav, summary, .toggle-details__summary, button';
    const walker = document.createTreeWalker(column, NodeFilter.SHOW_TEXT);
    let words = 0;
    for (let node = walker.nextNode(); node; node = walker.nextNode()) {
      const parent = node.parentElement;
      if (!parent || parent.closest(skip) || !shown(parent)) continue;
      words += (node.textContent.match(/[\p{L}\p{N}][\p{L}\p{N}\u2019'\u2010-\u2011.,-]*/gu) || []).length;
    }
    problems.words = words;
    if (words > maxWords) problems.too_many_words.push(words + ' words visible at load (at most ' + maxWords + ')');
  }
  for (const k of Object.keys(problems)) if (Array.isArray(problems[k])) problems[k] = [...new Set(problems[k])];
  return problems;
}
"""

# The page's geometry, at any width (the test runs it at 1280 and at 390 px). Returns, each a list of
# short descriptions: squashed_image (an image drawn at another aspect ratio than its own, beyond 2 %),
# equation_cut (a display equation cut on either side where no scrolling reaches the rest),
# equation_no_cue (one in a scroll box that does not show, on both of its edges, that it scrolls: a
# shadow fixed to the box, the book's tetherlib.css), and equation_scrolls (every equation that does
# not fit, cue or not: not a fault in itself; the test asks chapter 1's to fit).
LAYOUT_CHECKS_JS = r"""
() => {
  const column = document.querySelector('article.bd-article') || document.querySelector('main') || document.body;
  const columnBox = column.getBoundingClientRect();
  const found = {squashed_image: [], equation_cut: [], equation_no_cue: [], equation_scrolls: []};
  const short = (e) => (e.textContent || e.getAttribute('alt') || '').replace(/\s+/g, ' ').trim().slice(0, 50);
  for (const img of column.querySelectorAll('img')) {
    if (!img.getClientRects().length || !img.naturalWidth || !img.naturalHeight) continue;
    const s = getComputedStyle(img);
    const w = img.clientWidth - parseFloat(s.paddingLeft) - parseFloat(s.paddingRight);
    const h = img.clientHeight - parseFloat(s.paddingTop) - parseFloat(s.paddingBottom);
    if (w <= 0 || h <= 0) continue;
    const off = (w / h) / (img.naturalWidth / img.naturalHeight) - 1;
    if (Math.abs(off) > 0.02) found.squashed_image.push(Math.round(w) + ' × ' + Math.round(h) + ' px for a ' +
      img.naturalWidth + ' × ' + img.naturalHeight + ' image (' + (100 * off).toFixed(0) + ' %): ' + short(img));
  }
  // the background layers of a scroll box, split at the commas between them
  const layers = (value) => {
    const out = []; let depth = 0, start = 0;
    for (let i = 0; i < value.length; i++) {
      if (value[i] === '(') depth++; else if (value[i] === ')') depth--;
      else if (value[i] === ',' && depth === 0) { out.push(value.slice(start, i).trim()); start = i + 1; }
    }
    out.push(value.slice(start).trim());
    return out;
  };
  // a cue on the left and on the right edge: a gradient fixed to the box (background-attachment: scroll)
  // at that edge, which the content scrolls over
  const cues = (box) => {
    const s = getComputedStyle(box);
    const images = layers(s.backgroundImage), attachments = layers(s.backgroundAttachment), xs = layers(s.backgroundPositionX);
    const has = {left: false, right: false};
    images.forEach((image, i) => {
      if (!/gradient\(/.test(image) || attachments[i % attachments.length] !== 'scroll') return;
      const x = xs[i % xs.length];
      if (x === '0%' || x === 'left' || x === '0px') has.left = true;
      if (x === '100%' || x === 'right') has.right = true;
    });
    return has;
  };
  for (const e of column.querySelectorAll('mjx-container[display="true"]')) {
    if (!e.getClientRects().length) continue;                  // not displayed (a collapsed block)
    const name = short(e);
    let box = null;                                            // the nearest box that clips it sideways
    for (let a = e; a && a !== document.documentElement; a = a.parentElement) {
      if (getComputedStyle(a).overflowX !== 'visible') { box = a; break; }
    }
    const edge = box ? box.getBoundingClientRect() : columnBox;
    const extent = [e, ...e.querySelectorAll(':scope > mjx-math, mjx-labels')].map(x => x.getBoundingClientRect());
    const left = Math.min(...extent.map(r => r.left)), right = Math.max(...extent.map(r => r.right));
    const hidden = box && box.scrollWidth > box.clientWidth + 1;
    if (!(hidden || left < edge.left - 1 || right > edge.right + 1)) continue;   // it fits
    found.equation_scrolls.push(name);
    const scrolls = box && ['auto', 'scroll'].includes(getComputedStyle(box).overflowX);
    if (!scrolls) { found.equation_cut.push('cut, no scroll box: ' + name); continue; }
    if (left < edge.left - 1 && box.scrollLeft <= 0) {        // left of a scroll box's start: out of reach
      found.equation_cut.push('starts ' + Math.round(edge.left - left) + ' px left of its scroll box: ' + name);
      continue;
    }
    if (box.getBoundingClientRect().right > columnBox.right + 1) { found.equation_cut.push('its scroll box overflows the column: ' + name); continue; }
    const cue = cues(box);
    if (!cue.left || !cue.right) found.equation_no_cue.push('no scroll cue on the ' +
      (!cue.left && !cue.right ? 'left or the right' : !cue.left ? 'left' : 'right') + ': ' + name);
  }
  return found;
}
"""

# Links to other pages of the book: each a page and an anchor that exist, and a numbered reference
# ("Fig. B.2", as {numref} writes it) names the number its target's caption carries.
INTERNAL_LINKS_JS = r"""
async () => {
  const here = location.href.split('#')[0];
  const targets = new Map();                      // URL -> the texts of the numbered links to it
  for (const a of document.querySelectorAll('article a[href], nav a[href]')) {
    const url = new URL(a.getAttribute('href'), location.href);
    if (url.origin !== location.origin || url.href.split('#')[0] === here) continue;
    if (!targets.has(url.href)) targets.set(url.href, new Set());
    const text = (a.textContent || '').trim();
    if (/^(Fig\.|Table|Listing) \S+$/.test(text)) targets.get(url.href).add(text);
  }
  const pages = new Map(), parsed = new Map();
  const missing = [];
  for (const [target, texts] of targets) {
    const [url, hash] = [target.split('#')[0], target.split('#')[1] || ''];
    if (!pages.has(url)) {
      const response = await fetch(url);
      pages.set(url, response.ok ? await response.text() : response.status);
    }
    const page = pages.get(url);
    const id = decodeURIComponent(hash);
    if (typeof page === 'number') missing.push(url + ' (' + page + ')');
    else if (hash && url.endsWith('.html') && !page.includes('id="' + id + '"')) missing.push(target);
    else if (hash && texts.size) {
      if (!parsed.has(url)) parsed.set(url, new DOMParser().parseFromString(page, 'text/html'));
      const element = parsed.get(url).getElementById(id);
      const number = element && element.querySelector('.caption-number');
      for (const text of texts) {
        if (number && number.textContent.trim() !== text) missing.push(target + ' (the link says ' + text + ', the target is ' + number.textContent.trim() + ')');
      }
    }
  }
  return [...new Set(missing)];
}
"""

NARROW = {"width": 390, "height": 844}


def page_title(name):
    """The first line of a page's source (``book/a2_convergence_details``): its title, "# ..."."""
    notebook = ROOT / f"{name}.ipynb"
    if notebook.exists():
        first = json.loads(notebook.read_text())["cells"][0]["source"]
        text = "".join(first) if isinstance(first, list) else first
    else:
        text = (ROOT / f"{name}.md").read_text()
    return text.lstrip().splitlines()[0]


def number_prefixes():
    """What each page's figure and table numbers start with, by the path of its HTML: a chapter's number
    in the numbered parts ("5"), an appendix's letter (its title, "Appendix B: ..."), the prefix
    _config.yml gives a page (``tetherlib_number_prefixes``: the front page's "0"), or "" for a page that
    numbers nothing (``tetherlib_unnumbered``: the reference pages). The scheme of _ext/numbering.py,
    read from the sources it reads, so that the built book is checked against them."""
    import yaml

    config = yaml.safe_load((ROOT / "_config.yml").read_text())["sphinx"]["config"]
    prefixes = {f"{name}.html": str(value) for name, value in config.get("tetherlib_number_prefixes", {}).items()}
    prefixes.update({f"{name}.html": "" for name in config.get("tetherlib_unnumbered", [])})
    toc = yaml.safe_load((ROOT / "_toc.yml").read_text())
    chapter = 0
    for part in toc.get("parts", []):
        for entry in part["chapters"]:
            path = f"{entry['file']}.html"
            if part.get("numbered"):
                chapter += 1
                prefixes[path] = str(chapter)
            elif path not in prefixes:
                letter = re.match(r"# Appendix ([A-Z])\b", page_title(entry["file"]))
                prefixes[path] = letter.group(1) if letter else None
    return prefixes


def page_problems(page, max_words=0, words=None, number_prefix=None):
    """What the reader must not see on this page, by check (empty lists when clean); ``max_words``
    (0: none) limits the words visible at load, and ``words[page.url]`` (a dict, if given) is set to
    their count; ``number_prefix`` (see :func:`number_prefixes`; None: not checked) is what the page's
    figure and table numbers must start with."""
    found = page.evaluate(PAGE_CHECKS_JS, {"maxWords": max_words, "numberPrefix": number_prefix})
    count = found.pop("words", None)
    if words is not None and count is not None:
        words[page.url] = count
    return {name: items for name, items in found.items() if items}


def visible_words(page):
    """Words a reader sees on the page at load (text, tables, captions; not code, math, collapsed blocks)."""
    return page.evaluate(PAGE_CHECKS_JS, {"maxWords": 10**9})["words"]


def layout_problems(page, fit_equations=False):
    """The page's geometry at the viewport's present width (LAYOUT_CHECKS_JS), by check, only those that
    found something; ``fit_equations``: every display equation must fit, without scrolling."""
    found = page.evaluate(LAYOUT_CHECKS_JS)
    scrolls = found.pop("equation_scrolls")
    if fit_equations:
        found["equation_does_not_fit"] = scrolls
    return {name: items for name, items in found.items() if items}


def narrow_overflow(page):
    """How far the page is wider than a 390 px viewport (0 when it fits)."""
    page.set_viewport_size(NARROW)
    page.wait_for_timeout(300)
    return page.evaluate("() => Math.max(document.documentElement.scrollWidth, document.body.scrollWidth)") - NARROW["width"]


VISIBLE_WORDS = {}
"""Words visible at load, by URL, as counted by :func:`test_chapter_renders_offline` (at 1280 px): the
book's total (:func:`test_book_total_words`) adds them up instead of loading every page a second time."""


def shot_name(path, width):
    return path.replace("/", "_").replace(".html", f"_{width}.png")


#: Pages whose display equations all fit a 390 px phone, broken with ``aligned`` rather than scrolled
#: (chapter 1's equations of motion; elsewhere a long equation may scroll, with its cue).
FIT_AT_390 = {"book/01_model.html"}


@pytest.mark.parametrize("path", ["index.html"] + chapter_pages())
def test_chapter_renders_offline(browser, site, path):
    """Every page, at 1280 and 390 px: nothing a reader must not see (PAGE_CHECKS_JS, LAYOUT_CHECKS_JS),
    its figures and tables numbered in the book's one scheme (:func:`number_prefixes`)."""
    context, page, recorder = open_page(browser, site + path)
    try:
        assert_rendered(page)
        page.wait_for_timeout(300)
        shown = urlparse(page.url).path[len(urlparse(site).path):]    # index.html redirects to the root page
        SHOTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(SHOTS / shot_name(path, 1280)), full_page=True)
        problems = page_problems(page, MAX_PAGE_WORDS if word_limited(path) else 0, words=VISIBLE_WORDS,
                                 number_prefix=number_prefixes().get(shown))
        problems.update(layout_problems(page))
        missing = page.evaluate(INTERNAL_LINKS_JS)
        overflow = narrow_overflow(page)
        narrow = layout_problems(page, fit_equations=shown in FIT_AT_390)
        page.screenshot(path=str(SHOTS / shot_name(path, 390)), full_page=True)
        recorder.assert_clean()
        assert problems == {}, f"{path} at 1280 px: {problems}"
        assert narrow == {}, f"{path} at {NARROW['width']} px: {narrow}"
        assert missing == [], f"{path}: links to pages or anchors that do not exist, or numbered wrongly: {missing}"
        assert overflow <= 0, f"{path} is {overflow} px wider than a {NARROW['width']} px viewport"
    finally:
        context.close()


def test_book_total_words(browser, site):
    """What a reader sees at load across the book's pages (appendices and the bibliography exempt) is at
    most MAX_BOOK_WORDS words (each page's count from :func:`test_chapter_renders_offline` where it ran
    in this process, else counted here)."""
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    try:
        page = context.new_page()
        counts = {}
        for path in [toc_pages()[0][0]] + chapter_pages():      # the root itself, not index.html (a redirect)
            if word_limited(path):
                if site + path not in VISIBLE_WORDS:
                    page.goto(site + path, wait_until="load")
                    page.wait_for_load_state("networkidle")
                    VISIBLE_WORDS[site + path] = visible_words(page)
                counts[path] = VISIBLE_WORDS[site + path]
        total = sum(counts.values())
        assert total <= MAX_BOOK_WORDS, f"{total} words visible at load (at most {MAX_BOOK_WORDS}): {counts}"
    finally:
        context.close()


PIXEL = "data:image/png;base64,iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8BQDwAEhQGAhKmMIQAAAABJRU5ErkJggg=="

BAD_PAGE = f"""<!doctype html><html><head><meta name="viewport" content="width=device-width">
<script type="application/vnd.jupyter.widget-state+json">{{"state": {{"a": {{"model_name": "FloatProgressModel"}}}}}}</script>
<style>article {{ width: 600px; }} .wide {{ width: 2000px; }} .scrolls {{ display: block; max-width: 100%; overflow-x: auto; }}</style></head>
<body><main><article class="bd-article"><section><h1>A chapter</h1>
<div class="cell docutils container"><div class="cell_input">x = 1</div>
<div class="cell_output"><div class="output stderr">UserWarning: Message serialization failed</div>
<div class="output text_plain"><pre>written to /work/main/.cache/x.npz</pre></div>
<div class="output text_plain"><p>sweep 100%|##########| 9/9 [00:01&lt;00:00]</p></div>
<p>identical: True</p>
<table><tr><td><div class="wide">a table wider than the column</div></td></tr></table>
<table class="scrolls"><tr><td><div class="wide">a table that scrolls inside the column</div></td></tr></table>
<img src="{PIXEL}" alt="a figure without a caption">
<figure><img src="{PIXEL}" alt="a numbered figure"><figcaption><p><span class="caption-number">Fig. 1.1 </span>Fine.</p></figcaption></figure>
<figure><img src="{PIXEL}" alt="a caption without a number"><figcaption><p>No number.</p></figcaption></figure>
</div></div>
<mjx-container display="true" style="display:block; overflow:hidden"><div class="wide">x = a very long equation</div></mjx-container>
<div style="display:flex; justify-content:center; width:300px"><mjx-container display="true" style="flex-shrink:0">
<mjx-math style="display:block; width:800px">a centred equation whose start is off-screen</mjx-math></mjx-container></div>
<p><span class="xref std std-doc">03_nondimensional</span> and <a href="#nowhere">a dangling anchor</a></p>
<p>As shown by {{cite:p}}`nokey2000` and by <span class="bibtex-citation" id="id3">[]</span>, unlike
<span class="bibtex-citation" id="id4">[<a class="reference internal" href="references.html#id5">1</a>]</span>.</p>
<section><h2>Findings</h2>
<div class="cell docutils container tag_parameters"><div class="cell_input"><pre>step_deg = 5.0</pre></div></div>
<pre>.venv/bin/papermill -k python3 book/x.ipynb out.ipynb</pre>
<details><summary>Reproduce</summary><pre>.venv/bin/papermill collapsed, allowed</pre></details></section>
<section><h2>Last section</h2><pre>.venv/bin/papermill in the last section, allowed</pre></section>
<form class="bd-search">one</form><button class="search-button-field">two</button>
</section></article></main></body></html>"""

# Words visible at load: 9 (three in the text, two in the table, four in the caption "Fig. 1 six
# seven"); the code, the equation, the collapsed block and the hidden paragraph do not count.
WORDS_PAGE = f"""<!doctype html><html><body><main><article class="bd-article">
<p>one two three</p><pre>code code code</pre><mjx-container display="true">x y z</mjx-container>
<details><summary>more</summary><p>hidden hidden hidden</p></details><p style="display:none">gone gone</p>
<table><tr><td>four five</td></tr></table>
<figure><img src="{PIXEL}" alt="a figure"><figcaption><p><span class="caption-number">Fig. 1 </span>six seven</p></figcaption></figure>
</article></main></body></html>"""


# Numbering, checked as chapter 5 ("5"): two unnumbered tables (one collapsed; a widget's own table does
# not count), a bare "Fig. 3", a reference that names another number than its target, the chapter
# number twice in the tab's title and in the navigation, a label twice.
NUMBERING_PAGE = f"""<!doctype html><html><head><title>5. 5. Explorer — a book</title></head><body>
<nav class="bd-sidebar-primary"><a href="#">5. 5. Explorer</a> <a href="#">6. Where full deployment begins</a></nav>
<main><article class="bd-article"><section><h1>Explorer</h1>
<p>As in The dimensional study (Section IV) (Section IV): <a href="#tab-ok"><span>Table 5.1</span></a> and
<a href="#fig-ok"><span>Fig. 5.2</span></a>.</p>
<table id="tab-ok"><caption><span class="caption-number">Table 5.1 </span>Numbered.</caption><tr><td>a</td></tr></table>
<details><summary>more</summary><table><tr><td>an unnumbered table in a collapsed block</td></tr></table></details>
<table><caption>A caption without a number</caption><tr><td>b</td></tr></table>
<figure id="fig-ok"><img src="{PIXEL}" alt="one"><figcaption><p><span class="caption-number">Fig. 5.1 </span>Fine.</p></figcaption></figure>
<figure><img src="{PIXEL}" alt="two"><figcaption><p><span class="caption-number">Fig. 3 </span>A bare number.</p></figcaption></figure>
<div class="jupyter-widgets"><table><tr><td>a widget's own table</td></tr></table></div>
</section></article></main></body></html>"""

# At 390 px: a squashed image, equations in scroll boxes without a cue on both edges (none, the right
# one only), cut ones (a box that hides the rest, no box at all, a centred flex row and a reversed one
# that push its start out of reach), one that scrolls with both cues, and one that fits.
LAYOUT_PAGE = f"""<!doctype html><html><head><meta name="viewport" content="width=device-width"><style>
body {{ margin: 0; }} article {{ padding: 0 16px; }} .box {{ overflow-x: auto; }}
mjx-container {{ display: block; }} mjx-math {{ display: inline-block; }} .w {{ width: 800px; }} .n {{ width: 100px; }}
.right {{ background: radial-gradient(farthest-side at 100% 50%, rgba(0,0,0,.3), transparent) right center / 12px 100% no-repeat scroll; }}
.cue {{ background: radial-gradient(farthest-side at 0 50%, rgba(0,0,0,.3), transparent) left center / 12px 100% no-repeat scroll,
                   radial-gradient(farthest-side at 100% 50%, rgba(0,0,0,.3), transparent) right center / 12px 100% no-repeat scroll; }}
</style></head><body><main><article class="bd-article">
<figure><img src="{PIXEL}" alt="squashed" style="width: 300px; height: 100px"><figcaption>3:1 for a 1:1 image</figcaption></figure>
<img src="{PIXEL}" alt="square" style="width: 100px; height: 100px">
<div class="box"><mjx-container display="true"><mjx-math class="w">no cue</mjx-math></mjx-container></div>
<div class="box right"><mjx-container display="true"><mjx-math class="w">a cue on the right only</mjx-math></mjx-container></div>
<div class="box cue"><mjx-container display="true"><mjx-math class="w">both cues: fine</mjx-math></mjx-container></div>
<div style="overflow: hidden"><mjx-container display="true"><mjx-math class="w">hidden</mjx-math></mjx-container></div>
<mjx-container display="true"><mjx-math class="w">no box at all</mjx-math></mjx-container>
<div style="display: flex; justify-content: center; width: 300px"><mjx-container display="true" style="flex-shrink: 0">
<mjx-math class="w">centred, its start off-screen</mjx-math></mjx-container></div>
<div class="box cue" style="display: flex; flex-direction: row-reverse"><mjx-container display="true" style="flex-shrink: 0">
<mjx-math class="w">reversed, its start out of reach</mjx-math></mjx-container></div>
<mjx-container display="true"><mjx-math class="n">fits</mjx-math></mjx-container>
</article></main></body></html>"""


def test_numbering_checks_catch_a_bad_page(browser):
    """The numbering checks of PAGE_CHECKS_JS fail on every kind of defect they look for, and pass the
    page once it is numbered in one scheme."""
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    page = context.new_page()
    try:
        page.set_content(NUMBERING_PAGE)
        problems = page_problems(page, number_prefix="5")
        assert set(problems) == {"unnumbered_table", "number_scheme", "wrong_number", "doubled_number",
                                 "doubled_label"}, problems
        assert len(problems["unnumbered_table"]) == 2, problems["unnumbered_table"]
        assert problems["number_scheme"] == ["Fig. 3 (expected 5.n)"]
        assert problems["wrong_number"] == ["Fig. 5.2 links to Fig. 5.1"]
        assert len(problems["doubled_number"]) == 2, problems["doubled_number"]   # the tab's title, the sidebar
        assert problems["doubled_label"] == ["(Section IV) (Section IV)"]
        assert len(page_problems(page, number_prefix="")["number_scheme"]) == 3     # a page that numbers nothing
        assert "unnumbered_table" not in page_problems(page, number_prefix=None)     # not checked
        fixed = (NUMBERING_PAGE.replace("5. 5. ", "5. ").replace(" (Section IV) (Section IV)", " (Section IV)")
                 .replace("Fig. 5.2</span>", "Fig. 5.1</span>").replace('"caption-number">Fig. 3 ', '"caption-number">Fig. 5.2 ')
                 .replace("<details><summary>more</summary><table>", '<details><summary>more</summary><table><caption>'
                          '<span class="caption-number">Table 5.2 </span>Collapsed.</caption>')
                 .replace("<caption>A caption", '<caption><span class="caption-number">Table 5.3 </span>A caption'))
        page.set_content(fixed)
        assert page_problems(page, number_prefix="5") == {}
    finally:
        context.close()


def test_layout_checks_catch_a_bad_page(browser):
    """LAYOUT_CHECKS_JS at 390 px: a squashed image, an equation cut on either side, an equation that
    scrolls without a cue on both edges; a scrolling equation with both cues passes, as does one that fits,
    unless every equation must fit."""
    context = browser.new_context(viewport=NARROW)
    page = context.new_page()
    try:
        page.set_content(LAYOUT_PAGE)
        problems = layout_problems(page)
        assert set(problems) == {"squashed_image", "equation_cut", "equation_no_cue"}, problems
        assert len(problems["squashed_image"]) == 1 and "300 × 100 px" in problems["squashed_image"][0]
        assert [p.split(":")[0] for p in problems["equation_no_cue"]] == [
            "no scroll cue on the left or the right", "no scroll cue on the left"], problems["equation_no_cue"]
        assert len(problems["equation_cut"]) == 4, problems["equation_cut"]
        assert any("left of its scroll box" in p for p in problems["equation_cut"]), problems["equation_cut"]
        assert len(layout_problems(page, fit_equations=True)["equation_does_not_fit"]) == 7
    finally:
        context.close()


def test_checks_catch_a_bad_page(browser, tmp_path):
    """Every check above fails on a page that has the defect (a check that cannot fail proves nothing)."""
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    page = context.new_page()
    try:
        page.set_content(BAD_PAGE)
        problems = page_problems(page, max_words=20)
        assert set(problems) == {"stderr", "machine_path", "progress_bar", "clipped", "unresolved_reference",
                                 "raw_value", "open_code", "search_boxes", "uncaptioned_image", "table_cut",
                                 "rerun_machinery", "unresolved_citation", "too_many_words"}, problems
        assert len(problems["clipped"]) == 2, problems["clipped"]    # the table and the equation
        assert len(problems["progress_bar"]) == 2                    # the tqdm text and the widget state
        assert len(problems["uncaptioned_image"]) == 2, problems["uncaptioned_image"]  # no figure; no number
        assert len(problems["table_cut"]) == 2, problems["table_cut"]  # overflowing, and scrolling, at 1280 px
        assert len(problems["rerun_machinery"]) == 2, problems["rerun_machinery"]  # open cell and command
        assert len(problems["unresolved_citation"]) == 2, problems["unresolved_citation"]  # raw role, no key
        assert narrow_overflow(page) > 0                             # 600 px article in a 390 px viewport
        narrow = layout_problems(page)
        assert list(narrow) == ["equation_cut"] and len(narrow["equation_cut"]) == 2, narrow  # hidden; off-screen
        page.set_viewport_size({"width": 1280, "height": 900})
        page.set_content(WORDS_PAGE)
        assert visible_words(page) == 9
        assert page_problems(page, max_words=9) == {} and "too_many_words" in page_problems(page, max_words=8)
        (tmp_path / "ok.html").write_text('<p id="here">here</p><figure id="fig"><figcaption><span class="caption-number">'
                                          'Fig. 2.1 </span>A figure.</figcaption></figure>')
        (tmp_path / "links.html").write_text('<article><a href="ok.html#here">fine</a> <a href="ok.html#gone">no anchor</a> '
                                             '<a href="missing.html">no page</a> <a href="ok.html#fig">Fig. 2.1</a> '
                                             '<a href="ok.html#fig">Fig. 2.2</a></article>')
        with serve_directory(tmp_path) as url:
            page.goto(url + "links.html")
            missing = page.evaluate(INTERNAL_LINKS_JS)
            assert sorted(missing) == [url + "missing.html (404)", url + "ok.html#fig (the link says Fig. 2.2, the target "
                                       "is Fig. 2.1)", url + "ok.html#gone"], missing
            page.goto(url + "ok.html")
            clean = page_problems(page, max_words=10)
            assert clean == {} and layout_problems(page) == {}, clean
    finally:
        context.close()
