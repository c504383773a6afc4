"""The book's explorer page in headless Chromium, offline: the map computed in the page is the library's.

Uses the built book like ``tests/test_browser.py`` (whose fixtures it imports): ``make test`` builds
it, or reuses ``_build/html`` with ``TETHERLIB_REUSE_BOOK=1``. The page's integration settings
(tolerances, IP step) are read from the page itself, so the check holds whatever parameters the
chapter was built with.

The page's maps are the library's to the bit (final lengths, hence AD, summed in NumPy's order): Chromium's
V8 computes ``Math.pow``, ``Math.sin`` and ``Math.cos`` as glibc does, where Node's older V8 (``tests/test_explorer.py``)
differs in the last bits.
"""

import base64
import contextlib
import json
import math
import re

import numpy as np
import pytest
from test_browser import SHOTS, Recorder, open_page
from test_explorer import PAIRS

import tetherlib
from tetherlib import explorer as explorer_module

pytestmark = [pytest.mark.browser, pytest.mark.slow]

PAGE = "book/05_explorer.html"
ROOT_SELECTOR = ".tetherlib-explorer"
# The attitude map's plot frame inside its 330 × 310 canvas (explorer.js, BOX).
FRAME = {"left": 44, "top": 8, "right": 8, "bottom": 34, "width": 330, "height": 310}


@contextlib.contextmanager
def explorer(browser, site, width=1280, shot=None):
    """(page, root locator) of the explorer page; on leaving: screenshot ``shot``, no errors, no external requests."""
    context, page, recorder = open_page(browser, site + PAGE)
    try:
        if width != 1280:
            page.set_viewport_size({"width": width, "height": 900})
        page.wait_for_selector(ROOT_SELECTOR + " .tl-ad", timeout=30000)
        page.wait_for_function("s => document.querySelector(s).tetherlibLastMap", arg=ROOT_SELECTOR, timeout=30000)
        view = page.locator(ROOT_SELECTOR).first
        yield page, view
        if shot:
            SHOTS.mkdir(parents=True, exist_ok=True)
            view.screenshot(path=str(SHOTS / shot))
        recorder.assert_clean()
    finally:
        context.close()


def last_map(page):
    return page.evaluate("s => document.querySelector(s).tetherlibLastMap", ROOT_SELECTOR)


def wait_for_pair(page, lp0, tension):
    page.wait_for_function("([s, lp0, tension]) => { const m = document.querySelector(s).tetherlibLastMap;"
                           " return m && m.lp0 === lp0 && m.tension === tension; }",
                           arg=[ROOT_SELECTOR, lp0, tension], timeout=30000)
    return last_map(page)


def library_map(shown):
    return tetherlib.deployment_map(shown["lp0"], shown["tension"], shown["stepDeg"], shown["rtol"], shown["atol"],
                                    initial_length=shown["initialLength"])


def assert_same_map(shown, expected):
    final = np.array([math.nan if v is None else v for v in shown["finalLength"]]).reshape(expected.final_length.shape)
    difference = float(np.max(np.abs(final - expected.final_length)))
    assert difference == 0.0, f"page and library differ by {difference:.2e} at {shown['lp0']}, {shown['tension']}"
    np.testing.assert_array_equal(np.array(shown["outcome"]).reshape(expected.outcome.shape), expected.outcome)
    assert shown["ad"] == expected.average_deployment, "the page's AD is the library's to the bit"
    assert shown["pfd"] == expected.full_deployment
    return difference


def extremes_text(ties):
    """The readout of the worst and best IP, written from explorer.extremes (the library's map)."""
    def part(name, x):
        ip = f"(θ₀, φ₀) = ({x['pitch_deg']:g}°, {x['roll_deg']:g}°)"
        where = f"at {ip}" if x["count"] == 1 else f"at {x['count']} IPs (tied), shown: {ip}"
        return f"{name} L̃ = {x['final_length']:.4f} {where}"
    if ties["all_equal"]:
        return f"every IP ends at L̃ = {ties['best']['final_length']:.4f} (all {ties['best']['count']} tied)"
    return f"{part('worst', ties['worst'])}; {part('best', ties['best'])}"


