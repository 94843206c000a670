"""Tests of grainflow.closures: every sub-model against the published formula written out
here in plain Python (not by calling the code under test), published limits, derivatives
against central differences, and refused input."""

import math

import numpy as np
import pytest

from grainflow.closures import (
    CarnahanStarling, GarzoDuftyConductivity, GarzoDuftyDissipation, GarzoDuftyDufour, GarzoDuftyPressure,
    GarzoDuftyViscosity, GidaspowConductivity, GidaspowViscosity, HaffConductivity, HaffDissipation, HaffGap,
    HaffNoSlip, HaffPressure, HaffViscosity, Henderson, HrenyaSinclairConductivity, HrenyaSinclairViscosity,
    HuiPartialSlip, JenkinsExtendedDissipation, JenkinsLougeWall, JohnsonJacksonFriction, JohnsonJacksonWall,
    LunConductivity, LunDissipation, LunPressure, LunSavage, LunViscosity, MaAhmadi, Material, NoFriction,
    SchaefferFriction, SinclairJackson, SyamlalConductivity, SyamlalRogersOBrienPressure, SyamlalViscosity,
    Torquato, available, c_star, closure,
)
from grainflow.errors import InputError

PI = math.pi
SP = math.sqrt(math.pi)
RHO, D = 2500.0, 1.0e-3
#: three states (φ, Θ [m²/s²], e) at ρ_p = 2500 kg/m³, d = 1 mm
STATES = [(0.1, 0.04, 0.9), (0.3, 0.01, 0.8), (0.5, 0.002, 0.95)]


def mat(e):
    return Material(RHO, D, e)


def cs(phi):
    return (1 - phi / 2) / (1 - phi) ** 3


def close(a, b, rel=1e-12):
    assert a == pytest.approx(b, rel=rel, abs=0.0)


# ---------------------------------------------------------------- radial distributions

def test_radial_values_by_hand():
    for phi in (0.1, 0.3, 0.5):
        close(CarnahanStarling().g0(phi), (1 - phi / 2) / (1 - phi) ** 3)
        close(LunSavage(0.64).g0(phi), (1 - phi / 0.64) ** (-2.5 * 0.64))
        close(SinclairJackson(0.63).g0(phi), 1 / (1 - (phi / 0.63) ** (1 / 3)))
        # MFIX 21.3.2 rdf_mod.f MA_AHMADI (its constants), and the paper's (C2 = 4.5904, k = 0.67802)
        close(MaAhmadi().g0(phi),
              (1 + 2.5 * phi + 4.5094 * phi**2 + 4.515439 * phi**3) / (1 - (phi / 0.64356) ** 3) ** 0.678021)
        close(MaAhmadi(constants="paper").g0(phi),
              (1 + 2.5 * phi + 4.5904 * phi**2 + 4.515439 * phi**3) / (1 - (phi / 0.64356) ** 3) ** 0.67802)
        close(Henderson().g0(phi), (1 - 7 * phi / 16) / (1 - phi) ** 2)
    close(Torquato().g0(0.3), cs(0.3))
    close(Torquato(0.635).g0(0.55), cs(0.49) * (0.635 - 0.49) / (0.635 - 0.55))
    close(Torquato(0.635).g0(0.49), cs(0.49))


def test_radial_limits():
    for model in (CarnahanStarling(), LunSavage(), SinclairJackson(), MaAhmadi(), Torquato(), Henderson()):
        assert model.g0(0.0) == pytest.approx(1.0)
    for model in (LunSavage(0.6), SinclairJackson(0.6), MaAhmadi(0.6), Torquato(0.6)):
        assert model.g0(0.6 * (1 - 1e-9)) > 50
        with pytest.raises(InputError, match="solid_fraction"):
            model.g0(0.6)


@pytest.mark.parametrize("model", [CarnahanStarling(), LunSavage(), SinclairJackson(), MaAhmadi(), Torquato(), Henderson()])
@pytest.mark.parametrize("phi", [0.1, 0.3, 0.55])
def test_radial_derivatives(model, phi):
    h = 1e-6
    fd = (model.g0(phi + h) - model.g0(phi - h)) / (2 * h)
    assert model.dg0_dphi(phi) == pytest.approx(fd, rel=1e-6)


