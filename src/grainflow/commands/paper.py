"""``grainflow paper``: the paper's figures."""

from __future__ import annotations

from .common import Command, out_folder


def _add_paper(f):
    """Add the flags of ``grainflow paper``."""
    f.add_argument("--out", default="paper-figures", help="output folder (default: paper-figures)")


def _cmd_paper(args) -> int:
    """Write the paper's figures and tables and print their paths."""
    from ..plots import paper_figures

    for path in paper_figures(out_folder(args.out)):
        print(path)
    return 0


PAPER = Command("paper", "reproduce the paper's Figures 2-6 (PNG, PDF and CSV tables)", _add_paper, _cmd_paper,
                flags={"out": "--out"})
