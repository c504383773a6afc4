"""The explorer's maps over Web Workers, in headless Chromium: the same bits as in one thread, and as the library's.

The page splits a map's trajectories over workers (``makePool`` in ``tetherlib/explorer.js``) made from
the module's own source; here the module is loaded from a blob URL, as anywidget does in JupyterLab
(``tools/explorer_harness.py``), so no built book is needed.  Every comparison is to the bit.
"""

import math

import numpy as np
import pytest
from explorer_harness import open_explorer, widget_state
from test_explorer import DIP_PAIR, PAIRS, settings

import tetherlib
from tetherlib import explorer
from tetherlib.core.stepper import method_constants

pytestmark = [pytest.mark.browser, pytest.mark.slow]

# pool.map against deploymentMap for each case: mismatching entries (final length, outcome, steps), AD and
# PFD, and the worst/best IPs; `size` workers (0: the browser's cores).
COMPARE = """async ([method, cases, size, replaceWorker]) => {
  if (replaceWorker === "throws") window.Worker = class { constructor() { throw new Error("no workers here"); } };
  if (replaceWorker === "fails") {   // a worker whose script never runs: an error event after creation
    window.Worker = class { constructor() { setTimeout(() => this.onerror && this.onerror(new Event("error")), 0); }
                            postMessage() {} terminate() {} };
  }
  if (replaceWorker === "none") delete window.Worker;
  const m = window.explorerModule, kernel = m.makeKernel(method), pool = m.makePool(method, size);
  if (!pool) return { pool: null };
  const rows = [];
  for (const [lp0, tension, stepDeg, settings] of cases) {
    const [inPool, alone] = [await pool.map(lp0, tension, stepDeg, settings), m.deploymentMap(kernel, lp0, tension, stepDeg, settings)];
    let differ = 0;
    for (let k = 0; k < alone.finalLength.length; k++) {
      if (!Object.is(inPool.finalLength[k], alone.finalLength[k]) || inPool.outcome[k] !== alone.outcome[k] ||
          inPool.steps[k] !== alone.steps[k]) differ += 1;
    }
    rows.push({ n: alone.n, differ, same: Object.is(inPool.ad, alone.ad) && Object.is(inPool.pfd, alone.pfd) &&
                JSON.stringify([inPool.worst, inPool.best, inPool.extremes, inPool.trajectories]) ===
                JSON.stringify([alone.worst, alone.best, alone.extremes, alone.trajectories]) });
  }
  const workers = pool.workers;
  pool.terminate();
  return { pool: true, workers, rows, cores: navigator.hardwareConcurrency, cap: m.MAX_WORKERS };
}"""


@pytest.fixture
def page(browser):
    context = browser.new_context()
    page = context.new_page()
    errors = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto("about:blank")
    page.evaluate("async source => { window.explorerModule = await import(URL.createObjectURL("
                  "new Blob([source], { type: 'text/javascript' }))); }", explorer.ESM.read_text())
    yield page
    context.close()
    assert errors == [], errors


def cases():
    fine = [(lp0, tension, 5.0, settings()) for lp0, tension in PAIRS]
    return fine + [(*DIP_PAIR, 2.5, settings()), (2.02, 2.87, 1.0, settings()),
                   (0.37, 0.55, 5.0, {**settings(1e-6, 1e-9), "drag": 0.5}), (6.66, 41.3, 2.5, settings(1e-6, 1e-9))]


@pytest.mark.parametrize("size", [0, 3])
def test_workers_give_the_in_thread_maps_bit_for_bit(page, size):
    result = page.evaluate(COMPARE, [method_constants(), cases(), size, ""])
    assert result["workers"] == (size or min(result["cores"], result["cap"])) >= 1
    assert [r["n"] for r in result["rows"]] == [37] * len(PAIRS) + [73, 181, 37, 73]
    assert [r["differ"] for r in result["rows"]] == [0] * len(cases())
    assert all(r["same"] for r in result["rows"])


@pytest.mark.parametrize("replace", ["throws", "fails"])
def test_where_workers_fail_the_map_is_computed_in_the_thread(page, replace):
    result = page.evaluate(COMPARE, [method_constants(), cases()[:2], 2, replace])
    assert result["workers"] == 0
    assert [r["differ"] for r in result["rows"]] == [0, 0] and all(r["same"] for r in result["rows"])


def test_without_worker_there_is_no_pool(page):
    assert page.evaluate(COMPARE, [method_constants(), [], 0, "none"]) == {"pool": None}


def shown_map(page):
    return page.evaluate("() => window.explorerRoot.tetherlibLastMap")


def assert_library_map(shown):
    expected = tetherlib.deployment_map(shown["lp0"], shown["tension"], shown["stepDeg"], shown["rtol"], shown["atol"],
                                        initial_length=shown["initialLength"])
    final = np.array([math.nan if v is None else v for v in shown["finalLength"]]).reshape(expected.final_length.shape)
    np.testing.assert_array_equal(final, expected.final_length)
    np.testing.assert_array_equal(np.array(shown["outcome"]).reshape(expected.outcome.shape), expected.outcome)
    assert shown["ad"] == expected.average_deployment and shown["pfd"] == expected.full_deployment


def test_the_widget_maps_over_workers_are_the_librarys(browser):
    context = browser.new_context()
    page = context.new_page()
    try:
        open_explorer(page, widget_state(step_deg=5.0))
        first = shown_map(page)
        assert first["workers"] >= 1 and first["n"] == 37
        assert_library_map(first)
        # the 1° grid asked for, and a pair typed while it is computed: the map shown last is the pair's at 1°
        page.evaluate("() => { const s = window.explorerRoot.querySelector('.tl-step'); s.value = '1';"
                      " s.dispatchEvent(new Event('change')); }")
        box = page.locator(".tl-number-lp0")
        box.fill("2.02")
        box.press("Enter")
        page.wait_for_function("() => { const m = window.explorerRoot.tetherlibLastMap;"
                               " return m.n === 181 && m.lp0 === 2.02; }", timeout=60000)
        page.wait_for_timeout(300)   # nothing computed after it
        last = shown_map(page)
        assert last["n"] == 181 and last["lp0"] == 2.02 and last["workers"] >= 1
        assert "worker" in page.locator(".tl-point").text_content()
        assert_library_map(last)
    finally:
        context.close()
