"""Property-based tests of the kinetic-theory entry points: random and adversarial values.

``grainflow solve --closure`` flags, the kinetic fit's names and observables, the DEM mapping
and the inverse problem's targets: whatever is thrown at them, the answer is a finite result
or an InputError/SolverError with a one-line message (CLI: exit status 2 or 1 and one line on
stderr), never a traceback or a non-finite number.
"""

import contextlib
import io
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from grainflow import InputError, SolverError
from grainflow.cli import main
from grainflow.closures import JohnsonJacksonWall, Material, closure
from grainflow.dem.channel import DemChannel
from grainflow.dem.kinetic import kinetic_problem
from grainflow.fitting import ProfileData
from grainflow.inverse import mean_solid_fraction_for
from grainflow.kinetic_fit import fit_kinetic
from grainflow.steady.kinetic import KineticProblem

SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None)
ODD = st.one_of(st.sampled_from(["0.3", "nan", "inf", "-1", "", "1e309", "0", "1", "0.99999", "abc", "1,2",
                                 "0:1:3", "-0", "1e-300", " 0.5 "]), st.text(max_size=6))
FLAGS = ["--solid-fraction", "--restitution", "--specularity", "--wall-restitution", "--specularity-right",
         "--max-packing", "--alpha", "--friction-angle", "--intervals"]
BASE = ["solve", "--closure", "lun", "--si", "--grain-diameter", "1 mm", "--channel-width", "1 cm",
        "--grain-density", "2500 kg/m^3", "--restitution", "0.9", "--wall-restitution", "0.9",
        "--solid-fraction", "0.3"]


def _cli(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse's own errors
            code = exc.code
    return code, out.getvalue(), err.getvalue()


@settings(max_examples=40, **SETTINGS)
@given(flag=st.sampled_from(FLAGS), value=ODD)
def test_kinetic_solve_flags_answer_or_refuse_in_one_line(flag, value):
    argv = [*BASE, flag, value] if flag not in ("--intervals",) else [*BASE, flag, value]
    if flag in ("--friction-angle",):
        argv += ["--frictional", "johnson-jackson"]
    code, out, err = _cli(argv)
    assert "Traceback" not in err and "internal error" not in err, err
    if code == 0:
        assert "nan" not in out.lower().split("residual")[0] and "WARNING" not in out.split("\n")[0]
    else:
        assert code in (1, 2) and len(err.strip().splitlines()) == 1, (code, err)


PROBLEM = KineticProblem(closure("lun"), Material(2500.0, 1e-3, 0.9), 0.01, 0.3, JohnsonJacksonWall(0.5, 0.9))
DATA = ProfileData(y=np.linspace(0.05, 0.95, 9), values={"flow_velocity": np.linspace(1, 2, 9)}, errors={})
ANY = st.one_of(st.text(max_size=12), st.sampled_from(["walls.specularity", "walls.", ".", "closure", "material",
                                                      "wall_right.specularity", "closure.radial.phi_max"]),
                st.integers(), st.none(), st.floats(allow_nan=True))


@settings(max_examples=30, **SETTINGS)
@given(names=st.one_of(ANY, st.lists(ANY, max_size=3)), observables=st.one_of(st.none(), st.lists(ANY, max_size=2)))
def test_kinetic_fit_refuses_bad_names_and_observables_by_name(names, observables):
    try:
        fit = fit_kinetic(PROBLEM, DATA, names, observables=observables, n_points=24, max_evaluations=3)
    except InputError as exc:
        assert "\n" not in str(exc) and exc.parameter
        return
    except SolverError as exc:
        assert "\n" not in str(exc)
        return
    assert all(math.isfinite(v) for v in fit.values.values())


@settings(max_examples=25, **SETTINGS)
@given(width=st.floats(3.0, 60.0), restitution=st.floats(0.05, 1.0), wall=st.floats(0.05, 1.0),
       phi=st.floats(0.02, 0.78), dimension=st.sampled_from([2, 3]),
       name=st.sampled_from(["lun", "garzo-dufty", "haff", "gidaspow", "nope"]), spec=st.floats(-1.0, 2.0))
def test_the_dem_mapping_gives_a_valid_problem_or_names_the_parameter(width, restitution, wall, phi, dimension, name,
                                                                     spec):
    try:
        ch = DemChannel(width=width, restitution=restitution, wall_restitution=wall, solid_fraction=phi,
                        dimension=dimension)
        p = kinetic_problem(ch, name, specularity=spec)
    except InputError as exc:
        assert "\n" not in str(exc) and exc.parameter
        return
    assert p.mean_solid_fraction == ch.solid_fraction and p.channel_width == ch.width
    assert 0.0 <= p.walls[0].specularity <= 1.0


@settings(max_examples=20, **SETTINGS)
@given(target=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -1.0, 1e-300, 1e300]),
                        st.text(max_size=4), st.none()))
