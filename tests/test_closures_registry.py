"""Every registered closure works as documented and refuses bad input with an InputError
naming the parameter and its range; frictional models for a Newton solver (OpenFOAM v1912
and MFIX 21.3.2 forms written out here); published limits."""

import math

import numpy as np
import pytest

from grainflow.closures import (
    CarnahanStarling, Henderson, JenkinsExtendedDissipation, JohnsonJacksonFriction, LunDissipation, LunSavage,
    MaAhmadi, Material, NoFriction, SchaefferFriction, SinclairJackson, Torquato, available, closure,
)
from grainflow.errors import InputError

RHO, D = 2500.0, 1.0e-3
M = Material(RHO, D, 0.85)
NAMES = ["lun", "gidaspow", "syamlal", "hrenya-sinclair", "garzo-dufty", "extended", "haff"]
ROLES = ["pressure", "viscosity", "conductivity", "dufour", "dissipation"]


def builds():
    for name in NAMES:
        yield name, closure(name)
    yield "garzo-dufty-2d", closure("garzo-dufty", dimension=2)
    yield "haff-2d", closure("haff", dimension=2)


@pytest.mark.parametrize("label,c", list(builds()), ids=lambda x: x if isinstance(x, str) else "")
def test_every_closure_evaluates_every_role(label, c):
    assert set(NAMES) == set(available())
    for phi in (0.05, 0.25, 0.45):
        for role in ROLES:
            for suffix in ("", "_dphi", "_dtheta"):
                v = getattr(c, role + suffix)(phi, 0.01, M)
                assert np.isfinite(v)
            if role != "dufour" or label.startswith("garzo"):
                assert getattr(c, role)(phi, 0.01, M) > 0
        arr = c.viscosity(np.array([phi, phi]), np.array([0.01, 0.02]), M)
        assert arr.shape == (2,) and arr[0] == pytest.approx(c.viscosity(phi, 0.01, M))
    assert c.frictional_pressure(0.3) == 0.0 and c.g0(0.0) == pytest.approx(1.0 if "haff" not in label else 0.0)


@pytest.mark.parametrize("label,c", list(builds()), ids=lambda x: x if isinstance(x, str) else "")
def test_every_closure_refuses_bad_states(label, c):
    top = c.phi_max
    for bad in (-0.01, top, top + 0.1, float("nan"), True, "0.3x", [0.1, top]):
        with pytest.raises(InputError, match="solid_fraction") as err:
            c.pressure(bad, 0.01, M)
        assert "\n" not in str(err.value)
    with pytest.raises(InputError, match=r"solid_fraction must be a real number in \[0, "):
        c.viscosity(top, 0.01, M)
    for bad in (-1e-4, float("inf"), float("nan"), False):
        with pytest.raises(InputError, match=r"granular_temperature must be .*\[0, inf\)"):
            c.conductivity(0.2, bad, M)
    with pytest.raises(InputError, match="material"):
        c.dissipation(0.2, 0.01, (RHO, D, 0.9))


@pytest.mark.parametrize("name,options,parameter,allowed", [
    ("lun", {"alpha": 11.0}, "alpha", "[0, 10]"),
    ("extended", {"alpha": -0.5}, "alpha", "[0, 10]"),
    ("hrenya-sinclair", {"length": 0.0}, "length", "(0, inf)"),
    ("haff", {"t": -1.0}, "t", "(0, inf)"),
    ("haff", {"b": 0.0}, "b", "(0, inf)"),
    ("haff", {"cell_packing": 1.0}, "cell_packing", "(0, 1)"),
    ("garzo-dufty", {"dimension": 4}, "dimension", "2 (disks) or 3 (spheres)"),
    ("gidaspow", {"dimension": 2}, "dimension", "3 for the gidaspow closure"),
    ("garzo-dufty", {"dufour_form": "x"}, "dufour_form", "one of mfix, log-derivative"),
    ("lun", {"radial": Henderson()}, "radial", "a sphere g0"),
    ("garzo-dufty", {"dimension": 2, "radial": CarnahanStarling()}, "radial", "a disk g0"),
    ("syamlal", {"frictional": "schaeffer"}, "frictional", "a frictional model"),
    ("lun", {"length": 1.0}, "options", "keywords accepted by the lun closure"),
])
def test_options_are_checked_and_the_message_names_the_range(name, options, parameter, allowed):
    with pytest.raises(InputError) as err:
        closure(name, **options)
    assert err.value.parameter == parameter
    assert allowed in str(err.value)


