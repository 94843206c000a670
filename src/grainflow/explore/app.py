r"""The page of ``grainflow explore``: controls, live profiles, the regime map, data, export (Panel, Bokeh).

One :class:`Explorer` per browser session. Its controls set an immutable
:class:`~grainflow.explore.state.ExploreState`; every change asks the :class:`LatestOnly`
worker for a solve of the newest state. The worker solves in a thread, one state at a
time, and when it finishes solves the newest state asked for meanwhile: the states a
drag passes through while a solve runs are dropped, never queued, so dragging stays
smooth whatever a solve costs (a fraction of a millisecond for Haff's model, which is
therefore solved at once on the document's thread; milliseconds for a kinetic closure), and
the page never waits for a stale one. Results are drawn on the
session's document thread (Bokeh's rule for changing its models).

What is drawn is :func:`grainflow.solution_plot.profile_view` of the solution, the same
content as the exported figure and ``grainflow solve --plot``. The numbers of the page
(its table, and the plotted profiles) live in two Bokeh data sources named
``scalars`` and ``profiles``; the browser tests read them there. A failed solve shows its
one-line message in place of the numbers (the last good profiles stay, greyed); model
warnings show beside the plot.

The page's URL holds the state (:meth:`ExploreState.to_query`): it is rewritten on every
change, and a URL opened with a query starts from it.
"""

from __future__ import annotations

import contextlib
import html
import io
import math
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from pathlib import Path

import numpy as np

from ..errors import InputError
from .compute import (
    MAP_DELTA,
    MAP_GAMMA,
    MAP_POINTS,
    Outcome,
    map_parameters,
    map_point,
    message_of,
    regime_map,
    solve_state,
    state_at_map_point,
)
from .state import CONTROLS, UNITS, WALL_LAWS, ExploreState, model_choices

#: regime codes of the map -> (name, colour)
REGIME_STYLE = {0: ("rounded", "#9ecae1"), 1: ("blunt", "#4292c6"), 2: ("plug", "#fd8d3c"),
                -1: ("no solution", "#dddddd")}
#: the panels of the profiles: key -> (title, colour)
PANEL_STYLE = {"U": ("flow velocity U = u/√(gh)", "#1f77b4"), "V": ("thermal velocity V = v̄/√(gh)", "#d62728"),
               "T": ("temperature T = Θ/(gh)", "#d62728"), "s/d": ("gap between grains s/d", "#2ca02c"),
               "phi": ("solid fraction φ", "#2ca02c")}
#: the strips behind the profiles: the shear bands, the plug
BAND_COLOUR, BAND_ALPHA, PLUG_COLOUR, PLUG_ALPHA = "#ff7f0e", 0.15, "#7f7f7f", 0.25
#: the warnings box: Bootstrap's warning alert
WARNING_STYLE = {"overflow-y": "auto", "background": "#fff3cd", "color": "#664d03", "border": "1px solid #ffecb5",
                 "border-radius": "0.25rem", "padding": "0 0.8rem", "font-size": "13px"}
_NO_BANDS = {"x0": [], "x1": [], "color": [], "alpha": []}
_SCALAR_ORDER = ("pressure", "discharge", "band_grains", "plug_fraction", "wall_pressure_si", "discharge_si")
_SCALAR_NAMES = {"pressure": "wall pressure P0", "discharge": "discharge Q (mean U)",
                 "band_grains": "shear band (grains)", "plug_fraction": "plug fraction",
                 "wall_pressure_si": "wall pressure [Pa]", "discharge_si": "discharge [kg/(s m)]"}


def _assign(model, attr: str, value):
    """Set a Bokeh model's or Panel object's property only if it changes (each set is a message to the browser)."""
    if getattr(model, attr) != value:
        setattr(model, attr, value)


def _table_rows(columns: dict) -> dict:
    """The columns of the numbers' table with the row positions and shading of its drawing."""
    n = len(columns["name"])
    row = [-(i + 1.0) for i in range(n)]
    return {**columns, "row": row, "top": [r + 0.5 for r in row], "bottom": [r - 0.5 for r in row],
            "shade": ["#f2f2f2" if i % 2 == 0 else "#ffffff" for i in range(n)]}