def test_phi_max_settable_and_validated():
    assert LunSavage(phi_max=0.6).phi_max == 0.6
    with pytest.raises(InputError, match="phi_max"):
        LunSavage(phi_max=1.2)
    with pytest.raises(InputError, match="phi_max"):
        SinclairJackson(phi_max=True)


# ---------------------------------------------------------------- hand-written published formulas

def lun_p(phi, th, e):
    return RHO * phi * th * (1 + 2 * (1 + e) * phi * cs(phi))


def srb_p(phi, th, e):
    return 2 * RHO * (1 + e) * phi**2 * cs(phi) * th


def lun_mu(phi, th, e, alpha=1.6):
    eta, g = (1 + e) / 2, cs(phi)
    mu0 = 5 / 96 * RHO * D * math.sqrt(PI * th)
    mub = 256 / (5 * PI) * mu0 * phi**2 * g
    return (2 + alpha) / 3 * (mu0 / (eta * (2 - eta) * g) * (1 + 1.6 * eta * phi * g)
                              * (1 + 1.6 * eta * (3 * eta - 2) * phi * g) + 0.6 * eta * mub)


def gidaspow_mu(phi, th, e):
    g = cs(phi)  # Gidaspow's closed form before expansion
    return (0.8 * phi**2 * RHO * D * g * (1 + e) * math.sqrt(th / PI)
            + 10 * RHO * D * math.sqrt(PI * th) / (96 * (1 + e) * g) * (1 + 0.8 * g * phi * (1 + e)) ** 2)


def syamlal_mu(phi, th, e):
    g = cs(phi)  # Syamlal's closed form
    return (phi * RHO * D * math.sqrt(th * PI) / (6 * (3 - e)) * (1 + 0.4 * (1 + e) * (3 * e - 1) * phi * g)
            + 0.8 * phi**2 * RHO * D * g * (1 + e) * math.sqrt(th / PI))


def hs_mu(phi, th, e, L):
    g = cs(phi)
    lam = 1 + D / (6 * math.sqrt(2) * (phi + 1e-5) * L)
    return RHO * D * math.sqrt(th) * (
        0.8 * phi**2 * g * (1 + e) / SP + SP / 15 * g * (1 + e) * (3 * e - 1) * phi**2 / (3 - e)
        + SP / 6 * phi * (lam / 2 + (3 * e - 1) / 4) / ((3 - e) * lam / 2) + 10 / 96 * SP / ((1 + e) * (3 - e) / 2 * g * lam))


def lun_k(phi, th, e):
    eta, g = (1 + e) / 2, cs(phi)
    k0 = 75 * RHO * D * math.sqrt(PI * th) / (48 * eta * (41 - 33 * eta))
    return k0 / g * ((1 + 2.4 * eta * phi * g) * (1 + 2.4 * eta**2 * (4 * eta - 3) * phi * g)
                     + 64 / (25 * PI) * (41 - 33 * eta) * (eta * phi * g) ** 2)


def gidaspow_k(phi, th, e):
    g = cs(phi)  # closed form
    return (150 * RHO * D * math.sqrt(th * PI) / (384 * (1 + e) * g) * (1 + 1.2 * phi * g * (1 + e)) ** 2
            + 2 * RHO * phi**2 * D * (1 + e) * g * math.sqrt(th / PI))


def syamlal_k(phi, th, e):
    g = cs(phi)
    eta = (1 + e) / 2  # Syamlal: κ = (15/2) ρdφ√(Θπ)/(4(41−33η)) [1 + 12/5 η²(4η−3)φg0 + 16/(15π)(41−33η)ηφg0]
    return 15 * RHO * D * phi * math.sqrt(th * PI) / (4 * (41 - 33 * eta)) * (
        1 + 2.4 * eta**2 * (4 * eta - 3) * phi * g + 16 / (15 * PI) * (41 - 33 * eta) * eta * phi * g)


