"""Physical units: checked inputs, SI outputs that scale as they must, the solid-fraction relation."""

import math
import subprocess
import sys

import numpy as np
import pytest

import grainflow
from grainflow import InputError
from grainflow.units import PhysicalChannel, solve_si

GLASS = dict(grain_diameter="1 mm", channel_width="5 cm", grain_density="2500 kg/m^3", restitution=0.9,
             wall_restitution=0.7, solid_fraction=0.47)


def test_si_outputs_from_the_dimensionless_solution():
    s = solve_si(**GLASS)
    c = s.channel
    assert c.delta == pytest.approx(0.02, rel=1e-15) and c.gamma == pytest.approx(0.19, rel=1e-15)
    assert c.free_space_parameter == pytest.approx(1 - 0.47 / (math.pi / 6), rel=1e-15)
    ref = grainflow.solve(gamma=0.19, delta=0.02, free_space=1 - 0.47 / (math.pi / 6), wall_restitution=0.7)
    g, h, rho = 9.81, 0.05, math.pi / 6 * 2500
    assert s.wall_pressure.to("Pa").magnitude == pytest.approx(ref.pressure * rho * g * h, rel=1e-12)
    # half the weight of the grains, rho_s nu_bar g h / 2 with the given nu_bar = 0.47: 288.17 Pa (not nu_max rho_s)
    assert s.wall_shear_stress.to("Pa").magnitude == pytest.approx(0.5 * 0.47 * 2500 * g * h, rel=1e-12)
    assert s.wall_shear_stress.to("Pa").magnitude == pytest.approx(288.16875, rel=1e-12)
    np.testing.assert_allclose(s.flow_velocity.to("m/s").magnitude, ref.flow_velocity * math.sqrt(g * h), rtol=1e-12)
    np.testing.assert_allclose(s.granular_temperature.to("m^2/s^2").magnitude,
                               (ref.thermal_velocity * math.sqrt(g * h)) ** 2 / 3, rtol=1e-12)
    assert s.shear_band_thickness.to("m").magnitude == pytest.approx(ref.shear_band_thickness * h, rel=1e-12)
    # discharge = rho_s int nu u dy, by an independent trapezoid on a fine grid of the dimensionless solution
    fine = grainflow.solve(gamma=0.19, delta=0.02, free_space=ref.problem.free_space, wall_restitution=0.7,
                           n_points=20001)
    nu = math.pi / 6 * (1 + fine.gap_over_diameter) ** -3
    q = 2500 * np.trapezoid(nu * fine.flow_velocity, fine.y) * math.sqrt(g * h) * h
    assert s.discharge_per_depth.to("kg/s/m").magnitude == pytest.approx(q, rel=1e-7)


def test_units_are_converted_not_assumed():
    a = solve_si(**GLASS)
    b = solve_si(**dict(GLASS, grain_diameter="0.1 cm", channel_width="50 mm", grain_density="2.5 g/cm^3"))
    for k in ("wall_pressure", "discharge_per_depth", "mean_flow_velocity", "shear_band_thickness"):
        assert a.quantities[k].to_base_units().magnitude == pytest.approx(b.quantities[k].to_base_units().magnitude,
                                                                          rel=1e-13), k


def test_dimensional_scaling_with_gravity_and_size():
    a = solve_si(**GLASS)
    b = solve_si(**GLASS, gravity="3.71 m/s^2")  # Mars: same dimensionless problem
    r = 3.71 / 9.81
    assert b.wall_pressure.magnitude == pytest.approx(a.wall_pressure.magnitude * r, rel=1e-12)
    assert b.mean_flow_velocity.magnitude == pytest.approx(a.mean_flow_velocity.magnitude * math.sqrt(r), rel=1e-12)
    c = solve_si(**dict(GLASS, grain_diameter="2 mm", channel_width="10 cm"))  # twice as big, same delta
    assert c.wall_pressure.magnitude == pytest.approx(2 * a.wall_pressure.magnitude, rel=1e-12)
    assert c.discharge_per_depth.magnitude == pytest.approx(2 ** 1.5 * a.discharge_per_depth.magnitude, rel=1e-6)


def test_solid_fraction_relation_is_first_order_in_s_over_d():
    # the profile's own mean solid fraction differs from the target by O((s/d)^2): halving Delta H quarters it
    errs = []
    for nu in (0.48, 0.50):
        s = solve_si(**dict(GLASS, solid_fraction=nu))
        errs.append((s.mean_solid_fraction.magnitude - nu, s.max_gap_over_diameter.magnitude))
    (e1, g1), (e2, g2) = errs
    assert 0 < e2 < e1
    assert e1 / e2 == pytest.approx(((1 - 0.48 / (math.pi / 6)) / (1 - 0.50 / (math.pi / 6))) ** 2, rel=0.25)


@pytest.mark.parametrize("bad, name", [
    (dict(grain_diameter="1"), "grain_diameter"),
    (dict(grain_diameter="1 kg"), "grain_diameter"),
    (dict(grain_diameter="-1 mm"), "grain_diameter"),
    (dict(channel_width="five cm"), "channel_width"),
    (dict(grain_density="2500"), "grain_density"),
    (dict(grain_density="2500 kg/m^2"), "grain_density"),
    (dict(restitution="0.9 m"), "restitution"),
    (dict(restitution=1.2), "restitution"),
    (dict(grain_diameter="10 cm"), "grain_diameter"),
    (dict(solid_fraction=0.6), "solid_fraction"),
    (dict(free_space=0.1), "free_space/solid_fraction"),
    (dict(gravity="9.81 m/s"), "gravity"),
])
def test_bad_units(bad, name):
    with pytest.raises(InputError, match=name):
        PhysicalChannel(**dict(GLASS, **bad))


