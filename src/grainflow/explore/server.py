"""Serving the explorer: a Panel server on localhost, the browser opened at its page.

The server listens on 127.0.0.1 only and accepts the page's websocket from that address
(and ``localhost``) alone. Before it listens, it solves the default channel and its regime
map once, so that the compiled kernels are loaded and the first page is drawn at once.
"""

from __future__ import annotations

import socket
import sys
import threading
import time
from functools import partial

from ..errors import InputError


def missing() -> str | None:
    """The first of Panel and Bokeh that cannot be imported (its name), or None when both are there."""
    import importlib

    for name, shown in (("panel", "Panel"), ("bokeh", "Bokeh")):
        try:
            importlib.import_module(name)
        except ImportError:
            return shown
    return None


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def warm_up():
    """Solve the default channel and its map once: the kernels load before the first page asks."""
    from .compute import MAP_POINTS, regime_map, solve_state
    from .state import ExploreState

    solve_state(ExploreState())
    regime_map(ExploreState(), n=MAP_POINTS)  # the page's first map (cached)


def warm_up_kinetic():
    """Solve the default kinetic closure once (in the background: the page is usable before it ends)."""
    from .compute import solve_state
    from .state import ExploreState

    solve_state(ExploreState(model="lun"))


_kinetic_warm_up = threading.Lock()  # taken by the one warm-up of the process


def _warm_up_kinetic_once():
    """Start :func:`warm_up_kinetic` in the background the first time a page has loaded: started with the
    server, its second of solving competed with the first page's building and drawing on two cores."""
    if _kinetic_warm_up.acquire(blocking=False):
        threading.Thread(target=warm_up_kinetic, daemon=True, name="grainflow-explore-warm-up").start()


def make_server(port: int = 0, case=None, data=None):
    """The (not yet started) Bokeh server of the explorer on 127.0.0.1:``port`` (0: a free port); (server, url)."""
    import panel as pn

    from .app import make_page

    port = port or free_port()
    origins = [f"127.0.0.1:{port}", f"localhost:{port}"]
    def page():  # a plain function: Panel serves a function's result, not a partial's repr
        built = make_page(case, data)
        pn.state.onload(_warm_up_kinetic_once)
        return built

    server = pn.serve({"/": page}, port=port, address="127.0.0.1",
                      websocket_origin=origins, show=False, start=False, title="grainflow explore", verbose=False)
    return server, f"http://127.0.0.1:{port}/"


def serve(port: int = 0, open_browser: bool = True, case=None, data=None, out=sys.stdout) -> int:
    """Run the explorer until Ctrl-C; print its address (and open the browser at it). Returns the exit status."""
    t0 = time.perf_counter()
    if case is not None:  # a bad case file is refused before the server starts
        from ..case import Case
        from .state import ExploreState

        ExploreState.from_case(Case.load(case))
    warm_up()
    try:
        server, url = make_server(port, case=case, data=data)
    except OSError as exc:
        raise InputError("--port", "a free port on 127.0.0.1", port, exc.strerror or str(exc)) from None
    server.start()  # (a kinetic closure's first solve loads its kernels, about a second: once a page has loaded)
    print(f"grainflow explore: {url} (ready in {time.perf_counter() - t0:.1f} s; Ctrl-C stops it)", file=out,
          flush=True)
    if open_browser:
        import webbrowser

        server.io_loop.add_callback(partial(webbrowser.open, url))
    try:
        server.io_loop.start()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    return 0


__all__ = ["free_port", "missing", "make_server", "serve", "warm_up"]
