r"""One figure style for every grainflow figure, and the axis labels of the recurring quantities.

Every figure function of grainflow (the paper's figures, the regime map, the transient
figures and animation, the start-up study, the DEM comparison, the fit) builds its figure
inside :func:`figure_style` and labels its axes from :data:`LABELS`, so that

* the look is set in one place (:data:`STYLE`: fonts of 6.5-8.5 pt at the printed size,
  constrained layout, ticks inside, PNG at :data:`DPI`, fonts embedded in PDF);
* a quantity has the same symbol and units in every figure (``LABELS["U"]`` is always
  :math:`U = u/\sqrt{gh}`);
* importing or calling grainflow never changes a user's matplotlib state: the figures are
  :class:`matplotlib.figure.Figure` objects made without pyplot (no global figure list, no
  backend switch), and the style is an :func:`matplotlib.rc_context`, undone on exit.

Figure sizes are the printed sizes: :data:`COLUMN` (one journal column) and :data:`PAGE`
(the full text width), in inches.

Examples
--------
>>> from grainflow.style import COLUMN, LABELS, figure_style, new_figure, save_figure
>>> with figure_style():
...     fig, ax = new_figure(width=COLUMN, height=2.6)
...     _ = ax.set(xlabel=LABELS["Y"], ylabel=LABELS["U"])
...     save_figure(fig, "profile.png")  # doctest: +SKIP
"""

from __future__ import annotations

import contextlib
import math
import os
import threading
import weakref
from pathlib import Path

import numpy as np

#: width of one journal column and of the full text (inches); figures are made at their printed size
COLUMN = 3.5
PAGE = 7.2

#: resolution of the PNG files (dots per inch); PDF files are vector graphics
DPI = 300

#: the rcParams of every grainflow figure
STYLE = {
    "font.size": 8.0,
    "axes.titlesize": 8.0,
    "axes.labelsize": 8.0,
    "xtick.labelsize": 7.5,
    "ytick.labelsize": 7.5,
    "legend.fontsize": 7.0,
    "legend.title_fontsize": 7.0,
    "figure.titlesize": 8.5,
    "mathtext.fontset": "dejavusans",  # the same face as the text
    "axes.linewidth": 0.6,
    "axes.titlepad": 4.0,
    "axes.labelpad": 5.0,  # a mathtext label's subscripts reach below its box: a point more than the default
    "lines.linewidth": 1.2,
    "lines.markersize": 3.5,
    "errorbar.capsize": 1.5,
    "xtick.direction": "in",
    "ytick.direction": "in",
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "xtick.minor.width": 0.45,
    "ytick.minor.width": 0.45,
    "xtick.major.size": 3.0,
    "ytick.major.size": 3.0,
    "xtick.minor.size": 1.8,
    "ytick.minor.size": 1.8,
    # room between the x tick labels and the axis: the lowest y label (and a right-hand axis's) sits at a corner
    "xtick.major.pad": 6.0,
    "legend.frameon": True,
    "legend.framealpha": 0.9,
    "legend.edgecolor": "0.8",
    "legend.fancybox": False,
    "legend.borderaxespad": 0.4,
    "legend.handlelength": 1.8,
    # the figure at the resolution of its PNG: text (mathtext above all) is laid out at one resolution
    # only, so the layout passes, the PNG and a test's redraw share matplotlib's text caches
    "figure.dpi": DPI,
    "figure.constrained_layout.use": True,
    "figure.constrained_layout.h_pad": 0.03,
    "figure.constrained_layout.w_pad": 0.03,
    "savefig.dpi": "figure",
    "savefig.facecolor": "white",
    "pdf.fonttype": 42,  # TrueType fonts embedded: what journals ask for (not Type 3)
    "ps.fonttype": 42,
    "image.cmap": "viridis",
}