def test_cli_si():
    base = ["--si", "--grain-diameter", "1 mm", "--channel-width", "5 cm", "--grain-density", "2500 kg/m^3",
            "--restitution", "0.9", "--wall-restitution", "0.7", "--solid-fraction", "0.47"]
    run = lambda *a: subprocess.run([sys.executable, "-m", "grainflow.cli", "solve", *a], capture_output=True,  # noqa: E731
                                    text=True, timeout=120)
    p = run(*base, "--json")
    assert p.returncode == 0, p.stderr
    import json

    d = json.loads(p.stdout)
    assert d["units"]["wall_pressure"] == "Pa" and d["units"]["discharge_per_depth"] == "kg / m / s"
    assert d["wall_pressure"] == pytest.approx(solve_si(**GLASS).wall_pressure.magnitude, rel=1e-12)
    for args, flag in ((["--grain-diameter", "1"], "--grain-diameter"), (["--gamma", "0.1"], "--gamma")):
        bad = list(base)
        if args[0] in bad:
            bad[bad.index(args[0]) + 1] = args[1]
        else:
            bad += args
        p = run(*bad)
        assert p.returncode == 2 and flag in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_si_takes_unequal_walls_and_slip():
    # the wall at y = h and the slip go through to the dimensionless problem; the wall stresses carry the weight
    kw = dict(GLASS, wall_restitution_right=0.9, a_right=0.8, slip_length=1.5, slip_length_right=0.5)
    s = solve_si(**kw)
    p = s.channel.problem
    assert (p.restitution_right, p.a_right_wall, p.slip_length, p.slip_right) == (0.9, 0.8, 1.5, 0.5)
    ref = grainflow.solve(gamma=0.19, delta=0.02, free_space=1 - 0.47 / (math.pi / 6), wall_restitution=0.7,
                          wall_restitution_right=0.9, a_right=0.8, slip_length=1.5, slip_length_right=0.5)
    g, h, rho = 9.81, 0.05, math.pi / 6 * 2500
    tau0, tau1 = s.wall_shear_stress.to("Pa").magnitude, s.wall_shear_stress_right.to("Pa").magnitude
    weight = 0.47 * 2500 * g * h  # the grains' weight per unit wall area
    assert tau0 == pytest.approx(ref.zero_stress_position * weight, rel=1e-12)
    assert tau0 + tau1 == pytest.approx(weight, rel=1e-12)  # both walls together hold the column up
    assert s.wall_slip_velocity.to("m/s").magnitude == pytest.approx(ref.wall_slip_velocity * math.sqrt(g * h), rel=1e-12)
    assert s.wall_thermal_velocity_right.to("m/s").magnitude == pytest.approx(
        ref.wall_thermal_velocity_right * math.sqrt(g * h), rel=1e-12)
    with pytest.raises(InputError, match="wall_restitution_right"):
        PhysicalChannel(**dict(kw, wall_restitution_right=1.5))


def test_si_errors_name_the_physical_input():
    with pytest.raises(InputError, match="^channel_width must be between"):
        PhysicalChannel(**dict(GLASS, channel_width="1e308 m"))
    with pytest.raises(InputError, match="^restitution must be"):
        PhysicalChannel(**dict(GLASS, restitution=True))
    with pytest.raises(InputError, match="^grain_diameter must be"):
        PhysicalChannel(**dict(GLASS, grain_diameter="\uff11 mm"))


def test_cli_si_with_unequal_walls(tmp_path):
    args = ["solve", "--si", "--grain-diameter", "1 mm", "--channel-width", "5 cm", "--grain-density",
            "2500 kg/m^3", "--restitution", "0.9", "--wall-restitution", "0.7", "--solid-fraction", "0.47",
            "--wall-restitution-right", "0.9", "--slip-length", "1", "--json"]
    r = subprocess.run([sys.executable, "-m", "grainflow.cli", *args], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    import json

    d = json.loads(r.stdout)
    ref = solve_si(**GLASS, wall_restitution_right=0.9, slip_length=1.0)
    assert d["wall_shear_stress_right"] == pytest.approx(ref.wall_shear_stress_right.magnitude, rel=1e-13)
    assert d["dimensionless"]["wall_restitution_right"] == 0.9


def test_the_example_depends_on_the_maximum_packing():
    """ν_max sets ΔH = 1 − ν̄/ν_max: 0.64 instead of π/6 for the same beads makes them faster (the guide says so)."""
    cubic, random = solve_si(**GLASS), solve_si(**GLASS, max_packing=0.64)
    g, h = 9.81, 0.05
    ref = grainflow.solve(gamma=0.19, delta=0.02, free_space=1 - 0.47 / 0.64, wall_restitution=0.7)
    assert random.mean_flow_velocity.to("m/s").magnitude == pytest.approx(ref.mean_flow_velocity * math.sqrt(g * h),
                                                                         rel=1e-12)
    # the values an independent referee's check gave: 0.75 and 1.21 m/s, 47 and 87 kg/s per metre
    assert cubic.mean_flow_velocity.to("m/s").magnitude == pytest.approx(0.75, abs=0.005)
    assert random.mean_flow_velocity.to("m/s").magnitude == pytest.approx(1.21, abs=0.005)
    assert cubic.discharge_per_depth.to("kg/s/m").magnitude == pytest.approx(47, abs=0.5)
    assert random.discharge_per_depth.to("kg/s/m").magnitude == pytest.approx(87, abs=0.5)
    # the weight, and so the wall shear stress, is the grains' whatever nu_max is
    assert random.wall_shear_stress.to("Pa").magnitude == pytest.approx(cubic.wall_shear_stress.to("Pa").magnitude,
                                                                       rel=1e-12)