@pytest.mark.parametrize("make,parameter,allowed", [
    (lambda: LunSavage(phi_max=0.0), "phi_max", "(0, 1]"),
    (lambda: SinclairJackson(phi_max=1.5), "phi_max", "(0, 1]"),
    (lambda: MaAhmadi(constants="fit"), "constants", "one of mfix, paper"),
    (lambda: Torquato(phi_max=0.6, phi_freeze=0.6), "phi_freeze", "(0, 0.6)"),
    (lambda: JohnsonJacksonFriction(phi_min=0.6, phi_max=0.58), "phi_max", "(0.6, 1]"),
    (lambda: JohnsonJacksonFriction(viscosity_form="mfix"), "viscosity_form", "one of openfoam, coulomb"),
    (lambda: JohnsonJacksonFriction(delta_min=0.0), "delta_min", "(0, 1]"),
    (lambda: SchaefferFriction(friction_angle_degrees=90.0), "friction_angle_degrees", "[0, 90)"),
    (lambda: Material(RHO, 0.0, 0.9), "diameter", "(0, inf)"),
])
def test_sub_models_refuse_bad_parameters(make, parameter, allowed):
    with pytest.raises(InputError) as err:
        make()
    assert err.value.parameter == parameter and allowed in str(err.value)


def test_phi_max_is_settable_and_used_by_the_bundle():
    for radial in (LunSavage(0.6), SinclairJackson(0.6), MaAhmadi(0.6), Torquato(0.6), CarnahanStarling(0.6)):
        c = closure("lun", radial=radial)
        assert c.phi_max == 0.6 and np.isfinite(c.pressure(0.59, 0.01, M))
        with pytest.raises(InputError, match=r"\[0, 0.6\)"):
            c.pressure(0.6, 0.01, M)


# ---------------------------------------------------------------- limits

def test_extended_theory_is_lun_while_the_correlation_length_is_d():
    """SedFoam's L = d max(1, ½[30(1 − e)φ²g0/(1 + π/12)]^(1/3)): L = d at small φ, so Γ is Lun's."""
    g, th = CarnahanStarling(), 0.01
    for phi in (0.05, 0.2):
        x = 0.5 * (30 / (1 + math.pi / 12) * (1 - 0.85) * phi**2 * g.g0(phi)) ** (1 / 3)
        assert x < 1
        assert JenkinsExtendedDissipation().value(phi, th, M, g) == pytest.approx(LunDissipation().value(phi, th, M, g), rel=1e-14)
    phi = 0.55
    L = D * 0.5 * (30 / (1 + math.pi / 12) * (1 - 0.85) * phi**2 * g.g0(phi)) ** (1 / 3)
    assert L > D
    assert JenkinsExtendedDissipation().correlation_length(phi, M, g) == pytest.approx(L, rel=1e-14)
    assert JenkinsExtendedDissipation().value(phi, th, M, g) == pytest.approx(LunDissipation().value(phi, th, M, g) * D / L, rel=1e-12)