#: axis labels (mathtext, with units) of the quantities that recur across figures
LABELS = {
    # positions and times
    "Y": r"$Y = y/h$",
    "Y_dem": r"$Y = (y - d/2)/h$",
    "tau": r"time $\tau$ [$\sqrt{h/g}$]",
    "t_dem": r"time $t$ [$\sqrt{d/g}$]",
    # the model's fields
    "U": r"flow velocity $U = u/\sqrt{gh}$",
    "V": r"thermal velocity $V = \bar{v}/\sqrt{gh}$",
    "T": r"granular temperature $T = \bar{v}^2/(3gh)$",
    "nu": r"solid fraction $\nu$",
    "S": r"gap $S = s/h$",
    "s/d": r"gap between grains $s/d$",
    "density": r"bulk density $\rho/\rho_\mathrm{max} = (1 + s/d)^{-3}$",
    "P": r"wall pressure $P = p_w/(\rho g h)$",
    "Q": r"discharge $Q = \int_0^1 U\,\mathrm{d}Y$",
    "energy": r"energy $E$ [$\rho g h^2$]",
    # parameters
    "gamma": r"inelasticity $\gamma$",
    "delta": r"grain size $\delta = d/h$",
    "free_space": r"free space $\Delta H$",
    "wall_restitution": r"wall restitution $e_w$",
    # derived numbers
    "band_h": r"shear-band thickness $w/h$",
    "band_d": r"shear-band thickness $w/d$",
    "plug_fraction": r"plug fraction $f_\mathrm{plug}$ of the width",
    "bluntness": r"bluntness $B = \bar{U}/U_c$",
    "development_time": r"development time $\tau_\mathrm{dev}$ [$\sqrt{h/g}$]",
    # DEM
    "U_dem": r"mean velocity $\bar{u}$ [$\sqrt{gd}$]",
    "V_dem": r"$V = \bar{v}/\sqrt{gh}$,  $\bar{v}^2 = \Sigma_i\, T_{ii}$",
    "anisotropy": r"anisotropy $T_{xx}/T_{yy}$",
    "load": r"wall shear force / weight $F_w/W$",
}

#: labels of the observables of a profile fit (:mod:`grainflow.fitting`), by observable name
OBSERVABLE_LABELS = {
    "flow_velocity": LABELS["U"],
    "thermal_velocity": LABELS["V"],
    "granular_temperature": LABELS["T"],
    "solid_fraction": LABELS["nu"],
}


#: held while a figure is made in the style: rcParams are global, so two threads that drew at once
#: (``grainflow dem --jobs 2`` runs its cases in threads) would each restore the other's settings
#: halfway through its figure
_STYLE_LOCK = threading.RLock()


@contextlib.contextmanager
def figure_style():
    """Apply :data:`STYLE` for the figures made and saved inside the ``with`` block.

    The user's rcParams are restored on exit. Build *and* save a figure inside the block:
    matplotlib reads some parameters (tick labels, savefig) only when it draws. Blocks in
    different threads run one after the other (a lock); nested blocks in one thread are fine.
    """
    import matplotlib

    with _STYLE_LOCK, matplotlib.rc_context(STYLE):
        yield


