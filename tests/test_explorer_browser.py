"""The book's explorer page in headless Chromium, offline: the map computed in the page is the library's.

Uses the built book like ``tests/test_browser.py`` (whose fixtures it imports): ``make test`` builds
it, or reuses ``_build/html`` with ``TETHERLIB_REUSE_BOOK=1``. The page's integration settings
(tolerances, IP step) are read from the page itself, so the check holds whatever parameters the
chapter was built with.
"""

import base64
import contextlib
import math

import numpy as np
import pytest
from test_browser import SHOTS, open_page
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
    assert difference <= 1e-9, f"page and library differ by {difference:.2e} at {shown['lp0']}, {shown['tension']}"
    np.testing.assert_array_equal(np.array(shown["outcome"]).reshape(expected.outcome.shape), expected.outcome)
    assert shown["ad"] == pytest.approx(expected.average_deployment, abs=0.01)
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


REPORTED = """() => ({ ad: model.get('current_ad'), pfd: model.get('current_pfd'), n: model.get('n_angles'),
    b64: model.get('final_length_b64'), extremes: model.get('current_extremes'), pair: model.get('computed_for') })"""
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
        # what the kernel reads back: AD, PFD, the map, the extremes, the pair they belong to
        reported = page.evaluate(REPORTED)
        expected = tetherlib.deployment_map(6.66, 0.55)
        assert reported["pair"] == {"lp0": 6.66, "tension": 0.55, "step_deg": 5.0, "engine": "page", "drag": 0.0,
                                    "gravity": "linear"}
        assert reported["ad"] == pytest.approx(expected.average_deployment, abs=1e-9)
        assert reported["pfd"] == expected.full_deployment
        final = np.frombuffer(base64.b64decode(reported["b64"]), dtype="<f8").reshape(reported["n"], reported["n"])
        np.testing.assert_allclose(final, expected.final_length, rtol=0, atol=1e-9)
        # the kernel computes (engine "kernel"): the page draws the traits it is sent
        outcome = base64.b64encode(expected.outcome.astype(np.int8).tobytes()).decode()
        page.evaluate(KERNEL_SENDS, [reported["b64"], outcome, reported["extremes"]])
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