class LatestOnly:
    """Run ``work(request)`` in a thread for the newest request only; ``done(request, result)`` on the document.

    A request made while one runs replaces any waiting one (it is never queued behind it);
    when the running one ends, the waiting one (the newest) starts, and the result is delivered.

    ``stale_every`` (seconds): a result that is already stale when it ends (a newer request has started) is
    delivered only if none was delivered for that long. During a drag the page then shows a frame now and
    then instead of every one, and the browser is not busy drawing a stale one when the newest arrives.
    None: every result is delivered.
    """

    def __init__(self, work, done, schedule, stale_every=None):
        self._work, self._done, self._schedule = work, done, schedule
        self._stale_every = stale_every
        self._delivered = -math.inf  # time.monotonic() of the last delivery
        self.stale_dropped = 0  # stale results not delivered (for the benchmark)
        self._handover = None  # [request, (result,) or None, Event]: a submitter waiting (see submit)
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="grainflow-explore")
        self._lock = threading.Lock()
        self._running = False
        self._waiting = None
        self._closed = False
        self.dropped = 0  # requests replaced before they started (for the benchmark)

    def submit(self, request, wait: float = 0.0) -> bool:
        """Run ``request`` now, or as the waiting one if one runs.

        ``wait`` (s): a request that starts at once is waited for up to this long, and if it ends in time
        its result is delivered here, on the caller's thread (the document's: no hop through the event loop,
        and the worker has the interpreter to itself meanwhile); True then. Otherwise (False) it is
        delivered as usual when it ends. The caller is never held longer than ``wait``.
        """
        with self._lock:
            if self._closed:
                return False
            if self._running:
                if self._waiting is not None:
                    self.dropped += 1
                self._waiting = request
                return False
            self._running = True
            slot = self._handover = [request, None, threading.Event()] if wait > 0 else None
        self._start(request)
        if slot is None:
            return False
        slot[2].wait(wait)
        with self._lock:
            if self._handover is slot:  # not ended in time: _finished delivers it as usual
                self._handover = None
            if slot[1] is None:
                return False
        self._delivered = time.monotonic()
        self._done(request, slot[1][0])
        return True

    def _start(self, request):
        future = self._pool.submit(self._work, request)
        future.add_done_callback(partial(self._finished, request))

    def _finished(self, request, future):
        if future.cancelled():  # shut down (the session closed): nothing more to start or draw
            return
        try:
            result = future.result()
        except Exception as exc:  # noqa: BLE001 - work never raises; if it does, the page says so
            result = exc
        with self._lock:
            nxt, self._waiting = (None, None) if self._closed else (self._waiting, None)
            self._running = nxt is not None
            slot = self._handover
            if slot is not None and slot[0] is request:  # the submitter waits for it: its to deliver
                self._handover = None
                slot[1] = (result,)
                slot[2].set()
                handed = True
            else:
                handed = False
        if nxt is not None:
            self._start(nxt)
            if self._stale_every is not None and time.monotonic() - self._delivered < self._stale_every:
                self.stale_dropped += 1
                return
        if handed:
            return
        self._delivered = time.monotonic()
        self._schedule(partial(self._done, request, result))

    @property
    def busy(self) -> bool:
        """Whether a request is running (a newer one must then wait its turn here, not overtake it)."""
        with self._lock:
            return self._running

    def shutdown(self):
        """Stop: nothing waiting starts, nothing running is drawn (the pool's thread ends after the running work)."""
        with self._lock:
            self._closed, self._waiting = True, None
        self._pool.shutdown(wait=False, cancel_futures=True)


class Note:
    """A small text pane that wraps its lines; set its ``object`` to plain text (it is escaped)."""

    def __init__(self, css_classes, width, mono=False):
        import panel as pn

        self._font = "font-family: monospace; font-size: 10px;" if mono else "font-size: 11px;"
        self._text = ""
        self.pane = pn.pane.HTML("", css_classes=css_classes, width=width,
                                 styles={"white-space": "pre-wrap", "overflow-wrap": "anywhere"})

    @property
    def object(self) -> str:
        return self._text

    @object.setter
    def object(self, text):

        self._text = str(text)
        self.pane.object = f'<div style="{self._font}">{html.escape(self._text)}</div>' if text else ""

    def __panel__(self):
        return self.pane


#: Panel waits this long (ms) after a widget's first change before it handles the changes that came meanwhile
#: (its default is 50 ms); the solver drops stale states itself (LatestOnly), so the wait is only latency
CHANGE_WAIT_MS = 5
#: while the newest state is being solved, a solve it made stale is drawn only if nothing was drawn for this
#: long (s): a kinetic solve takes about as long as the browser takes to draw one, and drawing every stale one
#: would hold the newest back
STALE_FRAME_S = 0.1
#: a kinetic solve is waited for this long (s) on the document's thread and drawn at once if it ends in
#: time (a warm-started solve: milliseconds); a longer one is drawn when it ends, the page live meanwhile
SOLVE_WAIT_S = 0.05
#: the page's URL is rewritten this long (ms) after the first change that it does not show yet
URL_WAIT_MS = 250


def _titled(text) -> dict:
    """A widget's title as its keyword: ``label`` (Panel 1.9 deprecates ``name`` for it) or ``name`` before."""
    import panel as pn

    return {"label": text} if "label" in pn.widgets.Select.param else {"name": text}


def _prompt(widget_class):
    """A Panel widget class that handles a change after :data:`CHANGE_WAIT_MS` instead of Panel's 50 ms."""
    return type(widget_class.__name__, (widget_class,), {"_debounce": CHANGE_WAIT_MS})


def _text(v) -> str:
    """A number as its field shows it: up to 6 significant digits."""
    return "" if v is None else f"{v:.6g}"


