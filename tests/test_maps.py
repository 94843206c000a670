"""Regime maps and the shear-band scaling: criterion, figures, and the scaling law itself."""

import subprocess
import sys

import numpy as np
import pytest

import grainflow
from grainflow.maps import BLUNT, classify


def test_classify_criterion():
    # plug wins; otherwise bluntness mean/centre >= 3/4 is blunt
    assert list(classify([0.6, 0.8, 0.8, 0.6], [1.0, 1.0, 1.0, 1.0], [0, 0, 0.1, 0.2])) == [0, 1, 2, 2]
    assert classify(BLUNT, 1.0, 0) == 1


def test_paper_cases_fall_in_the_paper_regimes():
    # Fig. 2 "rounded" (just), Figs 3-5 plug, a near-elastic channel clearly rounded
    def regime(**kw):
        s = grainflow.solve(**kw, n_points=3)
        return int(classify(s.mean_flow_velocity, s.center_flow_velocity, s.plug_fraction))

    assert regime(gamma=0.01, delta=0.01, free_space=0.1, wall_restitution=0.66) == 0
    assert regime(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.69) == 2
    assert regime(gamma=1e-4, delta=0.01, free_space=0.1, wall_restitution=0.66) == 0
    assert regime(gamma=0.3, delta=0.05, free_space=0.1, wall_restitution=0.62) == 1


def test_band_thickness_follows_the_airy_length_not_the_damping_length():
    # thin bands: thickness / (r delta^2 / 4 gamma)^(1/3) tends to a constant as delta -> 0,
    # while thickness / (delta sqrt(r/gamma)) keeps growing like delta^(-1/3)
    g, r = 0.1, 1.3
    thick = {}
    for d in (1e-6, 1e-5):
        s = grainflow.solve(gamma=g, delta=d, free_space=0.1, wall_restitution=0.66, r=r, n_points=3)
        thick[d] = s.shear_band_thickness
    airy = {d: thick[d] / (r * d**2 / (4 * g)) ** (1 / 3) for d in thick}
    damp = {d: thick[d] / (d * np.sqrt(r / g)) for d in thick}
    assert abs(airy[1e-6] / airy[1e-5] - 1) < 0.02  # the corrections fall like delta^(1/3) (wall) and delta^(2/3) (curvature): tests/test_airy_law.py
    assert damp[1e-6] / damp[1e-5] == pytest.approx(10 ** (1 / 3), rel=0.03)


def test_map_command_writes_figures(tmp_path):
    out = tmp_path / "maps"
    p = subprocess.run([sys.executable, "-m", "grainflow.cli", "map", "--out", str(out), "--gamma", "1e-3:1:6:log",
                        "--delta", "1e-3:0.1:5:log", "--scaling-delta", "1e-4,1e-2", "--no-progress"],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    for name in ("regime_map", "band_scaling"):
        for ext in ("png", "pdf", "nc"):
            assert (out / f"{name}.{ext}").stat().st_size > 1000
    with grainflow.sweep.open_sweep(out / "regime_map.nc") as ds:
        assert ds["pressure"].shape == (6, 5)