def hs_k(phi, th, e, L):
    g = cs(phi)
    lam = 1 + D / (6 * math.sqrt(2) * (phi + 1e-5) * L)
    de = 49 / 16 - 33 * e / 16
    return RHO * D * math.sqrt(th) * (
        2 * phi**2 * g * (1 + e) / SP + 9 / 8 * SP * g * (1 + e) ** 2 / 4 * (2 * e - 1) * phi**2 / de
        + 15 / 16 * SP * phi * (e**2 / 2 + e / 4 - 0.75 + lam) / (de * lam) + 25 / 64 * SP / ((1 + e) * de * lam * g))


def lun_gamma(phi, th, e):
    return 12 * (1 - e**2) * phi**2 * cs(phi) * RHO * th**1.5 / (D * SP)


def gd3(phi, e):
    """MFIX GT_PDE_GD written out (d = 3, χ = Carnahan–Starling)."""
    chi = cs(phi)
    c = 32 * (1 - e) * (1 - 2 * e * e) / (81 - 17 * e + 30 * e * e * (1 - e))
    zeta = 5 / 12 * chi * (1 - e * e) * (1 + 3 / 32 * c)
    nu_eta = chi * (1 - 0.25 * (1 - e) ** 2) * (1 - c / 64)
    gamma = 4 / 5 * 32 / PI * phi**2 * chi * (1 + e) * (1 - c / 32)
    eta_k = (1 - 2 / 5 * (1 + e) * (1 - 3 * e) * phi * chi) / (nu_eta - zeta / 2)
    eta_s = eta_k * (1 + 4 / 5 * phi * chi * (1 + e)) + 3 / 5 * gamma
    p = 1 + 2 * (1 + e) * phi * chi
    nu_k = chi / 3 * (1 + e) * (1 + 33 / 16 * (1 - e) + (19 - 3 * e) / 1024 * c)
    kap_k = 2 / 3 * (1 + 0.5 * (1 + p) * c + 3 / 5 * phi * chi * (1 + e) ** 2
                     * (2 * e - 1 + (0.5 * (1 + e) - 5 / (3 * (1 + e))) * c)) / (nu_k - 2 * zeta)
    kap = kap_k * (1 + 6 / 5 * phi * chi * (1 + e)) + 256 / 25 * phi**2 / PI * chi * (1 + e) * (1 + 7 / 32 * c)
    dchi = (2.5 - phi) / (1 - phi) ** 4
    mu_k = 2 * ((1 + phi * dchi) * zeta * kap_k + (p / 3 + 2 / 3 * phi * (1 + e) * (chi + phi * dchi)) * c
                - 4 / 5 * phi * chi * (1 + phi / 2 * dchi) * (1 + e) * (e * (1 - e) + 0.25 * (4 / 3 + e * (1 - e)) * c)) / (2 * nu_k - 3 * zeta)
    mu_s = mu_k * (1 + 6 / 5 * phi * chi * (1 + e))
    return dict(c=c, eta=eta_s, kappa=kap, p=p, zeta=zeta, mu=mu_s)


