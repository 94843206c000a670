"""Every kinetic-theory closure beside a DEM run: the mapping of the DEM's grains and the rows."""

import math

import numpy as np
import pytest

from grainflow.closures import available
from grainflow.dem.channel import DemChannel, DemNumerics
from grainflow.dem.kinetic import DISK_CLOSURES, ROW_COLUMNS, grain_density, kinetic_problem, kinetic_row, kinetic_rows
from grainflow.dem.run import DemResult
from grainflow.errors import InputError
from grainflow.steady.kinetic import solve_kinetic


@pytest.mark.parametrize("dimension", [2, 3])
def test_the_kinetic_problem_holds_the_dem_grains(dimension):
    ch = DemChannel(width=16.0, restitution=0.9, wall_restitution=0.8, wall_restitution_right=0.6,
                    solid_fraction=0.35, dimension=dimension)
    p = kinetic_problem(ch, "garzo-dufty")
    # the bulk density is the DEM's grains per volume times their unit mass
    assert p.bulk_density == pytest.approx(ch.solid_fraction / ch.grain_volume, rel=1e-12)
    assert grain_density(dimension) * ch.grain_volume == pytest.approx(1.0, rel=1e-12)
    assert p.closure.dimension == dimension and p.material.restitution == 0.9
    assert p.channel_width == 16.0 and p.gravity == 1.0 and p.material.diameter == 1.0
    assert (p.walls[0].wall_restitution, p.walls[1].wall_restitution) == (0.8, 0.6)


def test_a_theory_of_spheres_does_not_apply_to_disks():
    ch = DemChannel(width=16.0, restitution=0.9, wall_restitution=0.9, solid_fraction=0.35, dimension=2)
    with pytest.raises(InputError, match="closure.*theory of spheres"):
        kinetic_problem(ch, "lun")


def test_a_row_is_the_solution_with_the_dem_definitions():
    ch = DemChannel(width=12.0, restitution=0.9, wall_restitution=0.9, solid_fraction=0.3, dimension=3)
    p = kinetic_problem(ch, "lun")
    row, sol = kinetic_row(p), solve_kinetic(p)
    assert row["wall_pressure"] == sol.pressure
    assert row["slip_velocity"] == pytest.approx(sol.wall_slip_velocity, rel=1e-10)
    assert row["centre_velocity"] == pytest.approx(sol.scalars["center_flow_velocity"], rel=1e-6)
    assert row["mass_mean_velocity"] > row["width_mean_velocity"]  # the grains crowd where u is large
    assert row["shear_band_thickness_grains"] == pytest.approx(sol.shear_band_thickness * 12.0, abs=12.0 / 800)


def _fake_result(ch):
    """A steady DemResult with flat made-up profiles (the rows only read its scalars and profiles)."""
    y = np.linspace(0.0, 1.0, 11)
    profiles = {"Y": y, "thermal_velocity": 1.0 + 0 * y, "solid_fraction": 0.3 + 0 * y, "flow_velocity": y}
    scalars = {"shear_band_thickness_grains": 5.0, "plug_fraction": 0.0, "slip_velocity": 0.4, "centre_velocity": 3.0,
               "mean_velocity_h": 2.5, "wall_pressure": 1.3}
    return DemResult(channel=ch, numerics=DemNumerics(), outcome="steady", steady_time=100.0, series={},
                     profiles=profiles, scalars=scalars)


def test_every_closure_gets_a_row_or_says_why_not():
    ch = DemChannel(width=12.0, restitution=0.9, wall_restitution=0.9, solid_fraction=0.3, dimension=2)
    rows = kinetic_rows(_fake_result(ch))
    assert set(rows) == {"DEM", *available()}
    for name in available():
        if name in DISK_CLOSURES:
            assert set(rows[name]) == set(ROW_COLUMNS) and all(math.isfinite(v) for v in rows[name].values())
        else:
            assert rows[name].startswith("does not apply")
    # the DEM's two averages, named: its width mean from the profile (U = Y: 1/2), its grain-weighted scalar
    assert rows["DEM"]["width_mean_velocity"] == pytest.approx(0.5) and rows["DEM"]["mass_mean_velocity"] == 2.5


def test_the_haff_table_compares_each_average_with_its_own():
    # the DEM's mean velocity is grain-weighted; the model's scalar is a width mean: each table
    # names both and compares like with like
    from grainflow import ChannelProblem
    from grainflow.density import DensityLaw
    from grainflow.dem.analysis import width_mean
    from grainflow.dem.compare import TABLE_COLUMNS, _row
    from grainflow.solution import solve_steady

    assert "mean_velocity" not in TABLE_COLUMNS
    problem = ChannelProblem(gamma=0.1, delta=0.02, free_space=0.1, wall_restitution=0.9)
    row = _row(problem, 2)
    sol = solve_steady(problem)
    assert row["width_mean_velocity"] == pytest.approx(sol.scalars["mean_flow_velocity"], rel=1e-12)
    y = np.linspace(0.0, 1.0, 20001)
    e = sol.evaluate(y)
    nu = DensityLaw(2).solid_fraction(e["gap"] / problem.delta)
    mass = np.trapezoid(nu * e["flow_velocity"], y) / np.trapezoid(nu, y)
    assert row["mass_mean_velocity"] == pytest.approx(mass, rel=1e-5)
    assert row["mass_mean_velocity"] > row["width_mean_velocity"]  # the grains crowd in the fast core
    # the DEM's width mean: bins tile the width, so their mean is the midpoint rule (U = Y²: 1/3 − 1/(12 N²))
    n = 40
    centres = (np.arange(n) + 0.5) / n
    assert width_mean(np.r_[-0.5 / n, centres, 1 + 0.5 / n], np.r_[9.0, centres**2, 9.0]) == pytest.approx(
        1 / 3 - 1 / (12 * n**2), rel=1e-12)
