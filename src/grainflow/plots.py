"""Figures: the paper's Figures 2-6 reproduced from the steady solver.

Each figure is written as PNG and PDF, with a CSV table of its key numbers, in the
shared style of :mod:`grainflow.style`. Parameters are those of the paper's captions
(t = q = r = a = 1).
"""

from __future__ import annotations

import csv
from pathlib import Path

from .solution import solve
from .style import COLUMN, LABELS, PAGE, figure_style, new_figure, save_figure

#: (figure, caption parameters) of the paper
PAPER_CASES = {
    "fig2": [dict(gamma=0.01, delta=0.01, free_space=0.1, wall_restitution=0.66)],
    "fig3": [dict(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=e) for e in (0.25, 0.69, 0.84)],
    "fig6": [dict(gamma=0.1, delta=0.05, free_space=0.1, wall_restitution=0.62)],
}
_KEYS = ["pressure", "wall_thermal_velocity", "center_thermal_velocity", "max_thermal_velocity",
         "max_thermal_velocity_position", "center_flow_velocity", "mean_flow_velocity", "wall_gap", "center_gap",
         "max_gap_over_diameter", "shear_band_thickness", "shear_band_thickness_grains", "plug_fraction",
         "damping_length"]
_HEIGHT = 2.7  # inches: one column wide, a little less tall


def _table(path: Path, sols):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["gamma", "delta", "free_space", "wall_restitution"] + _KEYS + ["warnings"])
        for s in sols:
            p = s.problem
            w.writerow([p.gamma, p.delta, p.free_space, p.wall_restitution]
                       + [f"{s.scalars[k]:.10g}" for k in _KEYS] + ["; ".join(s.warnings)])


def _save(fig, out: Path, name: str, sols, written):
    for ext in ("png", "pdf"):
        written.append(save_figure(fig, out / f"{name}.{ext}"))
    _table(out / f"{name}.csv", sols)
    written.append(out / f"{name}.csv")


def _params(p, wall=True) -> str:
    text = f"$\\gamma = {p.gamma:g}$, $\\delta = {p.delta:g}$, $\\Delta H = {p.free_space:g}$"
    return text + (f", $e_w = {p.wall_restitution:g}$" if wall else "")


def _v_and_u(sol, title):
    """V (left axis, red) and U (right axis, blue) across the channel; the legend goes below."""
    fig, ax = new_figure(width=COLUMN, height=_HEIGHT + 0.35)
    ax.plot(sol.y, sol.thermal_velocity, "C3", label="thermal velocity $V$")
    ax.set_xlabel(LABELS["Y"])
    ax.set_ylabel(LABELS["V"], color="C3")
    ax.tick_params(axis="y", colors="C3")
    ax2 = ax.twinx()
    ax2.plot(sol.y, sol.flow_velocity, "C0", label="flow velocity $U$")
    ax2.set_ylabel(LABELS["U"], color="C0")
    ax2.tick_params(axis="y", colors="C0")
    ax.set_ylim(bottom=0)
    ax2.set_ylim(bottom=0)
    ax.set_xlim(0, 1)
    ax.set_title(title)
    return fig, ax, ax2


def _legend_below(fig, ax, ax2, ncols=2):
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    fig.legend(h1 + h2, l1 + l2, loc="outside lower center", ncols=ncols)


