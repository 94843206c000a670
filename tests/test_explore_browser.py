"""grainflow explore in a real browser: headless Chromium driven by Selenium (Debian's chromium and chromium-driver).

One ``grainflow explore --no-browser`` server (the real command, in a child process) and
one browser serve the whole module. Each test acts as a user does (drags a slider, clicks
the map, types a path, clicks a download) and reads what the page shows from the page's
own Bokeh models: the plotted profiles (data source ``profiles``), the table of numbers
(``scalars``), the fields and the message boxes. The numbers are checked against
``grainflow.solve`` at the parameters the page shows, against ``grainflow fit`` and against
``grainflow run`` of the downloaded case file, all called independently of the page.

Nothing is downloaded at run time: the driver is /usr/bin/chromedriver, given explicitly,
and Selenium Manager is off (SE_OFFLINE). Without Chromium the tests are skipped, saying
why. GRAINFLOW_EXPLORE_SHOTS=folder saves screenshots of the main states there.
"""

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import grainflow

CHROMIUM = next((p for p in ("/usr/bin/chromium", "/usr/bin/chromium-browser") if Path(p).exists()), None)
DRIVER = "/usr/bin/chromedriver"
GRAINFLOW = [sys.executable, "-c", "import sys; from grainflow.cli import main; sys.exit(main(sys.argv[1:]))"]
SHOTS = os.environ.get("GRAINFLOW_EXPLORE_SHOTS")
#: the page's defaults: the paper's Fig. 3 channel
DEFAULTS = dict(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.69)


def _why_not() -> str | None:
    """Why the browser tests cannot run here, or None."""
    import importlib.util

    for name in ("selenium", "panel"):
        if importlib.util.find_spec(name) is None:
            return f"{name} is not installed (pip install '.[test]')"
    if CHROMIUM is None or not Path(DRIVER).exists():
        return "no Chromium here: apt-get install chromium chromium-driver (.ci/run does)"
    return None


pytestmark = pytest.mark.skipif(_why_not() is not None, reason=_why_not() or "")