class NumberControl:
    """A slider (logarithmic where the range spans decades) and a field for one number of the state.

    ``on_change(name, value, display)`` is called with each new value; ``display(value)`` shows it on the
    other half (the field for a slider move, the slider for a typed number), left to the page so that it goes
    out with the redraw.
    """

    def __init__(self, name, value, on_change):
        import panel as pn
        from bokeh.models import CustomJSTickFormatter

        self.name, self.control, self._on_change = name, CONTROLS[name], on_change
        c = self.control
        self._guard = False
        if c.log:
            lo, hi = math.log10(c.lo), math.log10(c.hi)
            fmt = CustomJSTickFormatter(code="return Number(Math.pow(10, tick).toPrecision(3)).toString()")
            self.slider = _prompt(pn.widgets.FloatSlider)(**_titled(c.label), start=lo, end=hi, step=(hi - lo) / 400,
                                                 value=self._to_slider(value), format=fmt, width=190,
                                                 css_classes=[f"gf-slider-{name}"], show_value=False)
        else:
            self.slider = _prompt(pn.widgets.FloatSlider)(**_titled(c.label), start=c.lo, end=c.hi, step=(c.hi - c.lo) / 400,
                                                 value=self._to_slider(value), width=190,
                                                 css_classes=[f"gf-slider-{name}"], show_value=False)
        # a text field, not a spinner: any number may be typed (1e-5 too), and a bad one is the page's message
        self.field = _prompt(pn.widgets.TextInput)(**_titled(""), value=_text(value), width=95,
                                           css_classes=[f"gf-field-{name}"], margin=(22, 5, 5, 5))
        self.slider.param.watch(self._slid, "value")
        self.field.param.watch(self._typed, "value")
        self.layout = pn.Row(self.slider, self.field, margin=0)

    def _to_slider(self, value):
        c = self.control
        if value is None:
            value = c.lo
        if c.log:
            return math.log10(min(max(value, c.lo), c.hi)) if value > 0 else math.log10(c.lo)
        return min(max(value, c.lo), c.hi)

    def _slid(self, event):
        if self._guard:
            return
        v = 10.0 ** event.new if self.control.log else event.new
        v = float(f"{v:.4g}")
        self._on_change(self.name, v, self._set_field)  # the field shows it with the redraw (one message)

    def _typed(self, event):
        if self._guard or event.new is None:
            return
        try:
            v = float(event.new)
        except ValueError:  # the state refuses it, naming the parameter and its range
            self._on_change(self.name, event.new.strip(), None)
            return
        self._on_change(self.name, v, self._set_slider)

    @property
    def number(self):
        """The number in the field (None if it is not one)."""
        try:
            return float(self.field.value)
        except (TypeError, ValueError):
            return None

    def _set_field(self, v):
        self._guard = True
        try:
            self.field.value = _text(v)
        finally:
            self._guard = False

    def _set_slider(self, v):
        self._guard = True
        try:
            self.slider.value = self._to_slider(v)
        finally:
            self._guard = False

    def show(self, value):
        """Show ``value`` without reporting a change (the state changed elsewhere: the map, a URL, a fit)."""
        if value is None:
            return
        self._set_field(value)
        self._set_slider(value)