def test_typed_pairs_give_the_library_maps(browser, site):
    with explorer(browser, site, shot="explorer_typed_pair.png") as (page, view):
        boxes = view.locator("input[type=number]")
        differences = []
        for lp0, tension in PAIRS:
            boxes.nth(0).fill(str(lp0))
            boxes.nth(0).press("Enter")
            boxes.nth(1).fill(str(tension))
            boxes.nth(1).press("Enter")
            shown = wait_for_pair(page, lp0, tension)
            expected = library_map(shown)
            differences.append(assert_same_map(shown, expected))
            assert view.locator(".tl-ad").text_content() == f"AD = {shown['ad']:.2f} %"
            assert view.locator(".tl-pfd").text_content() == f"PFD = {expected.full_deployment:.2f} %"
            ties = explorer_module.extremes(expected.final_length, expected.outcome, expected.pitch_deg,
                                            expected.roll_deg)
            assert view.locator(".tl-extremes").text_content() == extremes_text(ties)
            assert view.locator(".tl-number-lp0").input_value() == str(lp0), "the box shows the pair computed"
        print(f"\nlargest per-IP difference page − library over {len(PAIRS)} typed pairs: {max(differences):.1e}")


def test_a_drag_computes_only_the_latest_position(browser, site):
    with explorer(browser, site) as (page, view):
        # twenty slider positions arriving faster than maps: one map, for the last of them
        counted = page.evaluate("""s => new Promise(resolve => {
            const root = document.querySelector(s), slider = root.querySelector('.tl-slider-tension');
            let maps = [];
            root.addEventListener('tetherlib-map', e => maps.push(e.detail.tension));
            for (let k = 0; k < 20; k++) {
              slider.value = String(-0.5 + 0.1 * k);
              slider.dispatchEvent(new Event('input'));
            }
            setTimeout(() => resolve({maps, last: Math.pow(10, parseFloat(slider.value))}), 1500);
        })""", ROOT_SELECTOR)
        last = float(f"{counted['last']:.4g}")   # a drag sets the slider's value to 4 significant digits
        assert counted["maps"] == [last]
        # a real drag with the mouse ends on the map of where the slider was let go
        slider = view.locator(".tl-slider-lp0")
        slider.scroll_into_view_if_needed()
        box = slider.bounding_box()
        y = box["y"] + box["height"] / 2
        page.mouse.move(box["x"] + 0.2 * box["width"], y)
        page.mouse.down()
        for fraction in np.linspace(0.2, 0.7, 12):
            page.mouse.move(box["x"] + fraction * box["width"], y)
        page.mouse.up()
        page.wait_for_timeout(500)
        lp0 = float(f"{10 ** float(slider.input_value()):.4g}")
        shown = last_map(page)
        assert shown["lp0"] == lp0 and view.locator("input[type=number]").nth(0).input_value() == str(lp0)
        assert_same_map(shown, library_map(shown))