@pytest.mark.parametrize("phi,th,e", STATES)
def test_kinetic_theory_values_by_hand(phi, th, e):
    m, g = mat(e), CarnahanStarling()
    close(LunPressure().value(phi, th, m, g), lun_p(phi, th, e))
    close(SyamlalRogersOBrienPressure().value(phi, th, m, g), srb_p(phi, th, e))
    close(LunViscosity().value(phi, th, m, g), lun_mu(phi, th, e))
    close(LunViscosity(alpha=1.0).value(phi, th, m, g), lun_mu(phi, th, e, alpha=1.0))
    close(GidaspowViscosity().value(phi, th, m, g), gidaspow_mu(phi, th, e))
    close(SyamlalViscosity().value(phi, th, m, g), syamlal_mu(phi, th, e))
    close(HrenyaSinclairViscosity(0.05).value(phi, th, m, g), hs_mu(phi, th, e, 0.05))
    close(LunConductivity().value(phi, th, m, g), lun_k(phi, th, e))
    close(GidaspowConductivity().value(phi, th, m, g), gidaspow_k(phi, th, e))
    close(SyamlalConductivity().value(phi, th, m, g), syamlal_k(phi, th, e))
    close(HrenyaSinclairConductivity(0.05).value(phi, th, m, g), hs_k(phi, th, e, 0.05))
    close(LunDissipation().value(phi, th, m, g), lun_gamma(phi, th, e))
    r = gd3(phi, e)
    close(GarzoDuftyPressure().value(phi, th, m, g), RHO * phi * th * r["p"])
    close(GarzoDuftyViscosity().value(phi, th, m, g), 5 / 96 * RHO * D * math.sqrt(PI * th) * r["eta"])
    close(GarzoDuftyConductivity().value(phi, th, m, g), 15 / 4 * 5 / 96 * RHO * D * math.sqrt(PI * th) * r["kappa"])
    close(GarzoDuftyDissipation().value(phi, th, m, g), 1.5 * RHO * phi * th * 96 / 5 * phi / D * math.sqrt(th / PI) * r["zeta"])
    close(GarzoDuftyDufour().value(phi, th, m, g), th * 15 / 4 * 5 / 96 * RHO * D * math.sqrt(PI * th) * r["mu"] / phi)
    # extended theory (SedFoam): L = d max(1, ½[30/(1 + π/12)(1 − e)φ²g0]^(1/3))
    L = D * max(1.0, 0.5 * (30 / (1 + PI / 12) * (1 - e) * phi**2 * cs(phi)) ** (1 / 3))
    close(JenkinsExtendedDissipation().value(phi, th, m, g), 3 * (1 - e**2) * phi**2 * RHO * cs(phi) * th * 4 * math.sqrt(th) / (SP * L))


def test_garzo_dufty_c_star_and_disks_by_hand():
    e = 0.8
    close(c_star(e, 3), 32 * 0.2 * (1 - 2 * 0.64) / (81 - 17 * 0.8 + 30 * 0.64 * 0.2))
    close(c_star(e, 2), 32 * 0.2 * (1 - 2 * 0.64) / (57 - 25 * 0.8 + 30 * 0.64 * 0.2))
    phi, th, m, g = 0.3, 0.01, mat(e), Henderson()
    chi = (1 - 7 * phi / 16) / (1 - phi) ** 2
    close(GarzoDuftyPressure(2).value(phi, th, m, g), RHO * phi * th * (1 + (1 + e) * phi * chi))
    close(GarzoDuftyDissipation(2).value(phi, th, m, g),
          4 / SP * (1 - e * e) * phi**2 * chi * RHO * th**1.5 / D * (1 + 3 * c_star(e, 2) / 32))


# ---------------------------------------------------------------- published limits

def test_dilute_limits_of_lun():
    g, th = CarnahanStarling(), 0.01
    for e in (1.0, 0.8):
        eta = (1 + e) / 2
        for alpha in (1.0, 1.6):
            mu = LunViscosity(alpha=alpha).value(1e-12, th, mat(e), g)
            assert mu == pytest.approx(5 / 96 * RHO * D * math.sqrt(PI * th) * (2 + alpha) / 3 / (eta * (2 - eta)), rel=1e-9)
    k = LunConductivity().value(1e-12, th, mat(1.0), g)
    assert k == pytest.approx(75 / 384 * RHO * D * math.sqrt(PI * th), rel=1e-9)
    assert GidaspowViscosity().value(1e-12, th, mat(1.0), g) == pytest.approx(5 / 96 * RHO * D * math.sqrt(PI * th), rel=1e-9)
    assert GidaspowConductivity().value(1e-12, th, mat(1.0), g) == pytest.approx(75 / 384 * RHO * D * math.sqrt(PI * th), rel=1e-9)


