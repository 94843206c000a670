"""grainflow explore in the real browser: startup to a usable page, slider move to redrawn plot, beside the solve.

Run:  python benchmarks/bench_explore.py            (table)
      python benchmarks/bench_explore.py --json     (one JSON object on stdout)
      python benchmarks/bench_explore.py --quick    (fewer moves, for a smoke run)

Needs Debian's chromium and chromium-driver and the test extra (selenium); nothing is
downloaded (the driver is /usr/bin/chromedriver, SE_OFFLINE=true).

What is measured, in one process driving one headless Chromium:

* **startup**: from launching ``grainflow explore --no-browser`` (a new Python process: imports,
  kernels from the numba cache, the default solve and map) to the page drawn with its first
  solution in a browser that is already open; the server's part (its address printed) and the
  page's part separately. Median of ``--starts`` fresh servers.
* **redraw**: a real mouse drag of a slider handle (press, moves 20 ms apart, release), timed in the
  page from the last pointer move (the end of the move) to the paint after the last change of the
  plotted profiles (a task queued by the ``requestAnimationFrame`` callback of the frame that draws
  the changed data source: it runs after that frame's paint). Median and 90th
  percentile of ``--moves`` drags, alternating left and right, for Haff's model (γ slider) and a
  kinetic closure (the solid-fraction slider of ``lun``).
* **while dragging**: the redraws per second during one long drag (a move every 20 ms for 2 s):
  stale values are dropped, so the page keeps up instead of lagging behind the pointer.
* **solve**: the page's own solve of the same states in this process (``solve_state``: the case, the
  solver, the view), for the ratio redraw / solve: what the browser round trip costs on top. **warm**: the
  same, started from a neighbour's solution, as the page starts a kinetic solve from its last one (Haff's
  model has no start: the same solve twice). The Haff solve is also this machine's speed of the moment: it
  varies by up to 2x between runs on this shared 2-core machine, and the redraw with it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from test_explore_browser import LIB, Page, _why_not, chromium, start_server  # noqa: E402 (the tests folder first)

HOOK = """
window.gfPaints = []; window.gfLastMove = 0;
document.addEventListener('pointermove', () => { window.gfLastMove = performance.now(); }, true);
const s = gfNamed('profiles');
s.connect(s.properties.data.change, () => {
  // the frame that draws the change: its animation callback, then a task after its paint
  requestAnimationFrame(() => setTimeout(() => window.gfPaints.push(performance.now()), 0));
});
"""


def _drag(page, name, dx, steps, pause):
    from selenium.webdriver.common.action_chains import ActionChains

    handle = page.element(f"gf-slider-{name}", ".noUi-handle")
    chain = ActionChains(page.driver, duration=0).click_and_hold(handle)
    for _ in range(steps):
        chain = chain.move_by_offset(dx / steps, 0).pause(pause)
    chain.release().perform()


def redraw_times(page, name, moves, dx=24, steps=4):
    """Milliseconds from the last pointer move to the paint of the last redraw, for ``moves`` drags."""
    out = []
    for k in range(moves):
        page.js("window.gfPaints = [];")
        _drag(page, name, dx if k % 2 == 0 else -dx, steps, 0.02)
        page.settle(quiet=0.3)
        paints, last = page.js("return [window.gfPaints, window.gfLastMove]")
        after = [p for p in paints if p >= last]
        if after:
            out.append(after[-1] - last)
    return out


def drag_rate(page, name, seconds=2.0, pause=0.02):
    """Redraws per second and pointer moves per second during one continuous drag."""
    page.js("window.gfPaints = [];")
    steps = int(seconds / pause)
    t0 = page.js("return performance.now()")
    from selenium.webdriver.common.action_chains import ActionChains

    handle = page.element(f"gf-slider-{name}", ".noUi-handle")
    chain = ActionChains(page.driver, duration=0).click_and_hold(handle)
    for i in range(steps):
        chain = chain.move_by_offset(2 if (i // 40) % 2 == 0 else -2, 0).pause(pause)
    chain.release().perform()
    t1 = page.js("return performance.now()")
    page.settle(quiet=0.3)
    paints = [p for p in page.js("return window.gfPaints") if t0 <= p <= t1]
    return len(paints) / ((t1 - t0) / 1e3), steps / ((t1 - t0) / 1e3)


def solve_times(states, repeat=20, warm=False):
    """Median ms of the page's solve of ``states``; ``warm``: started from the first state's solution, as the
    page starts a kinetic solve from its last one."""
    from grainflow.explore.compute import solve_state

    out = []
    start = solve_state(states[0]).solution if warm else None
    for s in states:
        solve_state(s, start=start)
        t = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            o = solve_state(s, start=start)
            t.append(time.perf_counter() - t0)
            assert o.ok, o.message
        out.append(statistics.median(t) * 1e3)
    return statistics.median(out)


def startup(driver, starts):
    server_s, page_s, total_s = [], [], []
    for _ in range(starts):
        driver.get("about:blank")
        t0 = time.perf_counter()
        proc, url, _ = start_server()
        t1 = time.perf_counter()
        page = Page(driver, url)
        try:
            page.open()
            t2 = time.perf_counter()
        finally:
            proc.terminate()
            proc.wait(10)
        server_s.append(t1 - t0)
        page_s.append(t2 - t1)
        total_s.append(t2 - t0)
    return {"server_s": statistics.median(server_s), "page_s": statistics.median(page_s),
            "total_s": statistics.median(total_s), "max_total_s": max(total_s), "starts": starts}


def machine_probe_ms(repeat=5) -> float:
    """This machine's speed of the moment: the best of ``repeat`` times of a fixed pure-Python loop (ms).

    The shared 2-core machine runs up to 2x slower at times, and the page with it; every run prints
    this beside its numbers so that runs can be compared."""
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        s = 0
        for i in range(1_000_000):
            s += i
        best = min(best, time.perf_counter() - t0)
    return best * 1e3


def pct(values, q):
    values = sorted(values)
    return values[min(len(values) - 1, int(round(q * (len(values) - 1))))]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--moves", type=int, default=30)
    ap.add_argument("--starts", type=int, default=3)
    a = ap.parse_args(argv)
    why = _why_not()
    if why:
        print(f"bench_explore: skipped: {why}", file=sys.stderr)
        return 2
    moves = 6 if a.quick else a.moves
    starts = 1 if a.quick else a.starts
    from grainflow.explore.state import ExploreState

    driver = chromium()
    res = {"cpu_count": os.cpu_count(), "load_average": os.getloadavg()[0], "probe_ms": machine_probe_ms()}
    try:
        res["startup"] = startup(driver, starts)
        proc, url, _ = start_server()
        try:
            page = Page(driver, url)
            for label, query, slider in (("haff", "", "gamma"), ("kinetic_lun", "model=lun&solid_fraction=0.3",
                                                                  "solid_fraction")):
                page.open(query)
                page.js(LIB + HOOK)
                redraw_times(page, slider, 2)  # the first moves load what a new value needs
                ms = redraw_times(page, slider, moves if label == "haff" else max(4, moves // 3))
                rate, pointer = drag_rate(page, slider)
                # the states the drags went through: the slider's neighbourhood of the start
                base = ExploreState.from_query(query)
                name = slider
                states = [base.replace(**{name: getattr(base, name) * f}) for f in (0.8, 1.0, 1.25)]
                solve_ms = solve_times(states, repeat=20 if label == "haff" else 3)
                warm_ms = solve_times(states, repeat=20 if label == "haff" else 5, warm=label != "haff")
                res[label] = {"redraw_median_ms": statistics.median(ms), "redraw_p90_ms": pct(ms, 0.9),
                              "moves": len(ms), "redraws_per_s_while_dragging": rate,
                              "pointer_moves_per_s": pointer, "solve_median_ms": solve_ms,
                              "page_solve_median_ms": warm_ms,
                              "ratio_redraw_to_solve": statistics.median(ms) / solve_ms}
        finally:
            proc.terminate()
            proc.wait(10)
    finally:
        driver.quit()
    if a.json:
        print(json.dumps(res))
        return 0
    s = res["startup"]
    print(f"grainflow explore benchmark ({res['cpu_count']} cores, load average {res['load_average']:.2f}, "
          f"speed probe {res['probe_ms']:.0f} ms: a fixed Python loop, lower is faster)")
    print(f"startup to a usable page: {s['total_s']:.2f} s median of {s['starts']} (server {s['server_s']:.2f} s, "
          f"page {s['page_s']:.2f} s; slowest {s['max_total_s']:.2f} s)")
    print(f"{'model':12s} {'redraw median':>14s} {'p90':>8s} {'solve':>9s} {'warm':>9s} {'ratio':>7s} "
          f"{'redraws/s dragging':>19s}")
    for label in ("haff", "kinetic_lun"):
        r = res[label]
        print(f"{label:12s} {r['redraw_median_ms']:11.1f} ms {r['redraw_p90_ms']:5.1f} ms "
              f"{r['solve_median_ms']:6.2f} ms {r['page_solve_median_ms']:6.2f} ms "
              f"{r['ratio_redraw_to_solve']:7.1f} {r['redraws_per_s_while_dragging']:11.1f} "
              f"(of {r['pointer_moves_per_s']:.0f} moves/s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
