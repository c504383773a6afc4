"""The built book in headless Chromium, offline: every chapter renders, nothing leaves 127.0.0.1.

Builds the book (``tools/build_book.py``) unless ``TETHERLIB_REUSE_BOOK=1`` and ``_build/html``
exists (``.ci/run`` builds it with ``make book`` just before). Needs Debian's ``chromium``
(``make test`` installs it); playwright drives it through ``executable_path`` and never
downloads a browser. Screenshots go to ``test-artifacts/browser/``. The ``site`` and ``browser``
fixtures live in ``tests/conftest.py`` (shared with ``tests/test_explorer_browser.py``).
"""

from pathlib import Path
from urllib.parse import urlparse

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHOTS = ROOT / "test-artifacts" / "browser"

pytestmark = [pytest.mark.browser, pytest.mark.slow]


def chapter_pages():
    from test_book import NOTEBOOKS

    return [f"{name}.html" for name in NOTEBOOKS]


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
    if page.locator(".math").count():
        page.wait_for_function("() => window.MathJax && MathJax.startup && MathJax.startup.promise", timeout=30000)
        page.evaluate("() => MathJax.startup.promise")
        untypeset = page.evaluate("() => [...document.querySelectorAll('.math')]"
                                  ".filter(e => !e.querySelector('mjx-container')).map(e => e.textContent.slice(0, 60))")
        assert untypeset == [], f"equations not rendered: {untypeset}"
        assert page.locator("mjx-merror").count() == 0
    broken = page.evaluate("() => [...document.querySelectorAll('main img')]"
                           ".filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.src.slice(0, 80))")
    assert broken == [], f"images not rendered: {broken}"
    if page.locator(".jupyter-widgets-view, script[type='application/vnd.jupyter.widget-view+json']").count():
        page.wait_for_function("() => document.querySelectorAll('.widget-error, .jupyter-widgets-error').length === 0")


@pytest.mark.parametrize("path", ["index.html"] + chapter_pages())
def test_chapter_renders_offline(browser, site, path):
    context, page, recorder = open_page(browser, site + path)
    try:
        assert_rendered(page)
        page.wait_for_timeout(300)
        SHOTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(SHOTS / (path.replace("/", "_").replace(".html", ".png"))), full_page=True)
        recorder.assert_clean()
    finally:
        context.close()