@pytest.mark.parametrize("name", ["lun", "extended"])
def test_lun_dilute_values_are_chapman_enskog(name):
    """φ → 0, e = 1: μ → (5/16)√(mT/π)/σ², κ → (75/64)√(T/(πm))/σ² × m (the Chapman–Enskog hard spheres), α = 1."""
    th, mass = 0.01, RHO * math.pi * D**3 / 6
    m = Material(RHO, D, 1.0)
    c = closure(name, alpha=1.0)
    mu0 = 5 / 16 * math.sqrt(mass * mass * th / math.pi) / D**2
    k0 = 75 / 64 * math.sqrt(th / math.pi) * mass / D**2
    assert c.viscosity(1e-12, th, m) == pytest.approx(mu0, rel=1e-9)
    assert c.conductivity(1e-12, th, m) == pytest.approx(k0, rel=1e-9)
    assert c.pressure(1e-12, th, m) == pytest.approx(RHO * 1e-12 * th, rel=1e-9)


# ---------------------------------------------------------------- frictional models for Newton

@pytest.mark.parametrize("phi", [0.52, 0.58, 0.6])
def test_johnson_jackson_friction_is_openfoam(phi):
    fr, n, p, pmin, pmax, dmin = 0.05, 2.0, 5.0, 0.5, 0.62, 0.05
    jj = JohnsonJacksonFriction(froude=fr, n=n, p=p, phi_min=pmin, phi_max=pmax, delta_min=dmin)
    pf = fr * max(phi - pmin, 0) ** n / max(pmax - phi, dmin) ** p  # frictionalPressure
    prime = fr * (n * max(phi - pmin, 0) ** (n - 1) * (pmax - phi) + p * max(phi - pmin, 0) ** n) / max(pmax - phi, dmin) ** (p + 1)
    assert jj.pressure(phi) == pytest.approx(pf, rel=1e-13)
    if pmax - phi > dmin:  # frictionalPressurePrime (the derivative, below the cap)
        assert jj.dpressure_dphi(phi) == pytest.approx(prime, rel=1e-13)
    else:                  # beyond the cap OpenFOAM's prime is not the derivative; ours is
        assert jj.dpressure_dphi(phi) == pytest.approx(fr * n * (phi - pmin) ** (n - 1) / dmin**p, rel=1e-13)
        assert jj.dpressure_dphi(phi) != pytest.approx(prime, rel=1e-3)
    sin = math.sin(math.radians(28.5))
    rate = 4.0  # du/dy
    # OpenFOAM JohnsonJackson: nu = (0.5 s) (pf/rho) sin(phi); stress rho*2*nu*D, D_xy = rate/2
    mu_of = RHO * 0.5 * (pf / RHO) * sin
    assert jj.viscosity(phi, rate / 2) == pytest.approx(mu_of, rel=1e-13)
    assert jj.shear_stress(phi, rate) == pytest.approx(2 * mu_of * rate / 2, rel=1e-13)
    assert jj.shear_stress(phi, -rate) == pytest.approx(-mu_of * rate, rel=1e-13)
    assert jj.shear_stress_drate(phi, rate) == pytest.approx(mu_of, rel=1e-13)
    # OpenFOAM JohnsonJacksonSchaeffer: nu = 0.5 (pf/rho) sin / sqrt(I2D), sqrt(I2D) = |rate|/2
    jjs = JohnsonJacksonFriction(froude=fr, n=n, p=p, phi_min=pmin, phi_max=pmax, delta_min=dmin, viscosity_form="coulomb")
    i2d = (1 / 3) * 0.0**2 - (0.0 - (rate / 2) ** 2)  # (1/3)tr(D)^2 - invariantII(D), simple shear
    assert jjs.viscosity(phi, math.sqrt(i2d)) == pytest.approx(RHO * 0.5 * (pf / RHO) * sin / math.sqrt(i2d), rel=1e-13)
    assert jjs.shear_stress(phi, rate) == pytest.approx(pf * sin, rel=1e-13)
    assert jjs.shear_stress_drate(phi, rate) == 0.0
    for model in (jj, jjs):
        h = 1e-7
        fd = (model.shear_stress(phi + h, rate) - model.shear_stress(phi - h, rate)) / (2 * h)
        assert model.shear_stress_dphi(phi, rate) == pytest.approx(fd, rel=1e-6)