def new_figure(nrows=1, ncols=1, *, width=COLUMN, height=2.6, squeeze=True, **subplots_kw):
    """A figure of the printed size ``width`` x ``height`` (inches) with its axes, without pyplot.

    Call inside :func:`figure_style`. The figure is a plain :class:`matplotlib.figure.Figure`
    with constrained layout: it joins no global figure list and needs no ``close``.

    Parameters
    ----------
    nrows, ncols : int
        The grid of axes.
    width, height : float
        The printed size in inches (:data:`COLUMN` or :data:`PAGE` wide).
    squeeze, **subplots_kw
        As for :meth:`matplotlib.figure.Figure.subplots` (``sharex``, ``sharey``, ...).

    Returns
    -------
    (Figure, Axes or array of Axes)
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=squeeze, **subplots_kw)
    return fig, axes


#: figures given their extra layout pass by :func:`save_figure` (weak: a figure dropped is forgotten)
_LAID_OUT = weakref.WeakSet()


def save_figure(fig, path, **kwargs) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix, PNG at :data:`DPI`) and return the path.

    The file is written under a temporary name and renamed, so an interrupted write never
    leaves a half file under the final name. PDF files carry no creation date, so that the
    same figure gives the same file.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : path
        The file; its suffix gives the format (no suffix: PNG).
    **kwargs
        Passed to :meth:`~matplotlib.figure.Figure.savefig` (``dpi`` defaults to :data:`DPI`).

    Returns
    -------
    Path
    """
    path = Path(path)
    fmt = path.suffix[1:].lower() or "png"
    tmp = path.with_name(f".{path.name}.tmp")
    if fmt == "pdf":
        kwargs.setdefault("metadata", {"CreationDate": None})
    # a layout pass first: constrained layout sizes the margins with the tick labels of the axes as they
    # are, then shrinks the axes, and a shorter axis can get other ticks (0, 1, 2 becoming 0.0, 0.5, ...,
    # wider); laid out once more from the shrunk axes, the labels it leaves room for are the ones drawn.
    # Once per figure: a second file of it (the PDF after the PNG) keeps the settled layout of the first.
    first = fig not in _LAID_OUT
    if first:
        fig.draw_without_rendering()
    try:
        fig.savefig(tmp, format=fmt, dpi=kwargs.pop("dpi", DPI), **kwargs)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    if first:
        _LAID_OUT.add(fig)
        fig.set_layout_engine("none")  # the layout stays as it is (positions in figure fractions)
    return path


def power_of_ten(x: float) -> str:
    r"""``x`` in mathtext, as a power of ten where it is one: 1e-05 → ``$10^{-5}$``, 3e-4 → ``$3\times10^{-4}$``."""
    if x == 0 or not math.isfinite(x):
        return f"${x:g}$"
    e = math.floor(math.log10(abs(x)) + 1e-12)
    m = x / 10**e
    if e in (-1, 0, 1, 2):
        return f"${x:g}$"
    if abs(m - round(m)) < 1e-9:
        m = round(m)
    return f"$10^{{{e}}}$" if m == 1 else f"${m:g}\\times10^{{{e}}}$"


def halo(color="black", width=2.0) -> list:
    """Path effects that outline a line or a text in ``color``: readable on any part of a colour map."""
    from matplotlib import patheffects

    return [patheffects.withStroke(linewidth=width, foreground=color)]


def plain_log_ticks(axis, lo: float, hi: float):
    """Ticks of a logarithmic ``axis`` over [lo, hi] that read as numbers, never as 6×10⁰.

    Over less than about a decade and a half, ticks at 1, 2 and 5 times the powers of ten,
    labelled as plain numbers (0.5, 1, 2), and unlabelled minor ticks; over more, the powers
    of ten as matplotlib labels them (10⁻², 10⁻¹, 10⁰), minor ticks unlabelled.

    Parameters
    ----------
    axis : matplotlib.axis.Axis
        ``ax.xaxis`` or ``ax.yaxis`` of a logarithmic axis.
    lo, hi : float
        The range of the data on it.
    """
    from matplotlib import ticker

    decades = math.log10(max(hi, lo) / min(hi, lo)) if lo > 0 and hi > 0 else 2.0
    if decades < 1.5:
        axis.set_major_locator(ticker.LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(ticker.FuncFormatter(_plain_number))
    else:
        axis.set_major_locator(ticker.LogLocator(base=10.0))
        axis.set_major_formatter(ticker.LogFormatterSciNotation())
    axis.set_minor_locator(ticker.LogLocator(base=10.0, subs=np.arange(2, 10) * 1.0))
    axis.set_minor_formatter(ticker.NullFormatter())


def _plain_number(v, _pos=None) -> str:
    """A tick value as a plain number (a power of ten in mathtext outside 1e-3 ... 1e4)."""
    if v <= 0 or not math.isfinite(v):
        return ""
    if 1e-3 <= v < 1e4:
        return f"{v:.6g}"
    return power_of_ten(v)