class Explorer:
    """One session's page: build it with :meth:`layout` (see the module docstring)."""

    def __init__(self, state: ExploreState | None = None, data_path: str | None = None, message: str | None = None):
        import panel as pn

        self.pn = pn
        self.doc = pn.state.curdoc
        self.state = state or ExploreState()
        self.outcome: Outcome | None = None
        self.loaded = None
        self.fit = None
        self.fitted_solution = None
        self._map_key = None
        self._initial_message = message
        self._page_ready = False  # (see _batched)
        self._pending, self._pending_lock = {}, threading.Lock()  # (see _queue_change)
        self._url_due = False  # (see _update_url)
        self._warm = None  # (family, solution): the worker's last kinetic solution (see _solve)
        self.solver = LatestOnly(self._solve, self._show_outcome, self._schedule, stale_every=STALE_FRAME_S)
        self.mapper = LatestOnly(self._compute_map, self._show_map, self._schedule)
        self.fitter = LatestOnly(self._run_fit, self._show_fit, self._schedule)
        self._build()
        if data_path:
            self.data_path.value = str(data_path)
        self.request()

    def shutdown(self):
        """Stop the page's workers (solve, map, fit): nothing more starts or is drawn (the session has closed)."""
        for worker in (self.solver, self.mapper, self.fitter):
            worker.shutdown()

    def _solve(self, state):
        """The worker's solve: a kinetic closure starts from the last solution of the same closure and wall law
        (a slider's neighbour: Newton converges in a few steps, to the same solution; see solve_state)."""
        family = (state.model, state.wall_law, state.units)
        start = self._warm[1] if self._warm is not None and self._warm[0] == family else None
        outcome = solve_state(state, start=start)
        if outcome.ok and state.is_kinetic:
            self._warm = (family, outcome.solution)
        return outcome

    # ---- threads -> the document ------------------------------------------------------------------
    def _schedule(self, callback):
        if self.doc is None:
            callback()
            return
        try:
            self.doc.add_next_tick_callback(callback)
        except Exception:  # noqa: BLE001 - the session has closed: nothing to draw
            pass

    def _later(self, fn, *args, **kw):
        """Run ``fn`` as a callback of the document: Panel runs its watchers outside the document's lock, and the
        page's own Bokeh models (sources, annotations) may be changed only under it."""
        self._schedule(partial(fn, *args, **kw))

    # ---- building the page --------------------------------------------------------------------------
    def _build(self):
        pn = self.pn
        from bokeh.models import ColumnDataSource

        s = self.state
        self.model = pn.widgets.Select(**_titled("model"), options=list(model_choices()), value=s.model, width=200,
                                       css_classes=["gf-model"])
        self.units = pn.widgets.RadioButtonGroup(**_titled("inputs"), options=list(UNITS), value=s.units,
                                                 css_classes=["gf-units"], width=200)
        self.wall_law = pn.widgets.Select(**_titled("wall law (kinetic closures)"), options=list(WALL_LAWS),
                                          value=s.wall_law, width=200, css_classes=["gf-wall-law"])
        self.unequal = pn.widgets.Checkbox(**_titled("the wall at Y = 1 differs"), value=(
            s.wall_restitution_right is not None or s.slip_length_right is not None), css_classes=["gf-unequal"])
        self.controls = {name: NumberControl(name, getattr(s, name) if getattr(s, name) is not None else
                                             getattr(s, name.replace("_right", "")),
                                             self._queue_change)
                         for name in CONTROLS}
        self.model.param.watch(lambda e: self._later(self._set, model=e.new), "value")
        self.units.param.watch(lambda e: self._later(self._set, units=e.new), "value")
        self.wall_law.param.watch(lambda e: self._later(self._set, wall_law=e.new), "value")
        self.unequal.param.watch(lambda e: self._later(self._unequal_changed, e), "value")

        # the profiles
        self.profiles = ColumnDataSource(data={"y": [], "U": [], "second": [], "third": []}, name="profiles")
        self.measured = {k: ColumnDataSource(data={"y": [], "v": [], "lo": [], "hi": []}, name=f"data-{k}")
                         for k in ("U", "second", "third")}
        self.fitted = ColumnDataSource(data={"y": [], "U": [], "second": [], "third": []}, name="fitted")
        self.figures, self.whiskers = [], {}
        # the shear bands and the plug: one source for the strips of all three panels (one change per solve)
        self.bands = ColumnDataSource(data=_NO_BANDS, name="bands")
        for col, key in (("U", "U"), ("second", "V"), ("third", "s/d")):
            self.figures.append(self._profile_figure(col, key))
        self.scalars = ColumnDataSource(data=_table_rows({"name": [], "key": [], "value": [], "text": []}),
                                        name="scalars")
        wrap = {"overflow-wrap": "anywhere", "word-break": "break-word"}
        self.error = pn.pane.Alert("", alert_type="danger", visible=False, css_classes=["gf-error"],
                                   sizing_mode="stretch_width", styles=wrap)
        # a fixed height: its text changes with every solve, and a box that grew would lay the page out anew
        # (HTML, not Markdown: its text changes with every solve, and Panel's Markdown parse costs milliseconds)
        self.warnings = pn.pane.HTML("", visible=False, css_classes=["gf-warnings"], sizing_mode="stretch_width",
                                     height=190, styles={**wrap, **WARNING_STYLE})

        # the regime map
        self.map_source = ColumnDataSource(data={"left": [], "right": [], "bottom": [], "top": [], "regime": [],
                                                 "color": []}, name="map")
        self.map_point = ColumnDataSource(data={"gamma": [], "delta": []}, name="map-point")
        self.map_figure = self._map_figure()
        self.map_note = Note(css_classes=["gf-map-note"], width=330)

        # data and fit
        self.data_path = pn.widgets.TextInput(**_titled("data: a grainflow dem run folder or a profile file (path)"),
                                              placeholder="runs/hot or profiles.csv", width=300,
                                              css_classes=["gf-data-path"])
        self.data_upload = pn.widgets.FileInput(accept=".csv,.nc", width=300, css_classes=["gf-data-upload"])
        self.fit_names = pn.widgets.TextInput(**_titled("constants to fit"), value="q,r", width=150,
                                              css_classes=["gf-fit-names"])
        self.fit_button = pn.widgets.Button(**_titled("fit the model"), width=140,
                                            css_classes=["gf-fit"], margin=(22, 5, 5, 5))
        self.adopt_button = pn.widgets.Button(**_titled("show the fitted channel"), width=200, disabled=True,
                                              css_classes=["gf-adopt"])
        self.clear_button = pn.widgets.Button(**_titled("clear data"), width=90, css_classes=["gf-clear"])
        self.data_note = Note(css_classes=["gf-data-note"], width=300, mono=True)
        self.data_path.param.watch(lambda e: self._later(self._load, e.new), "value")
        self.data_upload.param.watch(lambda e: self._later(self._uploaded, e), "value")
        self.fit_button.on_click(lambda e: self._later(self._fit))
        self.adopt_button.on_click(lambda e: self._later(self._adopt_fit))
        self.clear_button.on_click(lambda e: self._later(self._clear_data))

        # export
        self.downloads = [
            pn.widgets.FileDownload(callback=self._exporting(self._case_file), filename="case.toml", label="case file",
                                    css_classes=["gf-export-case"], width=140),
            pn.widgets.FileDownload(callback=self._exporting(self._csv_file), filename="profiles.csv",
                                    label="profiles CSV",
                                    css_classes=["gf-export-csv"], width=140),
            pn.widgets.FileDownload(callback=self._exporting(partial(self._figure_file, "png")),
                                    filename="grainflow.png",
                                    label="figure PNG", css_classes=["gf-export-png"], width=140),
            pn.widgets.FileDownload(callback=self._exporting(partial(self._figure_file, "pdf")),
                                    filename="grainflow.pdf",
                                    label="figure PDF", css_classes=["gf-export-pdf"], width=140),
        ]
        self._update_visibility()

    def _profile_figure(self, col, key):
        from bokeh.models import Whisker
        from bokeh.plotting import figure

        title, colour = PANEL_STYLE[key]
        fig = figure(width=330, height=300, x_range=(0, 1), toolbar_location="above",
                     tools="pan,wheel_zoom,box_zoom,reset,save,hover", x_axis_label="Y = y/h", y_axis_label=title,
                     name=f"panel-{col}", output_backend="canvas")
        fig.vstrip(x0="x0", x1="x1", source=self.bands, fill_color="color", fill_alpha="alpha", line_alpha=0,
                   name=f"bands-{col}")
        fig.line("y", col, source=self.profiles, line_width=2.2, color=colour, name=f"line-{col}",
                 legend_label="model")
        fig.line("y", col, source=self.fitted, line_width=1.5, color="black", line_dash="dashed",
                 legend_label="fitted model", name=f"fitted-{col}")
        fig.scatter("y", "v", source=self.measured[col], size=5, color="black", fill_color="white",
                    legend_label="data")
        whisker = Whisker(source=self.measured[col], base="y", upper="hi", lower="lo", line_color="black",
                          line_width=0.8, visible=False)
        fig.add_layout(whisker)
        self.whiskers[col] = whisker
        fig.y_range.start = 0
        # the browser fits the range to each new profile: not sent back (the server never reads it, and each
        # message back would queue before the next slider value)
        fig.x_range.syncable = fig.y_range.syncable = False
        fig.toolbar.logo = None
        fig.legend.location = "bottom_center"
        fig.legend.label_text_font_size = "8pt"
        fig.legend.background_fill_alpha = 0.6
        fig.legend.visible = False
        fig.hover.tooltips = [("Y", "@y{0.000}"), ("value", f"@{col}{{0.0000}}")]
        return fig

    def _map_figure(self):
        from bokeh.events import Tap
        from bokeh.plotting import figure

        fig = figure(width=330, height=300, x_axis_type="log", y_axis_type="log", x_range=MAP_GAMMA,
                     y_range=MAP_DELTA, tools="tap", toolbar_location=None, x_axis_label="inelasticity γ",
                     y_axis_label="grain size δ = d/h", title="regime map (click to set γ, δ)", name="regime-map")
        fig.quad(left="left", right="right", bottom="bottom", top="top", color="color", source=self.map_source,
                 line_alpha=0, legend_field="regime", nonselection_alpha=1.0, selection_alpha=1.0)
        # on the overlay layer: moving the marker repaints it alone, not the map's 1296 cells
        fig.scatter("gamma", "delta", source=self.map_point, size=13, marker="circle_cross", fill_color="white",
                    line_color="black", line_width=2, level="overlay")
        fig.legend.location = "top_left"  # over the rounded flows, one colour there
        fig.legend.label_text_font_size = "8pt"
        fig.legend.background_fill_alpha = 0.7
        fig.on_event(Tap, lambda e: self._later(self._map_tapped, e))
        return fig

    def layout(self):
        """The page: controls on the left; profiles, numbers, warnings, the map, data and export on the right."""
        pn = self.pn
        c = self.controls
        def group(title, names):
            return pn.Column(pn.pane.Markdown(f"**{title}**", margin=(0, 5)), *[c[n].layout for n in names],
                             margin=(0, 0, 8, 0))

        self.group_dimensionless = group("channel (dimensionless)", ("gamma", "delta", "free_space"))
        self.group_si = group("channel (SI)", ("grain_diameter", "channel_width", "grain_density", "restitution",
                                               "solid_fraction"))
        self.group_walls = pn.Column(pn.pane.Markdown("**walls**", margin=(0, 5)), c["wall_restitution"].layout,
                                     c["slip_length"].layout, self.unequal, c["wall_restitution_right"].layout,
                                     c["slip_length_right"].layout, self.wall_law, c["specularity"].layout)
        self.group_constants = group("model constants", ("t", "q", "r", "a"))
        self._update_visibility()
        sidebar = pn.Column(self.model, self.units, self.group_dimensionless, self.group_si, self.group_walls,
                            self.group_constants, width=320, scroll=True, height=900, css_classes=["gf-sidebar"])
        profiles = pn.Row(*[pn.pane.Bokeh(f) for f in self.figures])
        numbers = pn.Column(self.error, pn.pane.Bokeh(self.scalars_table()), self.warnings, width=310)
        data = pn.Column(pn.pane.Markdown("**data**", margin=(0, 5)), self.data_path, self.data_upload,
                         pn.Row(self.fit_names, self.fit_button), pn.Row(self.adopt_button, self.clear_button),
                         self.data_note, width=320)
        export = pn.Column(pn.pane.Markdown("**export** (the page's URL holds the state: a link reproduces it)",
                                            margin=(0, 5)), pn.Row(*self.downloads[:2]), pn.Row(*self.downloads[2:]))
        main = pn.Column(profiles, pn.Row(numbers, pn.Column(pn.pane.Bokeh(self.map_figure), self.map_note),
                                          pn.Column(data, export)))
        header = pn.pane.Markdown("### grainflow explore — steady granular flow in a vertical channel",
                                  margin=(0, 10))
        return pn.Column(header, pn.Row(sidebar, main), css_classes=["gf-page"])

    def scalars_table(self):
        """The numbers as a two-column table drawn on a canvas (text glyphs of the ``scalars`` source).

        Bokeh's DataTable did not redraw when its source was replaced from the server, and an HTML text
        would lay the whole page out anew on every solve; text glyphs redraw with the canvas alone.
        """
        from bokeh.plotting import figure

        if not hasattr(self, "_table"):
            fig = figure(width=300, height=200, x_range=(0, 1), y_range=(-7.5, 0.6), toolbar_location=None,
                         tools="", name="scalar-table", min_border=2, outline_line_color=None)
            fig.axis.visible = False
            fig.grid.visible = False
            fig.quad(left=0, right=1, top="top", bottom="bottom", source=self.scalars, fill_color="shade",
                     line_alpha=0)
            fig.text(x=0.02, y="row", text="name", source=self.scalars, text_font_size="9pt",
                     text_baseline="middle")
            fig.text(x=0.66, y="row", text="text", source=self.scalars, text_font_size="9pt",
                     text_baseline="middle", text_font_style="bold")
            fig.text(x=[0.02, 0.66], y=[0.1, 0.1], text=["quantity", "value"], text_font_size="9pt",
                     text_baseline="middle", text_color="#666")
            self._table = fig
        return self._table

    # ---- state changes --------------------------------------------------------------------------------
    def _batched(self):
        """All the changes of a redraw in one message to the browser, once it is known to have the page.

        Bokeh sends each property change as a message of its own, and each message costs the server a pass over
        every model of the page (about 400) and the browser a pass of its own. Panel's hold sends them as one;
        but it writes to the socket directly, and before the browser has the document (a session's first solve,
        drawn from the worker) such a message can be lost and the page would wait for ever. A change that came
        from the page proves the browser has it.
        """
        return self.pn.io.hold() if self._page_ready else contextlib.nullcontext()

    def _queue_change(self, name, value, display):
        """A control's new value (from Panel's thread of watchers): the newest value of each control waits for
        one callback of the document, so values that come faster than they are drawn are dropped, not queued."""
        with self._pending_lock:
            first = not self._pending
            self._pending[name] = (value, display)
        if first:
            self._schedule(self._apply_changes)

    def _apply_changes(self):
        with self._pending_lock:
            pending, self._pending = self._pending, {}
        changes = {n: v for n, (v, _) in pending.items() if not (n.endswith("_right") and not self.unequal.value)}
        self._page_ready = True
        with self._batched():
            for v, display in pending.values():
                if display is not None:
                    display(v)
            if changes:
                self._set(**changes)

    def _unequal_changed(self, event):
        self._page_ready = True
        with self._batched():
            self._unequal_set(event)

    def _unequal_set(self, event):
        if event.new:
            self._set(wall_restitution_right=self.controls["wall_restitution_right"].number,
                      slip_length_right=self.controls["slip_length_right"].number)
        else:
            self._set(wall_restitution_right=None, slip_length_right=None)

    def _set(self, **changes):
        """A new state from the controls; a value its control refuses is shown as the page's message."""
        try:
            self.state = self.state.replace(**changes)
        except InputError as exc:
            self._show_message(message_of(exc))
            return
        self._update_visibility()
        self.request()

    def set_state(self, state: ExploreState):
        """Show ``state`` on every control and solve it (the map, a fit, a URL)."""
        self.state = state
        self.model.value, self.units.value, self.wall_law.value = state.model, state.units, state.wall_law
        self.unequal.value = state.wall_restitution_right is not None or state.slip_length_right is not None
        self.state = state  # the watchers above re-set it from the same values
        for name, ctl in self.controls.items():
            ctl.show(getattr(state, name))
        self._update_visibility()
        self.request()

    def _update_visibility(self):
        s = self.state
        for name, ctl in self.controls.items():
            on = s.active(name)
            if name.endswith("_right"):
                on = on and (s.wall_restitution_right is not None or s.slip_length_right is not None)
            if name == "specularity":
                on = s.is_kinetic and s.wall_law == "johnson-jackson"
            if name in ("slip_length", "slip_length_right") and s.is_kinetic:
                on = on and s.wall_law == "hui"
            ctl.layout.visible = on
        self.wall_law.visible = s.is_kinetic
        self.units.disabled = s.is_kinetic
        for attr, on in (("group_dimensionless", not s.si), ("group_si", s.si), ("group_constants", not s.is_kinetic)):
            if hasattr(self, attr):
                getattr(self, attr).visible = on

    def request(self):
        """Solve the current state and move the map.

        Haff's model solves in well under a millisecond: here and now, on the document's thread (no thread
        hop; the changes that arrive meanwhile are merged by Panel into one, the newest). A kinetic closure
        takes milliseconds to a second: in the worker, the newest state only (:class:`LatestOnly`), so the
        page stays live; waited for up to :data:`SOLVE_WAIT_S` and drawn at once if it ends in time.
        """
        if self.state.is_kinetic or self.solver.busy:
            self.solver.submit(self.state, wait=SOLVE_WAIT_S)
        else:
            self._show_outcome(self.state, solve_state(self.state))
        self._update_url()
        self._update_map()

    def _update_url(self):
        """The page's URL follows the state :data:`URL_WAIT_MS` after its last change: rewriting it is a history
        entry and a message back from the browser, too much for every step of a drag."""
        if self.doc is None:
            self._write_url()
        elif not self._url_due:
            self._url_due = True
            try:
                self.doc.add_timeout_callback(self._write_url, URL_WAIT_MS)
            except Exception:  # noqa: BLE001 - the session has closed
                pass

    def _write_url(self):
        self._url_due = False
        loc = self.pn.state.location
        if loc is not None:
            query = self.state.to_query()
            try:
                loc.search = ("?" + query) if query else ""
            except Exception:  # noqa: BLE001 - no browser location (a test without a page)
                pass

    # ---- drawing --------------------------------------------------------------------------------------
    def _show_message(self, text):
        self.error.object = text
        self.error.visible = True
        for fig in self.figures:
            fig.background_fill_color = "#f4f4f4"

    def _show_outcome(self, state, outcome):
        with self._batched():
            self._draw_outcome(state, outcome)

    def _draw_outcome(self, state, outcome):
        if isinstance(outcome, BaseException):  # the worker itself failed
            outcome = Outcome(state=state, message=message_of(outcome))
        if state != self.state and not outcome.ok:
            return  # a stale failure: the newest state is on its way
        self.outcome = outcome
        for button in self.downloads[1:]:  # the profiles and the figure need a solution
            _assign(button, "disabled", not outcome.ok)
        if not outcome.ok:
            self._show_message(outcome.message)
            self.warnings.visible = False
            self.scalars.data = _table_rows({"name": [], "key": [], "value": [], "text": []})
            return
        if self._initial_message is None or state != self.state:
            if self.error.visible:
                self.error.visible = False
        else:  # a message about the start (a bad URL or case file) stays until the state changes
            self.error.object, self.error.visible = self._initial_message, True
            self._initial_message = None
        if self.figures[0].background_fill_color != "white":
            for fig in self.figures:
                fig.background_fill_color = "white"
        view = outcome.view
        keys = list(view.panels)
        self.profiles.data = {"y": view.y, "U": view.panels[keys[0]], "second": view.panels[keys[1]],
                              "third": view.panels[keys[2]]}
        for fig, key in zip(self.figures, keys):
            _assign(fig.yaxis, "axis_label", PANEL_STYLE[key][0])
        (l0, l1), (r0, r1) = view.bands
        strips = [(l0, l1, BAND_COLOUR, BAND_ALPHA), (r0, r1, BAND_COLOUR, BAND_ALPHA)]
        if view.plug is not None:
            strips.append((view.plug[0], view.plug[1], PLUG_COLOUR, PLUG_ALPHA))
        self.bands.data = {k: list(col) for k, col in zip(_NO_BANDS, zip(*strips))}
        names = [k for k in _SCALAR_ORDER if k in view.scalars]
        # the solve's time is a row of the table: a text elsewhere would lay the page out anew on every solve
        rows = {"name": [_SCALAR_NAMES[k] for k in names] + [f"solve time [ms] ({view.model})"],
                "key": names + ["solve_ms"],
                "value": [float(view.scalars[k][0]) for k in names] + [outcome.seconds * 1e3],
                "text": [f"{view.scalars[k][0]:.6g}" for k in names] + [f"{outcome.seconds * 1e3:.2f}"]}
        self.scalars.data = _table_rows(rows)
        if view.warnings:
            text = ("<p><strong>the model's assumptions:</strong></p><ul>"
                    + "".join(f"<li>{html.escape(w)}</li>" for w in view.warnings) + "</ul>")
            _assign(self.warnings, "object", text)
            self.warnings.visible = True
        else:
            self.warnings.visible = False
        self._draw_data()

    # ---- the regime map -------------------------------------------------------------------------------
    def _compute_map(self, state):
        try:
            return regime_map(state, n=MAP_POINTS if state.wall_restitution_right is None and
                              state.slip_length_right is None else 14)
        except Exception as exc:  # noqa: BLE001 - the map says why it is missing
            return exc

    def _update_map(self):
        s = self.state
        point = map_point(s)
        self.map_point.data = {"gamma": [point[0]] if point else [], "delta": [point[1]] if point else []}
        if s.is_kinetic:
            self.map_note.object = "the regime map is Haff's model's (choose haff-model)"
            self.map_figure.visible = False
            self.map_source.data = {k: [] for k in self.map_source.data}
            self._map_key = None
            return
        try:
            key = tuple(sorted(map_parameters(s).items()))
        except InputError as exc:
            self.map_note.object = message_of(exc)
            return
        self.map_figure.visible = True
        if key != self._map_key:
            self._map_key = key
            self.map_note.object = "computing the map ..."
            self.mapper.submit(s)

    def _show_map(self, state, result):
        if isinstance(result, BaseException):
            self.map_note.object = message_of(result)
            return
        g, d = np.log10(result.gamma), np.log10(result.delta)
        dg, dd = g[1] - g[0], d[1] - d[0]
        gg, ddd = np.meshgrid(g, d)
        codes = result.codes.ravel()
        self.map_source.data = {
            "left": 10 ** (gg.ravel() - dg / 2), "right": 10 ** (gg.ravel() + dg / 2),
            "bottom": 10 ** (ddd.ravel() - dd / 2), "top": 10 ** (ddd.ravel() + dd / 2),
            "regime": [REGIME_STYLE[int(c)][0] for c in codes], "color": [REGIME_STYLE[int(c)][1] for c in codes]}
        fixed = result.fixed
        self.map_note.object = (f"at ΔH = {fixed['free_space']:.3g}, e_w = {fixed['wall_restitution']:.3g}:\n"
                                "blunt: mean U / centre U ≥ 3/4; plug: V < 1 % of its max")

    def _map_tapped(self, event):
        if self.state.is_kinetic or event.x is None or event.y is None:
            return
        try:
            self.set_state(state_at_map_point(self.state, event.x, event.y))
        except InputError as exc:
            self._show_message(message_of(exc))

    # ---- data -----------------------------------------------------------------------------------------
    def _uploaded(self, event):
        if not event.new:
            return
        folder = Path(tempfile.mkdtemp(prefix="grainflow-explore-"))
        name = Path(self.data_upload.filename or "data.csv").name
        path = folder / name
        path.write_bytes(event.new)
        self._load(str(path))

    def _load(self, path):
        from .data import load_data, state_of_problem

        if not path:
            return
        try:
            self.loaded = load_data(path, self.state)
        except Exception as exc:  # noqa: BLE001 - a bad file is a message
            self.loaded = None
            self.data_note.object = ""
            self._show_message(message_of(exc))
            self._draw_data()
            return
        self.fit, self.fitted_solution = None, None
        self.adopt_button.disabled = True
        self.data_note.object = self.loaded.describe()
        if self.loaded.recorded:
            self.set_state(state_of_problem(self.state, self.loaded.start))
        else:
            self._draw_data()

    def _clear_data(self):
        self.loaded, self.fit, self.fitted_solution = None, None, None
        self.data_note.object = ""
        self.adopt_button.disabled = True
        self._draw_data()

    def _fit(self):
        """Fit in the worker thread (a fit takes up to seconds: the page stays live); drawn when done."""
        if self.loaded is None:
            self._show_message("input: load a data file first (a grainflow dem run folder or a profile file)")
            return
        self.data_note.object = self.loaded.describe() + "\nfitting " + self.fit_names.value + " ..."
        self.fitter.submit((self.loaded, self.fit_names.value))

    @staticmethod
    def _run_fit(request):
        from ..solution import solve_steady
        from .data import fit_data

        loaded, names = request
        try:
            fit = fit_data(loaded, names)
            return fit, solve_steady(fit.problem)
        except Exception as exc:  # noqa: BLE001 - a fit the data cannot make is a message
            return exc

    def _show_fit(self, request, result):
        if request[0] is not self.loaded:
            return  # other data were loaded meanwhile
        if isinstance(result, BaseException):
            self.fit, self.fitted_solution = None, None
            self.data_note.object = self.loaded.describe()
            self._show_message(message_of(result))
            self._draw_data()
            return
        self.fit, self.fitted_solution = result
        self.error.visible = False
        self.adopt_button.disabled = False
        self.data_note.object = self.loaded.describe() + "\n" + self.fit.summary()
        self._draw_data()

    def _adopt_fit(self):
        from .data import state_of_problem

        if self.fit is not None:
            self.set_state(state_of_problem(self.state, self.fit.problem))

    def _draw_data(self):
        from ..solution_plot import data_panels, profile_view

        empty = {"y": [], "v": [], "lo": [], "hi": []}
        view = self.outcome.view if self.outcome is not None and self.outcome.ok else None
        measured = data_panels(self.loaded.data, view, self.loaded.dimension) if (
            self.loaded is not None and view is not None) else {}
        keys = list(view.panels) if view is not None else []
        for col, key in zip(("U", "second", "third"), keys or [None] * 3):
            if key in measured:
                y, v, e = measured[key]
                self.whiskers[col].visible = e is not None
                e = np.zeros_like(v) if e is None else np.asarray(e, dtype=float)
                self.measured[col].data = {"y": np.asarray(y), "v": np.asarray(v), "lo": v - e, "hi": v + e}
            elif len(self.measured[col].data.get("y", [])):  # (an empty source stays as it is: nothing sent)
                self.measured[col].data = dict(empty)
        if self.fitted_solution is not None and view is not None and view.model == "haff":
            fv = profile_view(self.fitted_solution)
            fk = list(fv.panels)
            self.fitted.data = {"y": fv.y, "U": fv.panels[fk[0]], "second": fv.panels[fk[1]],
                                "third": fv.panels[fk[2]]}
        elif len(self.fitted.data.get("y", [])):
            self.fitted.data = {"y": [], "U": [], "second": [], "third": []}
        show = bool(measured) or self.fitted_solution is not None
        for legend in self.figures[0].legend:  # one legend, where U leaves room under its curve
            _assign(legend, "visible", show)

    # ---- export ---------------------------------------------------------------------------------------
    def _good(self):
        if self.outcome is None or not self.outcome.ok or self.outcome.state != self.state:
            raise InputError("export", "a solved channel", "none", "the page shows no solution of its state")
        return self.outcome

    def _exporting(self, make):
        """``make`` for a download button: a failure is the page's message (and an empty file), never a traceback."""
        def callback():
            try:
                return make()
            except Exception as exc:  # noqa: BLE001 - the page says what went wrong
                self._later(self._show_message, message_of(exc))
                return io.BytesIO(b"")
        return callback

    def _case_file(self):
        return io.BytesIO(self.state.case_text().encode())

    def _csv_file(self):
        outcome = self._good()
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "profiles.csv"
            outcome.solution.to_csv(path)
            return io.BytesIO(path.read_bytes())

    def _figure_file(self, fmt):
        from ..solution_plot import figure_bytes

        outcome = self._good()
        kw = {}
        if self.loaded is not None:
            kw = {"data": self.loaded.data, "dimension": self.loaded.dimension}
        if self.fitted_solution is not None and outcome.view.model == "haff":
            kw["fitted"] = self.fitted_solution
        return io.BytesIO(figure_bytes(outcome.solution, fmt, **kw))