@pytest.mark.parametrize("phi", [0.51, 0.55, 0.6])
def test_schaeffer_is_openfoam_and_mfix(phi):
    sch = SchaefferFriction(friction_angle_degrees=30.0, phi_min=0.5)
    pf_of = 1e24 * max(phi - 0.5, 0) ** 10                        # OpenFOAM frictionalPressure [Pa]
    pf_mfix = 0.1 * 1e25 * max(0, (1 - 0.5) - (1 - phi)) ** 10    # MFIX NEG_H: to_SI a_ps (EP_g_blend_end - EP_g)^b_ps
    assert sch.pressure(phi) == pytest.approx(pf_of, rel=1e-13) and pf_mfix == pytest.approx(pf_of, rel=1e-12)
    assert sch.dpressure_dphi(phi) == pytest.approx(1e25 * (phi - 0.5) ** 9, rel=1e-13)  # frictionalPressurePrime
    rate = 3.0
    sin2 = math.sin(math.radians(30.0)) ** 2
    i2d_mfix = (0 + 0 + 0) / 6 + (rate / 2) ** 2                   # calc_mu_s.f I2_devD_s, simple shear
    mu_mfix = pf_mfix * sin2 / math.sqrt(4 * sin2 * i2d_mfix)      # FRICTION_SCHAEFFER
    assert sch.viscosity(phi, math.sqrt(i2d_mfix)) == pytest.approx(mu_mfix, rel=1e-12)
    assert sch.shear_stress(phi, rate) == pytest.approx(mu_mfix * rate, rel=1e-12)
    assert sch.shear_stress(phi, -rate) == pytest.approx(-mu_mfix * rate, rel=1e-12)
    assert sch.shear_stress_dphi(phi, rate) == pytest.approx(1e25 * (phi - 0.5) ** 9 * math.sqrt(sin2), rel=1e-12)


def test_frictional_below_onset_and_none():
    for model in (JohnsonJacksonFriction(), SchaefferFriction(), NoFriction()):
        assert model.pressure(0.4) == 0.0 and model.dpressure_dphi(0.4) == 0.0
        assert model.shear_stress(0.4, 2.0) == 0.0 and model.shear_stress_dphi(0.4, 2.0) == 0.0
    assert NoFriction().shear_stress(0.6, 2.0) == 0.0 and NoFriction().shear_stress_drate(0.6, 2.0) == 0.0
    with pytest.raises(InputError, match="shear_rate"):
        SchaefferFriction().shear_stress(0.55, float("nan"))
    c = closure("lun", frictional=SchaefferFriction())
    assert c.frictional_pressure(0.55) == SchaefferFriction().pressure(0.55)


def test_bundle_frictional_roles_for_newton():
    jj = JohnsonJacksonFriction()
    c = closure("garzo-dufty", frictional=jj)
    for phi in (0.45, 0.55, 0.6):
        assert c.frictional_pressure(phi) == jj.pressure(phi)
        assert c.frictional_pressure_dphi(phi) == jj.dpressure_dphi(phi)
        assert c.frictional_shear_stress(phi, 2.0) == pytest.approx(c.frictional_viscosity(phi, 1.0) * 2.0, rel=1e-13)
        assert c.frictional_shear_stress_drate(phi, 2.0) == jj.shear_stress_drate(phi, 2.0)
        assert c.frictional_shear_stress_dphi(phi, 2.0) == jj.shear_stress_dphi(phi, 2.0)
    with pytest.raises(InputError, match="frictional"):
        closure("lun", frictional=object())


def test_dufour_is_infinite_at_zero_solid_fraction():
    c = closure("garzo-dufty", dimension=2)
    assert c.dufour(0.0, 0.01, M) == math.inf
    out = c.dufour(np.array([0.0, 0.2]), 0.01, M)
    assert out[0] == math.inf and np.isfinite(out[1])
