"""The mean solid fraction of a kinetic-theory channel for a wanted discharge (grainflow.inverse).

Round trips through solve_kinetic, the non-monotone discharge (a target reached twice), targets
out of reach and bad input. A narrow channel (h = 20 d) at 32 Chebyshev intervals keeps it fast.
"""

import re

import pytest

from grainflow import InputError
from grainflow.closures import JohnsonJacksonWall, Material, closure
from grainflow.inverse import mean_solid_fraction_for
from grainflow.steady.kinetic import KineticProblem, solve_kinetic

PROBLEM = KineticProblem(closure("lun"), Material(2500.0, 1e-3, 0.9), 0.02, 0.4, JohnsonJacksonWall(0.5, 0.9))
N = 32


@pytest.fixture(scope="module")
def reference():
    import dataclasses

    return solve_kinetic(dataclasses.replace(PROBLEM, mean_solid_fraction=0.25), n_points=N)


def test_round_trip_discharge(reference):
    q = reference.discharge_si
    phi, sol = mean_solid_fraction_for(PROBLEM, q, n_points=N, bracket=(0.05, 0.45))
    assert abs(phi - 0.25) < 1e-8
    assert sol.problem.mean_solid_fraction == phi and sol.discharge_si == pytest.approx(q, rel=1e-10)


def test_round_trip_mean_flow_velocity(reference):
    u = reference.mean_flow_velocity
    phi, sol = mean_solid_fraction_for(PROBLEM, mean_flow_velocity=u, n_points=N, bracket=(0.05, 0.3))
    assert abs(phi - 0.25) < 1e-8 and sol.mean_flow_velocity == pytest.approx(u, rel=1e-10)


def test_a_target_reached_twice_is_refused_with_both_roots(reference):
    # the discharge peaks near phi = 0.5 (Carnahan-Starling packs at 1): 0.25 and a dense root carry it
    with pytest.raises(InputError, match=r"^bracket must be .* reached 2 times, near mean_solid_fraction ≈ 0\.25, 0\.7"):
        mean_solid_fraction_for(PROBLEM, reference.discharge_si, n_points=N)
    phi, _ = mean_solid_fraction_for(PROBLEM, reference.discharge_si, n_points=N, bracket=(0.5, 0.95))  # the dense one
    assert 0.7 < phi < 0.8


def test_out_of_range_target_states_the_reachable_range():
    with pytest.raises(InputError) as err:
        mean_solid_fraction_for(PROBLEM, 100.0, n_points=N)
    msg = str(err.value)
    m = re.match(r"discharge_si must be in the reachable range \[([0-9.e+-]+), ([0-9.e+-]+)\] kg s\^-1 m\^-1 "
                 r"\(largest at mean_solid_fraction = ([0-9.]+)\) for this problem \(mean_solid_fraction from 0\.01 "
                 r"to 0\.97, 33 scan points\); got 100\.0", msg)
    assert m, msg
    lo, hi, at = (float(x) for x in m.groups())
    import dataclasses

    peak = solve_kinetic(dataclasses.replace(PROBLEM, mean_solid_fraction=at), n_points=N)
    assert lo < 1.0 and 40.0 < hi < 100.0 and peak.discharge_si == pytest.approx(hi, rel=1e-5)  # 6 digits
    # just above the peak: still out of reach (the peak is located between the scan points)
    with pytest.raises(InputError, match="reachable range"):
        mean_solid_fraction_for(PROBLEM, peak.discharge_si * (1 + 1e-7), n_points=N)
    with pytest.raises(InputError, match=r"^mean_flow_velocity must be in the reachable range \["):
        mean_solid_fraction_for(PROBLEM, mean_flow_velocity=50.0, n_points=N, bracket=(0.05, 0.3))


@pytest.mark.parametrize("kwargs, match", [
    (dict(), r"^discharge_si must be given, or left out when mean_flow_velocity is given"),
    (dict(discharge_si=1.0, mean_flow_velocity=1.0), r"^discharge_si must be .*exactly one target"),
    (dict(discharge_si=-1.0), r"^discharge_si must be a real number in \(0, inf\)"),
    (dict(mean_flow_velocity=float("nan")), r"^mean_flow_velocity must be a real number"),
    (dict(discharge_si=1.0, bracket=(0.3, 0.2)), r"^bracket must be a real number in \(0\.3, 1\)"),
    (dict(discharge_si=1.0, bracket=(0.0, 0.5)), r"^bracket must be a real number in \(0, 1\)"),
    (dict(discharge_si=1.0, bracket=0.5), r"^bracket must be two mean solid fractions"),
    (dict(discharge_si=1.0, scan_points=2), r"^scan_points must be an integer in \[3, 1000\]"),
])
def test_bad_input_names_the_parameter(kwargs, match):
    with pytest.raises(InputError, match=match):
        mean_solid_fraction_for(PROBLEM, n_points=N, **kwargs)
    with pytest.raises(InputError, match="^problem must be"):
        mean_solid_fraction_for("lun", 1.0)