@pytest.mark.parametrize("phi", [0.1, 0.3, 0.5])
def test_garzo_dufty_reduces_to_lun_when_elastic(phi):
    m, g, th = mat(1.0), CarnahanStarling(), 0.01
    assert c_star(1.0, 3) == 0.0
    close(GarzoDuftyPressure().value(phi, th, m, g), LunPressure().value(phi, th, m, g))
    close(GarzoDuftyViscosity().value(phi, th, m, g), LunViscosity(alpha=1.0).value(phi, th, m, g), rel=1e-12)
    close(GarzoDuftyConductivity().value(phi, th, m, g), LunConductivity().value(phi, th, m, g), rel=1e-12)
    assert GarzoDuftyDissipation().value(phi, th, m, g) == 0.0
    assert GarzoDuftyDufour().value(phi, th, m, g) == pytest.approx(0.0, abs=1e-15)
    # and nearly so at e = 0.999
    m = mat(0.999)
    assert GarzoDuftyViscosity().value(phi, th, m, g) == pytest.approx(LunViscosity(alpha=1.0).value(phi, th, m, g), rel=2e-3)


@pytest.mark.parametrize("phi", [0.1, 0.3, 0.5])
def test_garzo_dufty_disks_reduce_to_gass_enskog(phi):
    """e = 1, d = 2: η/η0 = 1/χ + 2φ + (1 + 8/π)χφ², κ/κ0 = 1/χ + 3φ + (9/4 + 4/π)χφ² (Gass 1971)."""
    m, g, th = mat(1.0), Henderson(), 0.01
    chi = g.g0(phi)
    eta0 = SP / 8 * RHO * D * math.sqrt(th)
    close(GarzoDuftyViscosity(2).value(phi, th, m, g), eta0 * (1 / chi + 2 * phi + (1 + 8 / PI) * chi * phi**2))
    close(GarzoDuftyConductivity(2).value(phi, th, m, g), 4 * eta0 * (1 / chi + 3 * phi + (9 / 4 + 4 / PI) * chi * phi**2))


# ---------------------------------------------------------------- Haff

@pytest.mark.parametrize("D_", [2, 3])
def test_haff_by_hand(D_):
    phi, th, e = 0.45, 0.01, 0.9
    cell = math.pi / 4 if D_ == 2 else math.pi / 6
    s_d = (cell / phi) ** (1 / D_) - 1  # ν = ν_cell (1 + s/d)^-D
    vbar = math.sqrt(D_ * th)
    rho, s = RHO * phi, s_d * D
    gap, m = HaffGap(D_), mat(e)
    close(gap.gap_over_diameter(phi), s_d)
    close(HaffPressure(1.3, D_).value(phi, th, m, gap), 1.3 * D * rho * vbar**2 / s)  # [4]
    close(HaffViscosity(0.7, D_).value(phi, th, m, gap), 0.7 * D**2 * rho * vbar / s)  # [5]
    # [6]: flux κ_H d(½ρv̄²)/dy = κ_H ρ (D/2) dΘ/dy
    close(HaffConductivity(1.1, D_).value(phi, th, m, gap), 1.1 * D**2 * vbar / s * rho * D_ / 2)
    close(HaffDissipation(0.5, D_).value(phi, th, m, gap), 0.5 * (1 - e**2) * rho * vbar**3 / s)  # [7]
    c = closure("haff", dimension=D_)
    qw = 0.5 * (rho * D**3) * vbar**2 * (1 - 0.8**2) * vbar / (D**2 * s)  # [12], m = ρd³
    close(HaffNoSlip(0.8).energy_flux(phi, th, 0.0, m, c), -qw)
    ell = 2 * 1.0 * D / (1 - 0.8**2)  # [14]: v̄ = ℓ dv̄/dy with Q_w = κ_H ρ v̄ v̄'
    assert qw == pytest.approx(D**2 * vbar / s * rho * vbar * (vbar / ell))


# ---------------------------------------------------------------- frictional and walls