#: JavaScript helpers put on the page: find an element through the shadow roots, a Bokeh model by css class
LIB = """
window.gfFind = function(sel, root) {
  root = root || document;
  const r = root.querySelector(sel); if (r) return r;
  for (const el of root.querySelectorAll('*')) {
    if (el.shadowRoot) { const f = gfFind(sel, el.shadowRoot); if (f) return f; }
  }
  return null;
};
window.gfModel = function(cls) {
  for (const m of Bokeh.documents[0].all_models) if (m.css_classes && m.css_classes.includes(cls)) return m;
  return null;
};
window.gfNamed = function(name) { return Bokeh.documents[0].get_model_by_name(name); };
window.gfData = function(name) {
  const d = gfNamed(name).data, out = {};
  for (const k in d) out[k] = Array.from(d[k]);
  return out;
};
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(*extra, env=None):
    """``grainflow explore --no-browser`` on a free port: (process, url, seconds until it printed its address)."""
    port = free_port()
    t0 = time.perf_counter()
    proc = subprocess.Popen(GRAINFLOW + ["explore", "--no-browser", "--port", str(port), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    line = proc.stdout.readline()
    if f"127.0.0.1:{port}" not in line:
        proc.kill()
        raise RuntimeError(f"grainflow explore did not start: {line} {proc.stderr.read()}")
    return proc, f"http://127.0.0.1:{port}/", time.perf_counter() - t0


def chromium(download_dir=None):
    """Headless Chromium through /usr/bin/chromedriver (no Selenium Manager, no download)."""
    os.environ["SE_OFFLINE"] = "true"  # Selenium Manager must not look for a browser or driver on the network
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1440,960",
              "--hide-scrollbars", "--no-first-run", "--disable-extensions", "--disable-background-networking"):
        opts.add_argument(a)
    drv = webdriver.Chrome(service=Service(DRIVER), options=opts)
    if download_dir is not None:
        drv.execute_cdp_cmd("Browser.setDownloadBehavior", {"behavior": "allow", "downloadPath": str(download_dir)})
    return drv


class Page:
    """The explorer's page in the browser, read through its Bokeh models."""

    def __init__(self, driver, url):
        self.driver, self.url = driver, url

    def js(self, code, *args):
        return self.driver.execute_script(code, *args)

    def wait(self, predicate, timeout=20.0, what="the page"):
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < timeout:
            try:
                value = predicate()
            except Exception:  # noqa: BLE001 - the page is still loading
                value = None
            if value:
                return value
            time.sleep(0.05)
        raise AssertionError(f"timed out waiting for {what}")

    def open(self, query=""):
        self.driver.get(self.url + (("?" + query) if query else ""))
        # ready: the first solve is drawn, or its message shown
        self.wait(lambda: self.js("if (!(window.Bokeh && Bokeh.documents.length && Bokeh.documents[0]"
                                  ".get_model_by_name('profiles'))) return false;" + LIB +
                                  "return gfData('profiles').y.length > 0 || gfModel('gf-error').visible"),
                  timeout=60.0, what="the first solve")  # (a new session on two busy cores: seconds)
        self.settle()

    def settle(self, quiet=0.25, timeout=20.0):
        """Wait until the profiles have not changed for ``quiet`` seconds (the newest solve is drawn)."""
        self.js("window.gfChanged = performance.now(); const s = gfNamed('profiles');"
                "if (!window.gfHooked) {"
                "  s.connect(s.properties.data.change, () => { window.gfChanged = performance.now(); });"
                "  window.gfHooked = true; }")
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < timeout:
            if self.js("return performance.now() - window.gfChanged") > quiet * 1e3:
                return
            time.sleep(0.05)

    def profiles(self) -> dict:
        return {k: np.asarray(v, dtype=float) for k, v in self.js("return gfData('profiles')").items()}

    def scalars(self) -> dict:
        d = self.js("return gfData('scalars')")
        return dict(zip(d["key"], d["value"]))

    def field(self, name) -> float:
        return float(self.js(f"return gfModel('gf-field-{name}').value"))

    def box(self, cls) -> tuple:
        """(visible, text) of a message box (its HTML unescaped, the tags dropped)."""
        import html
        import re

        visible, text = self.js(f"const m = gfModel('{cls}'); return [m.visible, m.text || '']")
        return visible, re.sub(r"<[^>]*>", "", html.unescape(html.unescape(text))).strip()

    def element(self, css, inner=None):
        """The element with class ``css`` (through shadow roots), or the first ``inner`` inside its shadow root."""
        if inner is None:
            return self.js(f"return gfFind('.{css}')")
        return self.js(f"const e = gfFind('.{css}'); return (e.shadowRoot || e).querySelector('{inner}')")

    def drag_slider(self, name, dx, steps=6):
        from selenium.webdriver.common.action_chains import ActionChains

        handle = self.element(f"gf-slider-{name}", ".noUi-handle")
        chain = ActionChains(self.driver).click_and_hold(handle)
        for _ in range(steps):
            chain = chain.move_by_offset(dx / steps, 0).pause(0.02)
        chain.release().perform()

    def type_into(self, css, text, enter=True):
        from selenium.webdriver.common.keys import Keys

        box = self.element(css, "input")
        box.click()
        box.send_keys(Keys.END + Keys.BACKSPACE * (len(box.get_attribute("value") or "") + 2))  # what is there goes
        box.send_keys(text + (Keys.ENTER if enter else ""))

    def click(self, css, timeout=20.0):
        """Click the button of ``css`` once it is enabled (a button the page enables after a result, such as the
        fitted channel's, may still be disabled when the result's data arrive)."""
        self.wait(lambda: not self.js(f"const e = gfFind('.{css}'); const b = (e.shadowRoot || e)"
                                      ".querySelector('button'); return b.disabled"),
                  timeout=timeout, what=f"the button {css} enabled")
        self.element(css, "button").click()

    def shot(self, name):
        if SHOTS:
            Path(SHOTS).mkdir(parents=True, exist_ok=True)
            self.driver.save_screenshot(str(Path(SHOTS) / f"{name}.png"))


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    proc, url, seconds = start_server()
    downloads = tmp_path_factory.mktemp("downloads")
    driver = chromium(downloads)
    try:
        yield Page(driver, url), downloads, seconds
    finally:
        driver.quit()
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()