def start_state(args: dict, case_path=None) -> tuple:
    """The first state of a session, and a message: the URL's query, else the --case file, else the defaults."""
    if args:
        try:
            return ExploreState.from_query(args), None
        except Exception as exc:  # noqa: BLE001 - a bad link starts from the defaults, saying why
            return ExploreState(), message_of(exc)
    if case_path:
        from ..case import Case

        try:
            return ExploreState.from_case(Case.load(case_path)), None
        except Exception as exc:  # noqa: BLE001
            return ExploreState(), message_of(exc)
    return ExploreState(), None


#: Run in the page once its document is ready. Bokeh lays a plot out anew on every change of its data and
#: writes the plot's grid template to a <style> element each time, even when it is the text already there; every
#: such write makes the browser recompute the style of the whole page the next time a plot reads a colour
#: (Bokeh looks for a CSS override of each visual property on every paint). Skipping the writes that change
#: nothing halves a redraw's painting (measured: 60 ms -> 30 ms per solve for the page's five plots in headless
#: Chromium on two cores). A pure optimisation: where Bokeh's internals differ, nothing is changed.
SAME_STYLE_NO_WRITE = """
try {
  const P = Bokeh.require("core/dom").InlineStyleSheet.prototype;
  if (!P._gf_same_style_no_write) {
    const update = P._update;
    P._update = function (css) { if (this.el.textContent !== css) update.call(this, css); };
    P._gf_same_style_no_write = true;
  }
} catch (e) { /* another Bokeh: leave it as it is */ }
"""


def make_page(case_path=None, data_path=None):
    """The function the server calls for every new session: its :class:`Explorer`'s page."""
    import panel as pn
    from bokeh.models import CustomJS

    args = {k: v for k, v in (pn.state.session_args or {}).items()}
    state, message = start_state(args, case_path)
    explorer = Explorer(state, data_path=data_path, message=message)
    page = explorer.layout()
    pn.state.on_session_destroyed(lambda ctx: explorer.shutdown())
    page.explorer = explorer  # for tests in the same process
    if pn.state.curdoc is not None:
        pn.state.curdoc.js_on_event("document_ready", CustomJS(code=SAME_STYLE_NO_WRITE))
    return page


__all__ = ["Explorer", "LatestOnly", "NumberControl", "make_page", "start_state"]