def test_frictional_by_hand():
    jj = JohnsonJacksonFriction()
    for phi in (0.55, 0.6, 0.58):
        pf = 0.05 * (phi - 0.5) ** 2 / max(0.62 - phi, 0.05) ** 5
        close(jj.pressure(phi), pf)
        close(jj.viscosity(phi, 3.0), 0.5 * pf * math.sin(math.radians(28.5)))
        close(JohnsonJacksonFriction(viscosity_form="coulomb").viscosity(phi, 3.0), pf * math.sin(math.radians(28.5)) / 6.0)
        close(SchaefferFriction(phi_min=0.5).pressure(phi), 1e24 * (phi - 0.5) ** 10)
        close(SchaefferFriction().viscosity(phi, 2.0), 1e24 * (phi - 0.5) ** 10 * math.sin(math.radians(28.5)) / 4.0)
    assert jj.pressure(0.3) == 0.0 and NoFriction().pressure(0.6) == 0.0
    for model in (jj, SchaefferFriction()):
        for phi in (0.55, 0.6):
            h = 1e-7
            fd = (model.pressure(phi + h) - model.pressure(phi - h)) / (2 * h)
            assert model.dpressure_dphi(phi) == pytest.approx(fd, rel=1e-6)


def test_walls_by_hand():
    c, m = closure("lun"), mat(0.9)
    phi, th, u = 0.3, 0.01, 0.2
    g = cs(phi)
    jj = JohnsonJacksonWall(specularity=0.4, wall_restitution=0.85)
    close(jj.shear_stress(phi, th, u, m, c), PI * math.sqrt(3) / 6 * 0.4 * phi / 1.0 * RHO * g * math.sqrt(th) * u)
    close(jj.energy_flux(phi, th, u, m, c), PI * math.sqrt(3) / 6 * 0.4 * phi * RHO * g * math.sqrt(th) * u**2
          - PI * math.sqrt(3) / 4 * phi * (1 - 0.85**2) * RHO * g * th**1.5)
    # Li & Benyahia (MFIX PHIP_JJ)
    lb = JohnsonJacksonWall(variable_specularity=True, wall_friction=0.2, wall_restitution=0.9, specularity_at_zero_slip=0.05)
    k, r = 3.5 * 0.2 * 1.9, u / math.sqrt(3 * th)
    expect = 0.05 - 7 * math.sqrt(6 * PI) * 0.05**2 / (8 * k) * r if r <= 4 * k / (7 * math.sqrt(6 * PI) * 0.05) else 2 * k / (7 * math.sqrt(6 * PI) * r)
    close(lb.specularity_coefficient(th, u), expect)
    jl = JenkinsLougeWall(wall_friction=0.25, wall_restitution=0.9)
    p = lun_p(phi, th, 0.9)
    close(jl.shear_stress(phi, th, u, m, c), 0.25 * p)
    close(jl.energy_flux(phi, th, u, m, c), (21 / 16 * 0.25**2 * 1.9 - 3 / 8 * 0.1) * math.sqrt(3 * th) * p)
    h = closure("haff")
    hui = HuiPartialSlip.from_diffuse_fraction(0.5, q=1.0)
    assert hui.slip_length_grains == pytest.approx(1.5)
    close(hui.shear_stress(0.45, th, u, m, h), h.viscosity(0.45, th, m) * u / (1.5 * D))


# ---------------------------------------------------------------- derivatives

_MODELS = [
    (LunPressure(), CarnahanStarling()), (SyamlalRogersOBrienPressure(), LunSavage()),
    (LunViscosity(), CarnahanStarling()), (GidaspowViscosity(), SinclairJackson()), (SyamlalViscosity(), CarnahanStarling()),
    (HrenyaSinclairViscosity(0.05), CarnahanStarling()), (LunConductivity(), MaAhmadi()),
    (GidaspowConductivity(), CarnahanStarling()), (SyamlalConductivity(), CarnahanStarling()),
    (HrenyaSinclairConductivity(0.05), Torquato()), (LunDissipation(), CarnahanStarling()),
    (JenkinsExtendedDissipation(), CarnahanStarling()), (GarzoDuftyPressure(2), Henderson()),
    (GarzoDuftyViscosity(), CarnahanStarling()), (GarzoDuftyViscosity(2), Henderson()),
    (GarzoDuftyConductivity(), CarnahanStarling()), (GarzoDuftyConductivity(2), Henderson()),
    (GarzoDuftyDissipation(), CarnahanStarling()), (GarzoDuftyDufour(), CarnahanStarling()),
    (GarzoDuftyDufour(dufour_form="log-derivative"), CarnahanStarling()), (GarzoDuftyDufour(2), Henderson()),
    (GarzoDuftyDissipation(2), Henderson()), (LunConductivity(), MaAhmadi(constants="paper")),
    (HaffPressure(), HaffGap()), (HaffViscosity(), HaffGap(2)), (HaffConductivity(), HaffGap()), (HaffDissipation(), HaffGap()),
]


