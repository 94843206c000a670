"""Figures: the paper's Figures 2-6 reproduced from the steady solver.

Each figure is written as PNG and PDF, with a CSV table of its key numbers.
Parameters are those of the paper's captions (t = q = r = a = 1).
"""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .solution import solve  # noqa: E402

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
        fig.savefig(out / f"{name}.{ext}", dpi=150)
        written.append(out / f"{name}.{ext}")
    plt.close(fig)
    _table(out / f"{name}.csv", sols)
    written.append(out / f"{name}.csv")


def _v_and_u(sol, title):
    fig, ax = plt.subplots(figsize=(6.4, 4.4), constrained_layout=True)
    ax.plot(sol.y, sol.thermal_velocity, "C3", label="thermal velocity $V$")
    ax.set_xlabel("$Y = y/h$")
    ax.set_ylabel("$V = \\bar v/\\sqrt{gh}$", color="C3")
    ax2 = ax.twinx()
    ax2.plot(sol.y, sol.flow_velocity, "C0", label="flow velocity $U$")
    ax2.set_ylabel("$U = u/\\sqrt{gh}$", color="C0")
    ax.set_ylim(bottom=0)
    ax2.set_ylim(bottom=0)
    ax.set_xlim(0, 1)
    ax.set_title(title, fontsize=10)
    return fig, ax, ax2


def _legend_below(fig, ax, ax2):
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    fig.legend(h1 + h2, l1 + l2, loc="outside lower center", ncols=3, fontsize=9)


def paper_figures(out="paper-figures"):
    """Write Figures 2-6 of the paper into ``out``; return the written paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []

    # Figure 2: central dimple in V at gamma = 0.01
    (s2,) = [solve(**c) for c in PAPER_CASES["fig2"]]
    fig, ax, ax2 = _v_and_u(s2, "Fig. 2: $\\gamma=0.01$, $\\delta=0.01$, $\\Delta H=0.1$, $e_w=0.66$")
    _legend_below(fig, ax, ax2)
    ax.annotate(f"central dimple: $V$ falls to {s2.center_thermal_velocity / s2.max_thermal_velocity:.0%}\nof its maximum",
                xy=(0.5, s2.center_thermal_velocity), xytext=(0.5, 0.45 * s2.max_thermal_velocity),
                ha="center", fontsize=9, arrowprops=dict(arrowstyle="->"))
    _save(fig, out, "fig2_dimple", [s2], written)

    # Figures 3-5: gamma = 0.1, three wall restitutions: plug
    sols = [solve(**c) for c in PAPER_CASES["fig3"]]
    fig3, a3 = plt.subplots(figsize=(6.4, 4.4), constrained_layout=True)
    fig4, a4 = plt.subplots(figsize=(6.4, 4.4), constrained_layout=True)
    fig5, (a5, a5b) = plt.subplots(1, 2, figsize=(9.6, 4.2), constrained_layout=True)
    for s, style in zip(sols, ("-", "--", ":")):
        lab = f"$e_w = {s.problem.wall_restitution:g}$"
        a3.plot(s.y, s.thermal_velocity, "C3", ls=style, label=lab)
        a4.plot(s.y, s.flow_velocity, "C0", ls=style, label=lab)
        a5.semilogy(s.y, s.gap, "C2", ls=style, label=lab)
        a5b.plot(s.y, (1 + s.gap_over_diameter) ** -3, "C2", ls=style, label=lab)
    plug = sols[1].plug_interval
    for ax in (a3, a4, a5b):
        ax.axvspan(*plug, color="0.9", zorder=0, label=f"plug ($e_w$=0.69): $V<1\\%$ of max")
        ax.set_xlim(0, 1)
        ax.set_xlabel("$Y = y/h$")
    a5.set_xlim(0, 1)
    a5.set_xlabel("$Y = y/h$")
    a3.set_ylabel("$V = \\bar v/\\sqrt{gh}$")
    a3.set_title("Fig. 3: thermal velocity, $\\gamma=0.1$, $\\delta=0.01$, $\\Delta H=0.1$", fontsize=10)
    a4.set_ylabel("$U = u/\\sqrt{gh}$")
    a4.set_title("Fig. 4: flow velocity (plug flow in the centre)", fontsize=10)
    a5.set_ylabel("density parameter $S = s/h$ (log scale)")
    a5.set_title("Fig. 5: gap between grains", fontsize=10)
    a5b.set_ylabel("bulk density $\\rho/\\rho_{max} = (1 + s/d)^{-3}$")
    a5b.set_title("density rises towards the centre", fontsize=10)
    for ax in (a3, a4, a5, a5b):
        ax.legend(fontsize=8)
    _save(fig3, out, "fig3_thermal_velocity", sols, written)
    _save(fig4, out, "fig4_flow_velocity", sols, written)
    _save(fig5, out, "fig5_density", sols, written)

    # Figure 6: large grains, rounded profile
    (s6,) = [solve(**c) for c in PAPER_CASES["fig6"]]
    fig, ax, ax2 = _v_and_u(s6, "Fig. 6: large grains $\\delta=0.05$, $\\gamma=0.1$, $\\Delta H=0.1$, $e_w=0.62$")
    ax2.plot(sols[1].y, sols[1].flow_velocity * s6.center_flow_velocity / sols[1].center_flow_velocity, "C0",
             ls=":", lw=1, label="$U$ of Fig. 4 ($\\delta=0.01$), rescaled")
    _legend_below(fig, ax, ax2)
    _save(fig, out, "fig6_large_grains", [s6], written)
    return written