def paper_figures(out="paper-figures"):
    """Write Figures 2-6 of the paper into ``out``.

    Parameters
    ----------
    out : path
        Output folder (created).

    Returns
    -------
    list of Path
        The PNG, PDF and CSV files written.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    with figure_style():
        _figure2(out, written)
        sols = _figures3to5(out, written)
        _figure6(out, written, sols[1])
    return written


def _figure2(out, written):
    """Figure 2: the central dimple in V at γ = 0.01."""
    (s2,) = [solve(**c) for c in PAPER_CASES["fig2"]]
    fig, ax, ax2 = _v_and_u(s2, "Fig. 2: " + _params(s2.problem))
    _legend_below(fig, ax, ax2)
    # the text sits in the empty middle, between the two rising flanks of V and below the plateau of U
    ax.annotate(f"central dimple:\n$V$ falls to {s2.center_thermal_velocity / s2.max_thermal_velocity:.0%}\n"
                "of its maximum", xy=(0.5, s2.center_thermal_velocity),
                xytext=(0.5, 0.42 * s2.max_thermal_velocity), ha="center", va="bottom",
                arrowprops=dict(arrowstyle="->", lw=0.7))
    _save(fig, out, "fig2_dimple", [s2], written)


def _figures3to5(out, written):
    """Figures 3-5: γ = 0.1, three wall restitutions: a plug in the centre."""
    sols = [solve(**c) for c in PAPER_CASES["fig3"]]
    p = sols[0].problem
    fig3, a3 = new_figure(width=COLUMN, height=_HEIGHT)
    fig4, a4 = new_figure(width=COLUMN, height=_HEIGHT)
    fig5, (a5, a5b) = new_figure(1, 2, width=PAGE, height=_HEIGHT)
    for s, ls in zip(sols, ("-", "--", ":")):
        lab = f"$e_w = {s.problem.wall_restitution:g}$"
        a3.plot(s.y, s.thermal_velocity, "C3", ls=ls, label=lab)
        a4.plot(s.y, s.flow_velocity, "C0", ls=ls, label=lab)
        # both panels in grain diameters: the gap s/d, and the density it gives
        a5.semilogy(s.y, s.gap_over_diameter, "C2", ls=ls, label=lab)
        a5b.plot(s.y, (1 + s.gap_over_diameter) ** -3, "C2", ls=ls, label=lab)
    plug = sols[1].plug_interval
    for ax in (a3, a4, a5, a5b):
        ax.axvspan(*plug, color="0.9", lw=0, zorder=0,
                   label=f"plug at $e_w = {sols[1].problem.wall_restitution:g}$ ($V < 0.01\\,V_\\mathrm{{max}}$)")
        ax.set_xlim(0, 1)
        ax.set_xlabel(LABELS["Y"])
    a3.set_ylabel(LABELS["V"])
    a3.set_ylim(bottom=0)
    a3.set_title("Fig. 3: thermal velocity, " + _params(p, wall=False))
    a4.set_ylabel(LABELS["U"])
    a4.set_ylim(bottom=0)
    a4.set_title("Fig. 4: flow velocity, " + _params(p, wall=False))
    a5.set_ylabel(LABELS["s/d"])
    a5.set_title("(a) gap between grains: it falls by decades in the plug")
    a5b.set_ylabel(LABELS["density"])
    a5b.set_title("(b) bulk density: it rises to $\\rho_\\mathrm{max}$ in the plug")
    fig5.suptitle("Fig. 5: density, " + _params(p, wall=False))
    # the legends go where the curves are not: above the cold plug (V), below the plug's plateau (U),
    # and under both panels of Fig. 5 (its gap curves fill the middle down to 1e-10)
    a3.legend(loc="upper center")
    a4.legend(loc="lower center")
    fig5.legend(*a5.get_legend_handles_labels(), loc="outside lower center", ncols=4)
    _save(fig3, out, "fig3_thermal_velocity", sols, written)
    _save(fig4, out, "fig4_flow_velocity", sols, written)
    _save(fig5, out, "fig5_density", sols, written)
    return sols


def _figure6(out, written, s4):
    """Figure 6: large grains, a rounded profile; Fig. 4's plug profile for comparison."""
    (s6,) = [solve(**c) for c in PAPER_CASES["fig6"]]
    fig, ax, ax2 = _v_and_u(s6, "Fig. 6: " + _params(s6.problem))
    ax2.plot(s4.y, s4.flow_velocity * s6.center_flow_velocity / s4.center_flow_velocity, "C0", ls=":",
             label=f"$U$ of Fig. 4 ($\\delta = {s4.problem.delta:g}$, $e_w = {s4.problem.wall_restitution:g}$),\n"
                   "scaled to the same centreline velocity $U_c$")
    _legend_below(fig, ax, ax2, ncols=1)
    _save(fig, out, "fig6_large_grains", [s6], written)