@pytest.mark.parametrize("model,radial", _MODELS, ids=lambda x: type(x).__name__)
def test_derivatives_against_central_differences(model, radial):
    for phi, th, e in STATES:
        phi = min(phi, 0.9 * radial.phi_max)
        m = mat(e)
        hp, ht = 1e-6 * phi, 1e-6 * th
        fd_phi = (model.value(phi + hp, th, m, radial) - model.value(phi - hp, th, m, radial)) / (2 * hp)
        fd_th = (model.value(phi, th + ht, m, radial) - model.value(phi, th - ht, m, radial)) / (2 * ht)
        assert model.d_dphi(phi, th, m, radial) == pytest.approx(fd_phi, rel=1e-6)
        assert model.d_dtheta(phi, th, m, radial) == pytest.approx(fd_th, rel=1e-6)


def test_arrays_and_bundle_derivatives():
    c, m = closure("gidaspow"), mat(0.9)
    phi = np.array([0.1, 0.3, 0.5])
    out = c.viscosity(phi, 0.01, m)
    assert out.shape == (3,)
    assert out[1] == pytest.approx(c.viscosity(0.3, 0.01, m))
    assert c.pressure_dphi(phi, 0.01, m)[2] == pytest.approx(
        (c.pressure(0.5 + 1e-7, 0.01, m) - c.pressure(0.5 - 1e-7, 0.01, m)) / 2e-7, rel=1e-6)


# ---------------------------------------------------------------- registry and bad input

def test_registry():
    names = available()
    for name in ("lun", "garzo-dufty", "gidaspow", "haff", "syamlal", "hrenya-sinclair", "extended"):
        assert name in names
    assert closure("garzo-dufty", dimension=2).dimension == 2
    assert isinstance(closure("garzo-dufty", dimension=2).radial, Henderson)
    assert closure("lun", alpha=1.0).viscosity_model.alpha == 1.0
    with pytest.raises(InputError, match="closure"):
        closure("lunn")
    with pytest.raises(InputError, match="dimension"):
        closure("lun", dimension=2)
    with pytest.raises(InputError, match="options"):
        closure("lun", bogus=1)


@pytest.mark.parametrize("bad", [-0.1, 0.64, 1.2, True, float("nan"), "x"])
def test_bad_solid_fraction(bad):
    with pytest.raises(InputError, match="solid_fraction"):
        LunPressure().value(bad, 0.01, mat(0.9), LunSavage(0.64))


@pytest.mark.parametrize("bad", [-1e-3, True, float("inf")])
def test_bad_temperature(bad):
    with pytest.raises(InputError, match="granular_temperature"):
        closure("lun").viscosity(0.3, bad, mat(0.9))


@pytest.mark.parametrize("bad", [-0.1, 1.01, True])
def test_bad_restitution(bad):
    with pytest.raises(InputError, match="restitution"):
        Material(RHO, D, bad)
    with pytest.raises(InputError, match="wall_restitution"):
        JohnsonJacksonWall(wall_restitution=bad)


@pytest.mark.parametrize("bad", [1, 4, 2.5, True, "3"])
def test_bad_dimension(bad):
    with pytest.raises(InputError, match="dimension"):
        GarzoDuftyViscosity(bad)
    with pytest.raises(InputError, match="dimension"):
        closure("garzo-dufty", dimension=bad)


def test_messages_are_one_line_and_name_the_range():
    with pytest.raises(InputError) as err:
        Material(RHO, D, 1.5)
    assert "\n" not in str(err.value) and "[0, 1]" in str(err.value)
    with pytest.raises(InputError, match="density"):
        Material(True, D, 0.9)