def test_the_inverse_problem_refuses_a_bad_target_by_name(target):
    try:
        phi, sol = mean_solid_fraction_for(PROBLEM, mean_flow_velocity=target, n_points=24, scan_points=5)
    except InputError as exc:
        assert "\n" not in str(exc) and exc.parameter
        return
    except SolverError as exc:
        assert "\n" not in str(exc)
        return
    assert 0 < phi < PROBLEM.closure.phi_max and sol.mean_flow_velocity == sol.mean_flow_velocity


@settings(max_examples=12, **SETTINGS)
@given(phibar=st.floats(0.35, 0.6), width=st.floats(10.0, 40.0), form=st.sampled_from(["openfoam", "coulomb", "schaeffer"]),
       phi_min=st.floats(0.4, 0.55), right=st.booleans())
def test_frictional_solutions_hold_their_balances_on_every_mesh(phibar, width, form, phi_min, right):
    # the mesh of pieces between the kinks, on random dense channels (equal or unequal walls):
    # an answer balances the weight and the normal stress and sits its breakpoints on the kinks,
    # or the solver refuses in one line
    from grainflow.closures import JohnsonJacksonFriction, LunSavage, SchaefferFriction
    from grainflow.steady.kinetic import solve_kinetic

    grains = Material(density=2500.0, diameter=1e-3, restitution=0.9)
    frictional = (SchaefferFriction(phi_min=phi_min) if form == "schaeffer"
                  else JohnsonJacksonFriction(phi_min=phi_min, viscosity_form=form))
    wall_right = JohnsonJacksonWall(specularity=0.2, wall_restitution=0.8) if right else None
    p = KineticProblem(closure("lun", radial=LunSavage(0.63), frictional=frictional), grains, width * 1e-3, phibar,
                       JohnsonJacksonWall(0.5, 0.9), wall_right)
    try:
        s = solve_kinetic(p)
    except SolverError as exc:
        assert "\n" not in str(exc)
        return
    assert abs(s.weight - 1.0) < 1e-10 and s.budget_error < 1e-6
    b = np.asarray(s.breakpoints)
    assert b[0] == 0.0 and b[-1] == 1.0 and np.all(np.diff(b) > 0)
    assert len(s.piece_maps) == len(b) - 1 and set(s.piece_maps) <= {None, "left", "right"}
    total = p.closure.pressure(s.solid_fraction, s.granular_temperature * p.gravity * p.channel_width, grains) \
        + p.closure.frictional_pressure(s.solid_fraction)
    assert np.max(np.abs(total / (p.bulk_density * p.gravity * p.channel_width) / s.pressure - 1.0)) < 1e-8
    # every onset of the frictional pressure the profile crosses is a breakpoint (Johnson–Jackson;
    # under Schaeffer's 1e24 Pa stress φ hugs φ_min across the plug and the solver may keep the
    # better of two meshes instead, which the balances above still check)
    if form == "schaeffer":
        return
    fine = np.linspace(0.0, 1.0, 4001)
    phi = s.evaluate(fine, "solid_fraction") - phi_min
    for k in np.flatnonzero(np.sign(phi[:-1]) * np.sign(phi[1:]) < 0):
        assert np.min(np.abs(b - 0.5 * (fine[k] + fine[k + 1]))) < 3e-4