def _assert_page_is_solve(page, **params):
    """The plotted profiles and the numbers equal grainflow.solve at ``params``."""
    sol = grainflow.solve(**params)
    prof = page.profiles()
    e = sol.evaluate(prof["y"])
    np.testing.assert_allclose(prof["U"], e["flow_velocity"], rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(prof["second"], e["thermal_velocity"], rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(prof["third"], e["gap"] / params["delta"], rtol=1e-10, atol=1e-13)
    sc = page.scalars()
    assert sc["pressure"] == pytest.approx(sol.pressure, rel=1e-12)
    assert sc["discharge"] == pytest.approx(sol.mean_flow_velocity, rel=1e-12)
    assert sc["plug_fraction"] == pytest.approx(sol.plug_fraction, rel=1e-12, abs=1e-15)
    return sol


# ---- the tests ------------------------------------------------------------------------------------------
def test_the_page_loads_offline_and_shows_the_default_channel(served):
    page, _, seconds = served
    t0 = time.perf_counter()
    page.open()
    assert seconds + (time.perf_counter() - t0) < 30  # generous: the benchmark measures it
    _assert_page_is_solve(page, **DEFAULTS)
    outside = page.js("return performance.getEntriesByType('resource').map(e => e.name)"
                      ".filter(n => !n.startsWith(location.origin))")
    assert outside == []  # BokehJS and Panel's files come from the server: it works offline
    visible, text = page.box("gf-warnings")
    assert visible and "binary-collision hypothesis fails" in text  # the plug's warning beside the plot
    page.shot("main")


def test_dragging_a_slider_redraws_the_solution_and_the_url(served):
    page, _, _ = served
    page.open()
    before = page.field("gamma")
    page.drag_slider("gamma", -40)
    page.settle()
    gamma = page.field("gamma")
    assert gamma < before
    _assert_page_is_solve(page, **{**DEFAULTS, "gamma": gamma})
    # (the URL follows a moment after the redraw)
    page.wait(lambda: f"gamma={gamma!r}" in page.js("return location.search"), timeout=5, what="the URL")


def test_a_link_reproduces_the_page(served):
    page, _, _ = served
    query = "gamma=0.02&delta=0.03&free_space=0.15&wall_restitution=0.4&wall_restitution_right=0.8&slip_length=1.5"
    page.open(query)
    _assert_page_is_solve(page, gamma=0.02, delta=0.03, free_space=0.15, wall_restitution=0.4,
                          wall_restitution_right=0.8, slip_length=1.5)
    assert page.field("wall_restitution_right") == 0.8 and page.field("slip_length") == 1.5
    # SI inputs: the numbers of solve_si, the SI ones too
    from grainflow.units import solve_si

    page.open("units=si&grain_diameter=2.0&channel_width=40.0&solid_fraction=0.45&wall_restitution=0.6")
    ref = solve_si(grain_diameter="2 mm", channel_width="40 mm", grain_density="2500 kg/m^3", restitution=0.9,
                   wall_restitution=0.6, solid_fraction=0.45)
    sc = page.scalars()
    assert sc["pressure"] == pytest.approx(ref.solution.pressure, rel=1e-12)
    assert sc["wall_pressure_si"] == pytest.approx(ref.wall_pressure.to("Pa").magnitude, rel=1e-12)
    assert page.js("return gfModel('gf-units').active") == 1  # the si button is pressed


def test_clicking_the_map_sets_gamma_and_delta(served):
    from selenium.webdriver.common.action_chains import ActionChains

    page, _, _ = served
    page.open()
    page.wait(lambda: len(page.js("return gfData('map').left")) > 0, what="the map")
    # the frame of the map in page pixels, and the point at 60 % across and 40 % up (the legend is top left)
    box = page.js("const m = gfNamed('regime-map'); const v = Bokeh.index.find_one(m);"
                  "const r = v.el.getBoundingClientRect(); const b = v.frame.bbox;"
                  "return [r.left, r.top, r.width, r.height, b.x0, b.y0, b.x1, b.y1];")
    left, top, width, height, x0, y0, x1, y1 = box
    px, py = x0 + 0.6 * (x1 - x0), y0 + 0.6 * (y1 - y0)
    el = page.js("return Bokeh.index.find_one(gfNamed('regime-map')).el")
    ActionChains(page.driver).move_to_element_with_offset(el, px - width / 2, py - height / 2).click().perform()
    page.wait(lambda: page.field("gamma") != DEFAULTS["gamma"], what="gamma from the map")
    page.settle()
    gamma, delta = page.field("gamma"), page.field("delta")
    # where the click was, on the log axes (a pixel is 1/267 of five decades: 4 %)
    want_g = 10 ** (-5 + 0.6 * 5)
    want_d = 10 ** (np.log10(0.3) - 0.6 * (np.log10(0.3) + 4))
    assert gamma == pytest.approx(want_g, rel=0.1) and delta == pytest.approx(want_d, rel=0.1)
    _assert_page_is_solve(page, **{**DEFAULTS, "gamma": gamma, "delta": delta})
    point = page.js("return gfData('map-point')")
    assert point["gamma"] == [gamma] and point["delta"] == [delta]


def test_data_on_the_plot_and_the_fitted_model_one_click_away(served, tmp_path):
    page, _, _ = served
    made = grainflow.solve(gamma=0.03, delta=0.02, free_space=0.12, wall_restitution=0.5, q=1.3, r=0.8)
    run = tmp_path / "run"
    run.mkdir()
    made.to_csv(run / "profiles.csv")
    page.open()
    page.type_into("gf-data-path", str(run))  # a run folder, as grainflow dem writes it
    page.wait(lambda: len(page.js("return gfData('data-U').y")) > 0, what="the data on the plot")
    page.settle()
    data = page.js("return gfData('data-U')")
    np.testing.assert_allclose(data["v"], made.flow_velocity, rtol=1e-15)
    # the page now shows the channel the file records
    _assert_page_is_solve(page, gamma=0.03, delta=0.02, free_space=0.12, wall_restitution=0.5, q=1.3, r=0.8)
    # the same profiles recorded with q = r = 1: the fit starts there and must find the constants they were made with
    start = tmp_path / "start.csv"
    text = (run / "profiles.csv").read_text()
    start.write_text(text.replace("# parameter q = 1.3\n", "# parameter q = 1.0\n")
                     .replace("# parameter r = 0.8\n", "# parameter r = 1.0\n"))
    assert start.read_text() != text
    page.type_into("gf-data-path", str(start))
    page.wait(lambda: "start.csv" in page.box("gf-data-note")[1], what="the second file")
    page.settle()
    assert page.field("q") == 1.0 and page.field("r") == 1.0
    page.click("gf-fit")
    page.wait(lambda: len(page.js("return gfData('fitted').y")) > 0, what="the fitted model")
    page.shot("data")
    p = subprocess.run(GRAINFLOW + ["fit", str(start), "--fit", "q,r"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    fitted = {}
    for line in p.stdout.splitlines():  # the table of fitted constants comes first (then the correlations)
        words = line.split()
        if len(words) >= 2 and words[0] in ("q", "r") and words[0] not in fitted:
            fitted[words[0]] = float(words[1])
    assert fitted["q"] == pytest.approx(1.3, rel=1e-6) and fitted["r"] == pytest.approx(0.8, rel=1e-6)
    sol = grainflow.solve(gamma=0.03, delta=0.02, free_space=0.12, wall_restitution=0.5, **fitted)
    fit = page.js("return gfData('fitted')")
    np.testing.assert_allclose(fit["U"], sol.evaluate(np.asarray(fit["y"]))["flow_velocity"], rtol=1e-8, atol=1e-10)
    page.click("gf-adopt")  # the fitted channel on the controls
    page.wait(lambda: abs(page.field("q") - 1.3) < 1e-3, what="the fitted q on the page")
    page.click("gf-clear")
    page.wait(lambda: len(page.js("return gfData('data-U').y")) == 0, what="the data cleared")


def test_the_downloaded_case_file_reruns_to_the_same_numbers(served):
    page, downloads, _ = served
    page.open("gamma=0.05&delta=0.02&wall_restitution=0.5&slip_length=0.7")
    pressure = page.scalars()["pressure"]
    for f in downloads.glob("case*.toml"):
        f.unlink()
    page.click("gf-export-case")
    case = page.wait(lambda: next(iter(downloads.glob("case*.toml")), None), what="the downloaded case file")
    page.wait(lambda: case.stat().st_size > 0, what="the download to finish")
    p = subprocess.run(GRAINFLOW + ["run", str(case), "output.format=json"], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    ran = json.loads(p.stdout)
    assert ran["pressure"] == pytest.approx(pressure, rel=1e-12)
    assert ran["parameters"]["slip_length"] == 0.7 and ran["parameters"]["gamma"] == 0.05
    page.click("gf-export-png")
    png = page.wait(lambda: next(iter(downloads.glob("grainflow*.png")), None), what="the figure")
    page.wait(lambda: png.stat().st_size > 1000 and png.read_bytes()[:4] == b"\x89PNG", what="the PNG")


def test_a_bad_channel_is_a_message_on_the_page_and_the_page_recovers(served):
    page, _, _ = served
    page.open("gamma=0&wall_restitution=1")  # elastic grains between adiabatic walls
    visible, text = page.wait(lambda: page.box("gf-error")[0] and page.box("gf-error"), what="the message")
    assert "elastic grains between adiabatic walls" in text and "Traceback" not in text
    assert page.scalars() == {}  # no numbers for a channel without a solution
    page.shot("error")
    page.type_into("gf-field-wall_restitution", "0.5")
    page.wait(lambda: not page.box("gf-error")[0], what="the message to go")
    page.settle()
    _assert_page_is_solve(page, **{**DEFAULTS, "gamma": 0.0, "wall_restitution": 0.5})
    page.type_into("gf-field-gamma", "abc")  # not a number: said, and the page keeps its channel
    assert "gamma must be a number in [0, 1000]; got 'abc'" in page.wait(
        lambda: page.box("gf-error")[0] and page.box("gf-error")[1], what="the message about 'abc'")
    page.type_into("gf-field-gamma", "2.5e-3")  # any number, in any notation
    page.wait(lambda: not page.box("gf-error")[0], what="the message to go")
    page.settle()
    _assert_page_is_solve(page, **{**DEFAULTS, "gamma": 2.5e-3, "wall_restitution": 0.5})
    page.open("gamma=oops")  # a bad link: a message, and the defaults
    assert "gamma" in page.wait(lambda: page.box("gf-error")[0] and page.box("gf-error")[1], what="the URL message")
    _assert_page_is_solve(page, **DEFAULTS)


def test_a_kinetic_closure_on_the_page(served):
    page, _, _ = served
    page.open("model=lun&solid_fraction=0.3")
    page.wait(lambda: "T = " in page.js("return gfNamed('panel-second').left[0].axis_label"), what="the T axis")
    page.settle()  # the kinetic solve runs in the worker: its newest state drawn, nothing on its way
    from grainflow.explore.compute import solve_state
    from grainflow.explore.state import ExploreState

    ref = solve_state(ExploreState(model="lun", solid_fraction=0.3)).solution  # what grainflow run solves
    prof = page.profiles()
    np.testing.assert_allclose(prof["third"], ref.evaluate(prof["y"], "solid_fraction"), rtol=1e-8)
    assert page.scalars()["pressure"] == pytest.approx(ref.pressure, rel=1e-10)
    assert page.js("return gfData('map').left.length") == 0  # the map is Haff's model's
    page.shot("kinetic")
    page.open("gamma=0.1&delta=0.05&wall_restitution=0.69")
    page.shot("plug")


def test_explore_starts_from_a_case_file_with_data(tmp_path):
    # grainflow explore --case FILE --data FILE: the case's channel, the data on it (a file that records no
    # channel is compared with the page's)
    from grainflow.explore.state import ExploreState

    case = tmp_path / "case.toml"
    case.write_text(ExploreState(gamma=0.04, delta=0.02, wall_restitution=0.6).case_text())
    data = tmp_path / "measured.csv"
    data.write_text("# a measured profile\ny,flow_velocity\n0.1,0.4\n0.3,0.9\n0.5,1.0\n0.7,0.9\n0.9,0.4\n")
    proc, url, _ = start_server("--case", str(case), "--data", str(data))
    driver = chromium()
    try:
        page = Page(driver, url)
        page.open()
        _assert_page_is_solve(page, gamma=0.04, delta=0.02, free_space=0.1, wall_restitution=0.6)
        page.wait(lambda: page.js("return gfData('data-U').v").__len__() == 5, what="the data of --data")
        assert page.js("return gfData('data-U').v") == [0.4, 0.9, 1.0, 0.9, 0.4]
        # a file chosen in the browser (uploaded): it records its channel, which the page then shows
        made = grainflow.solve(gamma=0.06, delta=0.03, free_space=0.1, wall_restitution=0.7)
        made.to_csv(tmp_path / "upload.csv")
        page.element("gf-data-upload", "input[type=file]").send_keys(str(tmp_path / "upload.csv"))
        page.wait(lambda: len(page.js("return gfData('data-U').v")) == made.y.size, what="the uploaded data")
        page.settle()
        _assert_page_is_solve(page, gamma=0.06, delta=0.03, free_space=0.1, wall_restitution=0.7)
    finally:
        driver.quit()
        proc.terminate()
        proc.wait(10)