def test_clicking_an_ip_shows_its_trajectory(browser, site):
    with explorer(browser, site, shot="explorer_trajectory.png") as (page, view):
        boxes = view.locator("input[type=number]")
        boxes.nth(0).fill("2.02")
        boxes.nth(1).fill("2.87")
        shown = wait_for_pair(page, 2.02, 2.87)
        n, angles = shown["n"], np.linspace(-90, 90, shown["n"])
        canvas = view.locator(".tl-attitude-map")
        rect = canvas.bounding_box()
        plot_w = FRAME["width"] - FRAME["left"] - FRAME["right"]
        plot_h = FRAME["height"] - FRAME["top"] - FRAME["bottom"]
        for i, j in [(n - 1 - n // 6, n // 4), (n // 2, n - 1)]:   # (θ₀ row i, φ₀ column j)
            x = (FRAME["left"] + (j + 0.5) / n * plot_w) * rect["width"] / FRAME["width"]
            y = (FRAME["top"] + (n - 1 - i + 0.5) / n * plot_h) * rect["height"] / FRAME["height"]
            canvas.click(position={"x": x, "y": y})
            run = page.evaluate("s => document.querySelector(s).tetherlibLastTrajectory", ROOT_SELECTOR)
            assert (run["pitchDeg"], run["rollDeg"]) == (angles[i], angles[j])
            expected = tetherlib.trajectory(2.02, 2.87, angles[i], angles[j], shown["rtol"], shown["atol"])
            assert run["steps"] == expected.steps and run["outcome"] == expected.outcome
            assert run["finalLength"] == pytest.approx(expected.final_length, abs=1e-9)
            assert run["finalLength"] == pytest.approx(shown["finalLength"][i * n + j], abs=1e-12)
            assert f"after {expected.steps} steps" in view.locator(".tl-trajectory-info").text_content()
        assert view.locator(".tl-trajectory").is_visible() and view.locator(".tl-path").is_visible()


def test_dimensional_panel_and_step_choice(browser, site):
    with explorer(browser, site) as (page, view):
        view.locator(".tl-dimensional summary").click()
        mission = {"altitude_km": 1000.0, "length_km": 2.4, "tension_mN": 185.0, "mass_kg": 10.0, "speed_mps": 3.0}
        for name, value in mission.items():
            view.locator(f".tl-dim-{name}").fill(str(value))
        lp0, tension = tetherlib.to_nondimensional(1000e3, 2400.0, 0.185, 10.0, 3.0)
        pair = page.evaluate("s => document.querySelector(s).tetherlibLastDimensional", ROOT_SELECTOR)
        assert pair["lp0"] == pytest.approx(lp0, rel=1e-13) and pair["tension"] == pytest.approx(tension, rel=1e-13)
        shown = wait_for_pair(page, pair["lp0"], pair["tension"])
        assert float(view.locator("input[type=number]").nth(0).input_value()) == pytest.approx(lp0, rel=1e-5)
        # a typed pair: the panel follows (h, L_f, m̄ kept; T₀ and L̇₀ from Eq. 7)
        boxes = view.locator("input[type=number]")
        boxes.nth(0).fill("2.02")
        boxes.nth(1).fill("2.87")
        wait_for_pair(page, 2.02, 2.87)
        speed = float(view.locator(".tl-dim-speed_mps").input_value())
        friction_mN = float(view.locator(".tl-dim-tension_mN").input_value())
        assert tetherlib.to_nondimensional(1000e3, 2400.0, friction_mN * 1e-3, 10.0, speed) == pytest.approx(
            (2.02, 2.87), rel=1e-5)
        assert "follows" in view.locator(".tl-dim-result").text_content()
        view.locator(".tl-step").select_option("2.5")
        page.wait_for_function("s => document.querySelector(s).tetherlibLastMap.stepDeg === 2.5", arg=ROOT_SELECTOR)
        shown = last_map(page)
        assert shown["n"] == 73
        assert_same_map(shown, library_map(shown))


def test_the_book_page_maps_over_its_workers(browser, site):
    """The static page's explorer splits its maps over Web Workers (one per reported core, at most
    MAX_WORKERS) made from the module the page embeds, and its 1° map is still the library's to the bit."""
    with explorer(browser, site) as (page, view):
        cores = page.evaluate("() => navigator.hardwareConcurrency")
        cap = int(re.search(r"MAX_WORKERS = (\d+);", explorer_module.ESM.read_text()).group(1))
        assert last_map(page)["workers"] == min(cores, cap) >= 1
        view.locator(".tl-step").select_option("1")
        page.wait_for_function("s => document.querySelector(s).tetherlibLastMap.stepDeg === 1", arg=ROOT_SELECTOR,
                               timeout=60000)
        shown = last_map(page)
        assert shown["n"] == 181 and shown["workers"] == min(cores, cap)
        assert_same_map(shown, library_map(shown))
        assert view.locator(".tl-point").text_content().endswith(f"on {shown['workers']} worker" +
                                                                 ("s" if shown["workers"] > 1 else ""))


def test_usable_at_390_px(browser, site):
    with explorer(browser, site, width=390, shot="explorer_390px.png") as (page, view):
        view.scroll_into_view_if_needed()
        overflow = page.evaluate("""s => [...document.querySelector(s).querySelectorAll('*')]
            .filter(e => e.getClientRects().length && e.getBoundingClientRect().right > window.innerWidth + 0.5)
            .map(e => e.className || e.tagName)""", ROOT_SELECTOR)
        assert overflow == []
        boxes = view.locator("input[type=number]")
        assert boxes.nth(0).bounding_box()["y"] < boxes.nth(1).bounding_box()["y"], "the controls wrap"
        boxes.nth(1).fill("13.7")
        shown = wait_for_pair(page, last_map(page)["lp0"], 13.7)
        assert_same_map(shown, library_map(shown))


REPORTED = """() => ({ drawn: model.get('page_map'), ad: model.get('current_ad'), pair: model.get('computed_for'),
    b64: model.get('final_length_b64') })"""
KERNEL_SENDS = """([b64, outcome, extremes]) => {
    model.set('engine', 'kernel'); model.set('n_angles', 37); model.set('final_length_b64', b64);
    model.set('outcome_b64', outcome); model.set('current_ad', 12.5); model.set('current_pfd', 0);
    model.set('current_extremes', extremes);
    model.set('computed_for', { lp0: 6.66, tension: 0.55, step_deg: 5, engine: 'kernel', drag: 0, gravity: 'linear' });
}"""


def test_the_widget_speaks_to_a_kernel(browser):
    """The anywidget contract a kernel sees (JupyterLab): the page reports its pair through model.set and
    save_changes, and a pair set from Python recomputes the page's map. Driven here by a stand-in model
    holding the state Python gives the widget, in a blank page (no book needed)."""
    state = {k: v for k, v in explorer_module.explore(log_points=4).get_state().items() if not k.startswith("_")}
    page = browser.new_page()
    errors = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.on("console", lambda message: message.type == "error" and errors.append(message.text))
    try:
        page.goto("about:blank")
        page.evaluate("""async ([source, state]) => {
            const url = URL.createObjectURL(new Blob([source], { type: "text/javascript" }));
            const widget = (await import(url)).default;
            const listeners = {};
            window.saved = [];
            window.model = {
              get: name => state[name],
              set: (name, value) => { const old = state[name]; state[name] = value;
                                      if (old !== value) (listeners["change:" + name] || []).forEach(f => f()); },
              on: (event, f) => (listeners[event] = listeners[event] || []).push(f),
              save_changes: () => window.saved.push([state.lp0, state.tension, state.step_deg]),
            };
            const host = document.createElement("div");
            document.body.append(host);
            widget.render({ model: window.model, el: host });
        }""", [explorer_module.ESM.read_text(), state])
        page.wait_for_function("s => document.querySelector(s).tetherlibLastMap", arg=ROOT_SELECTOR)
        # the kernel sets a pair: the page follows and computes it
        page.evaluate("() => { model.set('lp0', 6.66); model.set('tension', 41.3); }")
        shown = wait_for_pair(page, 6.66, 41.3)
        assert_same_map(shown, library_map(shown))
        assert page.locator("input[type=number]").nth(0).input_value() == "6.66"
        # the reader types a pair: the kernel's model receives it
        page.locator("input[type=number]").nth(1).fill("0.55")
        wait_for_pair(page, 6.66, 0.55)
        assert page.evaluate("() => saved.at(-1)") == [6.66, 0.55, 5.0]
        # what the page tells the kernel it drew (page_map: AD to the bit); the read-back traits are the
        # kernel's own (it computes each pair it receives), so the page leaves them as they were
        reported = page.evaluate(REPORTED)
        expected = tetherlib.deployment_map(6.66, 0.55)
        drawn = reported["drawn"]
        assert {k: drawn[k] for k in ("lp0", "tension", "step_deg", "drag", "by")} == {
            "lp0": 6.66, "tension": 0.55, "step_deg": 5.0, "drag": 0.0, "by": "page"}
        assert drawn["ad"] == expected.average_deployment and drawn["pfd"] == expected.full_deployment
        assert (reported["ad"], reported["pair"], reported["b64"]) == (state["current_ad"], state["computed_for"], "")
        # the kernel computes (engine "kernel"): the page draws the traits it is sent
        sent = explorer_module.explore(6.66, 0.55, engine="kernel", log_points=4)
        page.evaluate(KERNEL_SENDS, [sent.final_length_b64, sent.outcome_b64, sent.current_extremes])
        assert page.locator(".tl-ad").text_content() == "AD = 12.50 %"
        assert "computed by the kernel" in page.locator(".tl-point").text_content()
        assert errors == []
    finally:
        page.close()


def test_clamping_is_said_and_the_title_is_plain_text(browser, site):
    with explorer(browser, site) as (page, view):
        assert "\\" not in page.title() and "$" not in page.title() and "Explorer" in page.title()
        box = view.locator(".tl-number-lp0")
        box.fill("30")
        box.dispatch_event("change")
        shown = wait_for_pair(page, 22.0, last_map(page)["tension"])
        assert box.input_value() == "22"
        said = "typed L̃′₀ = 30 lies outside [0.2, 22]: clamped to L̃′₀ = 22."
        assert view.locator(".tl-notice").text_content() == said
        assert_same_map(shown, library_map(shown))
        view.locator(".tl-dimensional summary").click()   # leaving the box: the notice stays
        assert view.locator(".tl-notice").text_content().startswith("typed L̃′₀ = 30 lies outside")
        box.fill("3.3")
        box.dispatch_event("change")
        wait_for_pair(page, 3.3, shown["tension"])
        assert view.locator(".tl-notice").text_content() == ""


def page_settings(page):
    """The explorer's starting traits as the page holds them (its saved widget state)."""
    # its type gains "; rendered" once book/js/render-widgets.js has rendered it
    text = page.locator("script[type^='application/vnd.jupyter.widget-state+json']").first.text_content()
    (model,) = [m["state"] for m in json.loads(text)["state"].values() if m["model_name"] == "AnyModel"]
    return model


DRAWN = """([frame, n, shades]) => {
  const c = document.querySelector('.tetherlib-explorer .tl-attitude-map');
  if (!c || !c.logical) return false;
  const ctx = c.getContext('2d'), sx = c.width / c.logical.width, sy = c.height / c.logical.height;
  const w = frame.width - frame.left - frame.right, h = frame.height - frame.top - frame.bottom;
  for (let i = 0; i < n; i++) for (let j = 0; j < n; j++) {
    const x = Math.floor((frame.left + (j + 0.5) * w / n) * sx), y = Math.floor((frame.top + (n - 1 - i + 0.5) * h / n) * sy);
    const [r, g, b] = ctx.getImageData(x, y, 1, 1).data, want = shades[i * n + j];
    const rgb = want < 0 ? [214, 39, 40] : [51 * want, 51 * want, 51 * want];
    if (r !== rgb[0] || g !== rgb[1] || b !== rgb[2]) return false;
  }
  return true;
}"""


def test_the_page_draws_its_first_map_by_itself(browser, site):
    """Opened and left alone, the page draws the library's map of its starting pair: every cell of the attitude map
    has its shade (read from the canvas's pixels). How soon is benchmarks/bench_explorer.py's to report."""
    from tetherlib.plotting import deployment_shade

    context, page, recorder = open_page(browser, site + PAGE)
    try:
        model = page_settings(page)
        expected = tetherlib.deployment_map(model["lp0"], model["tension"], model["step_deg"], model["rtol"],
                                            model["atol"])
        shades = np.where(expected.outcome == tetherlib.FAILED, -1,
                          deployment_shade(100.0 * expected.final_length, expected.outcome == tetherlib.FULL))
        page.wait_for_function(DRAWN, arg=[FRAME, expected.pitch_deg.size, shades.ravel().tolist()], timeout=30000)
        timing = page.evaluate("""() => ({ drawn: document.querySelector('.tetherlib-explorer').tetherlibLastMap.drawnAt,
                                           load: performance.getEntriesByType('navigation')[0].loadEventStart })""")
        print(f"\nfirst map drawn {timing['drawn'] - timing['load']:.0f} ms after the load event (not a limit here)")
        page.wait_for_timeout(500)
        assert page.locator(ROOT_SELECTOR).count() == 1, "the widget is rendered once (book/js/render-widgets.js)"
        recorder.assert_clean()
    finally:
        context.close()


def test_the_paper_s_value_stands_beside_the_page_s(browser, site):
    """At a Table 1 pair the readout shows the paper's printed AD and PFD (the book's references), elsewhere nothing."""
    from studies import explorer_references

    references = explorer_references.table_1_references()
    with explorer(browser, site) as (page, view):
        paper = view.locator(".tl-paper")
        assert paper.text_content() == "printed in the paper's Table 1, row 3 (Fig. 5): AD 76.98 %, PFD 16.58 %"
        assert last_map(page)["references"] == ["the paper's Table 1, row 3 (Fig. 5)"]
        boxes = view.locator("input[type=number]")
        row_1 = references[0]
        boxes.nth(1).fill(repr(row_1["tension"]))
        boxes.nth(1).press("Enter")
        wait_for_pair(page, row_1["lp0"], row_1["tension"])
        assert paper.text_content() == "printed in the paper's Table 1, row 1 (Fig. 3): AD 43.32 %, PFD 0 %"
        boxes.nth(0).fill("2.02")
        boxes.nth(1).fill("2.87")
        wait_for_pair(page, 2.02, 2.87)
        assert paper.text_content() == ""


def test_an_out_of_range_value_is_flagged_as_it_is_typed(browser, site):
    with explorer(browser, site) as (page, view):
        box = view.locator(".tl-number-lp0")
        box.fill("")
        box.press_sequentially("50")   # "5" is in range (computed at once), "50" is not
        wait_for_pair(page, 5.0, last_map(page)["tension"])
        page.wait_for_timeout(300)
        assert last_map(page)["lp0"] == 5.0, "an out-of-range value typed is not computed"
        assert view.locator(".tl-notice").text_content() == (
            "L̃′₀ = 50 lies outside [0.2, 22]: not computed; the map still shows L̃′₀ = 5 "
            "(Enter computes the nearest end, L̃′₀ = 22).")
        assert box.get_attribute("aria-invalid") == "true" and box.input_value() == "50"
        box.press("Enter")
        wait_for_pair(page, 22.0, last_map(page)["tension"])
        assert box.get_attribute("aria-invalid") == "false"
        assert view.locator(".tl-notice").text_content() == "typed L̃′₀ = 50 lies outside [0.2, 22]: clamped to L̃′₀ = 22."


def test_the_mission_panel_converts_as_the_library(browser, site):
    """Every Table 1 row typed into the panel gives the book's pair to the bit (Eq. 7 with the book's constants),
    and the opening pair (row 3) converts back to row 3's 100 mN and 5 m/s."""
    from studies.paper import TABLE_1

    with explorer(browser, site) as (page, view):
        view.locator(".tl-dimensional summary").click()
        assert view.locator(".tl-dim-tension_mN").input_value() == "100"
        assert view.locator(".tl-dim-speed_mps").input_value() == "5"
        constants_text = view.locator(".tl-dim-constants").text_content()
        assert "μ = g Re² = 3.98653 × 1014 m³/s² (g = 9.8 m/s², Re = 6378 km)" in constants_text
        for row in TABLE_1:
            values = {"altitude_km": row.altitude_m / 1e3, "length_km": row.length_m / 1e3,
                      "tension_mN": row.tension_N * 1e3, "mass_kg": row.mass_kg, "speed_mps": row.speed_mps}
            for name, value in values.items():
                view.locator(f".tl-dim-{name}").fill(repr(value))
            pair = page.evaluate("s => document.querySelector(s).tetherlibLastDimensional", ROOT_SELECTOR)
            assert (pair["lp0"], pair["tension"]) == row.nondimensional, row.label
        boxes = view.locator("input[type=number]")
        boxes.nth(0).fill("2.02")
        boxes.nth(1).fill("2.87")
        wait_for_pair(page, 2.02, 2.87)
        back = page.evaluate("s => document.querySelector(s).tetherlibLastMission", ROOT_SELECTOR)
        row = TABLE_1[-1]
        assert (back["tensionN"], back["speedMps"]) == tetherlib.to_dimensional(2.02, 2.87, row.altitude_m,
                                                                                row.length_m, row.mass_kg)


@contextlib.contextmanager
def phone(browser, site):
    """The explorer page on a 390 px phone with a touch screen and a 3× pixel ratio: (page, root locator)."""
    context = browser.new_context(viewport={"width": 390, "height": 844}, device_scale_factor=3, is_mobile=True,
                                  has_touch=True)
    page = context.new_page()
    recorder = Recorder(context, page)
    try:
        page.goto(site + PAGE, wait_until="load")
        page.wait_for_function("s => document.querySelector(s) && document.querySelector(s).tetherlibLastMap",
                               arg=ROOT_SELECTOR, timeout=30000)
        yield page, page.locator(ROOT_SELECTOR).first
        recorder.assert_clean()
    finally:
        context.close()


def test_on_a_phone_the_canvases_are_sharp_and_a_tap_magnifies(browser, site):
    """At 390 px and 3 device pixels a CSS pixel: every canvas is drawn at the pixels it is shown with, and a tap
    on the map opens the magnifier, whose cells are at least 24 px; a tap on one of them runs that IP."""
    with phone(browser, site) as (page, view):
        canvas = view.locator(".tl-attitude-map")
        canvas.scroll_into_view_if_needed()
        page.wait_for_timeout(300)   # the resize observer's redraw at the shown size
        sizes = page.evaluate("""s => [...document.querySelector(s).querySelectorAll('canvas')]
            .filter(c => c.getClientRects().length)
            .map(c => [c.className, c.width, c.height, c.getBoundingClientRect().width, c.getBoundingClientRect().height])""",
                              ROOT_SELECTOR)
        assert sizes
        for name, width, height, shown_w, shown_h in sizes:
            assert abs(width - 3 * shown_w) <= 1.5 and abs(height - 3 * shown_h) <= 1.5, (name, width, shown_w)
        shown = last_map(page)
        n = shown["n"]
        rect = canvas.bounding_box()
        plot_w = FRAME["width"] - FRAME["left"] - FRAME["right"]
        plot_h = FRAME["height"] - FRAME["top"] - FRAME["bottom"]
        i, j = n - 1 - n // 6, n // 4
        canvas.tap(position={"x": (FRAME["left"] + (j + 0.5) / n * plot_w) * rect["width"] / FRAME["width"],
                             "y": (FRAME["top"] + (n - 1 - i + 0.5) / n * plot_h) * rect["height"] / FRAME["height"]})
        lens = page.evaluate("s => document.querySelector(s).tetherlibMagnifier", ROOT_SELECTOR)
        magnifier = view.locator(".tl-magnifier-map")
        assert magnifier.is_visible() and lens["cell"] >= 24
        box = magnifier.bounding_box()
        assert box["x"] + box["width"] <= 390 and abs(box["width"] - (lens["left"] + lens["k"] * lens["cell"] + 4)) < 1
        assert lens["i0"] <= i < lens["i0"] + lens["k"] and lens["j0"] <= j < lens["j0"] + lens["k"]
        angles = np.linspace(-90, 90, n)
        r, c = lens["k"] - 1 - (i - lens["i0"]), j - lens["j0"]
        magnifier.tap(position={"x": lens["left"] + (c + 0.5) * lens["cell"], "y": lens["top"] + (r + 0.5) * lens["cell"]})
        run = page.evaluate("s => document.querySelector(s).tetherlibLastTrajectory", ROOT_SELECTOR)
        assert (run["pitchDeg"], run["rollDeg"]) == (angles[i], angles[j])
        expected = tetherlib.trajectory(shown["lp0"], shown["tension"], angles[i], angles[j], shown["rtol"], shown["atol"])
        assert run["steps"] == expected.steps and run["finalLength"] == expected.final_length
        overflow = page.evaluate("""s => [...document.querySelector(s).querySelectorAll('*')]
            .filter(e => e.getClientRects().length && e.getBoundingClientRect().right > window.innerWidth + 0.5)
            .map(e => e.className || e.tagName)""", ROOT_SELECTOR)
        assert overflow == []
        SHOTS.mkdir(parents=True, exist_ok=True)
        view.screenshot(path=str(SHOTS / "explorer_phone_magnifier.png"))
        view.locator(".tl-magnifier-close").tap()
        assert not magnifier.is_visible()
