"""Garzó & Dufty (1999) in d = 2 and d = 3: hand values of the published d-dimensional
formulas with d substituted (written out here, not computed by the code under test),
MFIX 21.3.2 GT_PDE_GD at d = 3, the Dufour role of the bundle, the limits, and a direct
Monte-Carlo evaluation of the Enskog collisional-transfer moments that fix the c* terms."""

import math

import numpy as np
import pytest

from grainflow.closures import (
    CarnahanStarling, GarzoDuftyBulkViscosity, GarzoDuftyConductivity, GarzoDuftyDissipation, GarzoDuftyDufour,
    GarzoDuftyPressure, GarzoDuftyViscosity, Henderson, LunConductivity, LunPressure, LunViscosity, Material,
    closure,
)
from grainflow.closures.garzo_dufty import reduced
from grainflow.errors import InputError

PI, SP = math.pi, math.sqrt(math.pi)
RHO, D = 2500.0, 1.0e-3
#: three states (φ, Θ [m²/s²], e)
STATES = [(0.1, 0.04, 0.9), (0.3, 0.01, 0.8), (0.5, 0.002, 0.6)]


def mat(e):
    return Material(RHO, D, e)


def close(a, b, rel=1e-12):
    assert a == pytest.approx(b, rel=rel, abs=0.0)


def henderson(phi):
    return (1 - 7 * phi / 16) / (1 - phi) ** 2


def henderson_prime(phi):
    return (25 / 16 - 7 * phi / 16) / (1 - phi) ** 3


def cs(phi):
    return (1 - phi / 2) / (1 - phi) ** 3


def cs_prime(phi):
    return (2.5 - phi) / (1 - phi) ** 4


def gd_disks(phi, e):
    """GD99 with d = 2 substituted: 2^(d-2) = 1, 2^(d-1)/(d+2) = 1/2, 2^(2d+1)/(pi(d+2)) = 8/pi,
    3*2^(d-3)/(d+2) = 3/8, 2^(2d+1)(d-1)/((d+2)^2 pi) = 2/pi, (d-1)/d = 1/2, k_2 = 3."""
    chi = henderson(phi)
    L = henderson_prime(phi) / chi
    c = 32 * (1 - e) * (1 - 2 * e * e) / (57 - 25 * e + 30 * e * e * (1 - e))
    a2 = c / 2
    zeta = 0.5 * chi * (1 - e * e) * (1 + 3 * c / 32)
    nu_eta = 3 / 8 * chi * (1 - e + 4 / 3) * (1 + e) * (1 - c / 64)
    eta_k = (1 - 0.25 * (1 + e) * (1 - 3 * e) * phi * chi) / (nu_eta - zeta / 2)
    gamma = 8 / PI * phi**2 * chi * (1 + e) * (1 - c / 32)
    eta = eta_k * (1 + 0.5 * phi * chi * (1 + e)) + 0.5 * gamma
    nu_k = (1 + e) / 2 * chi * (0.5 + 15 / 8 * (1 - e) + (14 - 6 * e) * c / 1024)
    kap_k = 0.5 * (1 + c + 3 / 8 * phi * chi * (1 + e) ** 2 * (2 * e - 1 + (1 + e) * c / 2)) / (nu_k - 2 * zeta)
    kap = kap_k * (1 + 0.75 * phi * chi * (1 + e)) + 2 / PI * phi**2 * chi * (1 + e) * (1 + 7 * c / 32)
    bracket = 4 * a2 - 0.75 * (e * (1 - e) + (3 + 0.5 * e * (1 - e)) * a2)
    mu_k = 2 * ((1 + phi * L) * zeta * kap_k + 0.5 * (a2 + (1 + 0.5 * phi * L) * phi * chi * (1 + e) * bracket)) / (2 * nu_k - 3 * zeta)
    mu = mu_k * (1 + 0.75 * phi * chi * (1 + e))
    p = 1 + (1 + e) * phi * chi
    return dict(c=c, zeta=zeta, eta=eta, gamma=gamma, kappa=kap, kappa_k=kap_k, mu=mu, p=p, chi=chi)


def gd_spheres_mfix(phi, e, x_of_chi="mfix"):
    """MFIX 21.3.2 calc_mu_s.f GT_PDE_GD written out (chi = Carnahan-Starling)."""
    chi, dchi = cs(phi), cs_prime(phi)
    x = dchi if x_of_chi == "mfix" else dchi / chi
    c = 32 * (1 - e) * (1 - 2 * e * e) / (81 - 17 * e + 30 * e * e * (1 - e))
    zeta = 5 / 12 * chi * (1 - e * e) * (1 + 3 / 32 * c)
    nu_eta = chi * (1 - 0.25 * (1 - e) * (1 - e)) * (1 - c / 64)
    gamma = 4 / 5 * 32 / PI * phi * phi * chi * (1 + e) * (1 - c / 32)
    eta_k = (1 - 2 / 5 * (1 + e) * (1 - 3 * e) * phi * chi) / (nu_eta - 0.5 * zeta)
    eta = eta_k * (1 + 4 / 5 * phi * chi * (1 + e)) + 3 / 5 * gamma
    p = 1 + 2 * (1 + e) * phi * chi
    nu_k = chi / 3 * (1 + e) * (1 + 33 / 16 * (1 - e) + (19 - 3 * e) / 1024 * c)
    kap_k = 2 / 3 * (1 + 0.5 * (1 + p) * c + 3 / 5 * phi * chi * (1 + e) * (1 + e)
                     * (2 * e - 1 + (0.5 * (1 + e) - 5 / (3 * (1 + e))) * c)) / (nu_k - 2 * zeta)
    kap = kap_k * (1 + 6 / 5 * phi * chi * (1 + e)) + 256 / 25 * (phi * phi / PI) * chi * (1 + e) * (1 + 7 / 32 * c)
    mu_k = 2 * ((1 + phi * x) * zeta * kap_k + ((p / 3) + 2 / 3 * phi * (1 + e) * (chi + phi * dchi)) * c
                - 4 / 5 * phi * chi * (1 + phi / 2 * x) * (1 + e) * (e * (1 - e) + 0.25 * (4 / 3 + e * (1 - e)) * c)) / (2 * nu_k - 3 * zeta)
    mu = mu_k * (1 + 6 / 5 * phi * chi * (1 + e))
    return dict(c=c, zeta=zeta, eta=eta, gamma=gamma, kappa=kap, kappa_k=kap_k, mu=mu, p=p)


# ---------------------------------------------------------------- d = 2 by hand

@pytest.mark.parametrize("phi,th,e", STATES)
def test_disks_by_hand(phi, th, e):
    m, g = mat(e), Henderson()
    r = gd_disks(phi, e)
    eta0 = SP / 8 * RHO * D * math.sqrt(th)  # (d+2)Gamma(d/2)/(8 pi^((d-1)/2)) m sqrt(T)/sigma^(d-1), m = rho pi d^2/4
    kappa0 = 4 * eta0                         # d(d+2)/(2(d-1)) = 4
    close(GarzoDuftyPressure(2).value(phi, th, m, g), RHO * phi * th * r["p"])
    close(GarzoDuftyViscosity(2).value(phi, th, m, g), eta0 * r["eta"])
    close(GarzoDuftyBulkViscosity(2).value(phi, th, m, g), eta0 * r["gamma"])
    close(GarzoDuftyConductivity(2).value(phi, th, m, g), kappa0 * r["kappa"])
    close(GarzoDuftyDufour(2).value(phi, th, m, g), th * kappa0 * r["mu"] / phi)
    nu0 = RHO * phi * th / eta0
    close(GarzoDuftyDissipation(2).value(phi, th, m, g), RHO * phi * th * nu0 * r["zeta"])  # (d/2) rho phi T nu0 zeta*
    c = closure("garzo-dufty", dimension=2)
    close(c.viscosity(phi, th, m), eta0 * r["eta"])
    close(c.conductivity(phi, th, m), kappa0 * r["kappa"])
    close(c.dufour(phi, th, m), th * kappa0 * r["mu"] / phi)


def test_disk_eta0_is_the_chapman_enskog_value():
    """η0 = (1/(2σ))√(mT/π) for disks (Gass 1971): m = ρ_p π σ²/4, T = mΘ."""
    th = 0.01
    mass = RHO * PI * D**2 / 4
    eta0 = 1 / (2 * D) * math.sqrt(mass * mass * th / PI)
    close(GarzoDuftyViscosity(2).value(1e-300, th, mat(1.0), Henderson()), eta0, rel=1e-12)


def test_disks_kappa_c_star_terms_differ_from_the_old_transcription():
    """The fixed κ_k*: the old −(d+2)/(d(1+e)) c* term was −¼(1+e)φχc* off for disks."""
    phi, th, e = 0.3, 0.01, 0.6
    chi = henderson(phi)
    r = gd_disks(phi, e)
    c = r["c"]
    old_num = 1 + 0.5 * (1 + r["p"]) * c + 3 / 8 * phi * chi * (1 + e) ** 2 * (2 * e - 1 + ((1 + e) / 2 - 4 / (2 * (1 + e))) * c)
    new_num = 1 + c + 3 / 8 * phi * chi * (1 + e) ** 2 * (2 * e - 1 + (1 + e) * c / 2)
    assert new_num - old_num == pytest.approx(0.25 * (1 + e) * phi * chi * c, rel=1e-12)
    got = reduced(phi, chi, e, 2)["kappa_k"]
    assert got == pytest.approx(r["kappa_k"], rel=1e-12)


# ---------------------------------------------------------------- d = 3 against MFIX

@pytest.mark.parametrize("phi,th,e", STATES)
def test_spheres_against_mfix(phi, th, e):
    m, g = mat(e), CarnahanStarling()
    r = gd_spheres_mfix(phi, e)
    eta0 = 5 * (PI / 6 * D**3 * RHO) * math.sqrt(th / PI) / (16 * D * D)  # MFIX eta0 = 5 M_PM sqrt(T/pi)/(16 D_PM^2)
    kappa0 = 15 / 4 * eta0
    close(GarzoDuftyPressure().value(phi, th, m, g), RHO * phi * th * r["p"])
    close(GarzoDuftyViscosity().value(phi, th, m, g), eta0 * r["eta"])
    close(GarzoDuftyBulkViscosity().value(phi, th, m, g), eta0 * r["gamma"])
    close(GarzoDuftyConductivity().value(phi, th, m, g), kappa0 * r["kappa"])
    nu_pm = RHO * phi / (PI / 6 * D**3 * RHO)
    kphi = th * kappa0 / nu_pm * r["mu"]                      # MFIX Kphi_s multiplies grad(n)
    close(GarzoDuftyDufour().value(phi, th, m, g), kphi * nu_pm / phi)  # grad n = (n/phi) grad phi
    nu0 = 96 / 5 * (phi / D) * math.sqrt(th / PI)             # kintheory_mod.f CALC_GD_99_ENERGY_DISSIPATION_SS
    close(GarzoDuftyDissipation().value(phi, th, m, g), 1.5 * RHO * phi * th * nu0 * r["zeta"])
    # the paper's reading of X (∂lnχ/∂φ) written in MFIX's grouping
    rl = gd_spheres_mfix(phi, e, x_of_chi="log")
    close(GarzoDuftyDufour(dufour_form="log-derivative").value(phi, th, m, g), th * kappa0 * rl["mu"] / phi)


def test_dufour_forms_differ_only_through_x():
    phi, th, e = 0.3, 0.01, 0.8
    m, g = mat(e), CarnahanStarling()
    a = GarzoDuftyDufour(dufour_form="mfix").value(phi, th, m, g)
    b = GarzoDuftyDufour(dufour_form="log-derivative").value(phi, th, m, g)
    assert a != pytest.approx(b, rel=1e-3)
    assert GarzoDuftyDufour().dufour_form == "mfix" and GarzoDuftyDufour(2).dufour_form == "log-derivative"
    with pytest.raises(InputError, match="dufour_form"):
        GarzoDuftyDufour(2, "mfix")
    with pytest.raises(InputError, match="dufour_form"):
        GarzoDuftyDufour(3, "paper")


# ---------------------------------------------------------------- limits

@pytest.mark.parametrize("dim", [2, 3])
def test_dilute_elastic_limit_is_chapman_enskog(dim):
    th, m = 0.01, mat(1.0)
    g = CarnahanStarling() if dim == 3 else Henderson()
    eta0 = 5 / 96 * RHO * D * math.sqrt(PI * th) if dim == 3 else SP / 8 * RHO * D * math.sqrt(th)
    k0 = (15 / 4 if dim == 3 else 4.0) * eta0
    assert GarzoDuftyViscosity(dim).value(1e-12, th, m, g) == pytest.approx(eta0, rel=1e-9)
    assert GarzoDuftyConductivity(dim).value(1e-12, th, m, g) == pytest.approx(k0, rel=1e-9)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("phi", [0.1, 0.3, 0.5])
def test_elastic_limit_has_no_dufour_term_and_no_dissipation(dim, phi):
    g = CarnahanStarling() if dim == 3 else Henderson()
    for form in (("mfix", "log-derivative") if dim == 3 else ("log-derivative",)):
        assert GarzoDuftyDufour(dim, form).value(phi, 0.01, mat(1.0), g) == pytest.approx(0.0, abs=1e-15)
    assert GarzoDuftyDissipation(dim).value(phi, 0.01, mat(1.0), g) == 0.0


@pytest.mark.parametrize("phi", [0.1, 0.3, 0.5])
def test_spheres_tend_to_lun_as_e_to_1(phi):
    """At e = 1 GD (d = 3) is Lun et al. with α = 1; for e < 1 they differ at O(1 − e)."""
    g, th = CarnahanStarling(), 0.01
    for e in (1.0, 0.999, 0.99):
        m = mat(e)
        tol = 1e-12 if e == 1 else 40 * (1 - e)
        assert GarzoDuftyViscosity().value(phi, th, m, g) == pytest.approx(LunViscosity(alpha=1.0).value(phi, th, m, g), rel=tol)
        assert GarzoDuftyConductivity().value(phi, th, m, g) == pytest.approx(LunConductivity().value(phi, th, m, g), rel=tol)
        assert GarzoDuftyPressure().value(phi, th, m, g) == pytest.approx(LunPressure().value(phi, th, m, g), rel=1e-12)


# ---------------------------------------------------------------- the Dufour role of the bundle

@pytest.mark.parametrize("name", ["lun", "gidaspow", "syamlal", "hrenya-sinclair", "extended", "haff"])
def test_dufour_is_zero_without_one(name):
    c = closure(name)
    phi = 0.3 if name != "haff" else 0.4
    m = mat(0.8)
    assert c.dufour(phi, 0.01, m) == 0.0
    assert c.dufour_dphi(phi, 0.01, m) == 0.0 and c.dufour_dtheta(phi, 0.01, m) == 0.0
    assert np.all(c.dufour(np.array([0.1, phi]), 0.01, m) == 0.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_dufour_role_derivatives(dim):
    c, m = closure("garzo-dufty", dimension=dim), mat(0.8)
    for phi, th, _ in STATES:
        hp, ht = 1e-6 * phi, 1e-6 * th
        fd_phi = (c.dufour(phi + hp, th, m) - c.dufour(phi - hp, th, m)) / (2 * hp)
        fd_th = (c.dufour(phi, th + ht, m) - c.dufour(phi, th - ht, m)) / (2 * ht)
        assert c.dufour_dphi(phi, th, m) == pytest.approx(fd_phi, rel=1e-6)
        assert c.dufour_dtheta(phi, th, m) == pytest.approx(fd_th, rel=1e-6)
        close(c.dufour_dtheta(phi, th, m), 1.5 * c.dufour(phi, th, m) / th)


def test_dufour_option_through_the_registry():
    m = mat(0.8)
    a = closure("garzo-dufty", dufour_form="log-derivative").dufour(0.3, 0.01, m)
    close(a, GarzoDuftyDufour(dufour_form="log-derivative").value(0.3, 0.01, m, CarnahanStarling()))
    with pytest.raises(InputError, match="dufour_form"):
        closure("garzo-dufty", dimension=2, dufour_form="mfix")


# ---------------------------------------------------------------- the Enskog moments behind the c* terms

def _transfer_moments(d, alpha, source, n=1_500_000, seed=11):
    """Monte-Carlo ∫S·K[X] over Maxwellians (m = 1, T = 1/2), as R = R0 + a2 R1 in units of φχ.

    K is the Enskog collisional-transfer operator; X = T∂f0/∂T (``source="T"``, the κ_k
    source) or X = f0 (``source="n"``, the μ_k source); f0 = f_M(1 + a2 S2(c²)); normalised by
    nT²d(d+2)/(2m), the kinetic part of the ∇T source.
    """
    rng = np.random.default_rng(seed)
    v1 = rng.normal(0.0, math.sqrt(0.5), (n, d))
    v2 = rng.normal(0.0, math.sqrt(0.5), (n, d))
    s = rng.normal(size=(n, d))
    s /= np.linalg.norm(s, axis=1)[:, None]

    def heat(v):
        return ((v * v).sum(1) / 2 - (d + 2) / 4)[:, None] * v

    def h(w2):  # (s·g) s·[S(v1) − S(v1')], v1' = v1 − ½(1 + α)(s·g)s
        sg = (s * (v1 - w2)).sum(1)
        v1p = v1 - 0.5 * (1 + alpha) * sg[:, None] * s
        return sg * (s * (heat(v1) - heat(v1p))).sum(1)

    ahead = (s * (v1 - v2)).sum(1) > 0
    if source == "T":  # ∫X h = ½∫f0 V2·∇h, the directional derivative by a central difference
        q = 0.5 * (h(v2 * (1 + 1e-5)) - h(v2 * (1 - 1e-5))) / 2e-5 * ahead
    else:
        q = h(v2) * ahead

    def s2(x):
        return x**2 / 2 - (d + 2) / 2 * x + d * (d + 2) / 8

    w = s2((v1**2).sum(1)) + s2((v2**2).sum(1))
    area = 2 * math.pi ** (d / 2) / math.gamma(d / 2)
    pre = 2**d * math.gamma(d / 2 + 1) / math.pi ** (d / 2) * area * 8 / (d * (d + 2))  # n σ^d χ = φχ 2^dΓ(d/2+1)/π^(d/2)
    return (pre * q.mean(), pre * q.std() / math.sqrt(n), pre * (q * w).mean(), pre * (q * w).std() / math.sqrt(n))


@pytest.mark.parametrize("d", [2, 3])
def test_enskog_moments_of_the_conductivity_source(d):
    """R = A(1+α)²(2α − 1 + (1+α)a2), A = 3·2^(d−3)/(d+2): κ_k*'s numerator is 1 + 2a2 + φχR.

    At d = 3 this is MFIX's ½(1+p*)c* + ⅗φχ(1+e)²(… − 5c*/(3(1+e))) − c*; the old d = 2
    transcription had R1 smaller by ½(1+α) (3.0 vs 2.0 at α = 1 for disks).
    """
    alpha = 0.8
    a = 3 * 2 ** (d - 3) / (d + 2)
    r0, e0, r1, e1 = _transfer_moments(d, alpha, "T")
    assert r0 == pytest.approx(a * (1 + alpha) ** 2 * (2 * alpha - 1), abs=5 * e0)
    assert r1 == pytest.approx(a * (1 + alpha) ** 3, abs=5 * e1)
    if d == 2:
        old = a * (1 + alpha) ** 3 - 0.5 * (1 + alpha)
        assert abs(r1 - old) > 4 * e1
    # and the code's numerator is 1 + 2a2 + φχ(R0 + a2 R1) exactly
    phi, e = 0.3, alpha
    chi = henderson(phi) if d == 2 else cs(phi)
    r = reduced(phi, chi, e, d)
    num = r["kappa_k"] * (r["nu_kappa"] - 2 * r["zeta0"]) * d / (d - 1)
    a2 = r["c"] / 2
    assert num == pytest.approx(1 + 2 * a2 + phi * chi * a * (1 + e) ** 2 * (2 * e - 1 + (1 + e) * a2), rel=1e-12)


@pytest.mark.parametrize("d", [2, 3])
def test_enskog_moments_of_the_dufour_source(d):
    """R_B = (1+α)[−2A α(1−α) + a2(B_d − A α(1−α))], B_3 = 16/5 (MFIX), B_2 = 7/4."""
    alpha = 0.6
    a = 3 * 2 ** (d - 3) / (d + 2)
    b = {2: 7 / 4, 3: 16 / 5}[d]
    r0, e0, r1, e1 = _transfer_moments(d, alpha, "n")
    assert r0 == pytest.approx(-(1 + alpha) * 2 * a * alpha * (1 - alpha), abs=5 * e0)
    assert r1 == pytest.approx((1 + alpha) * (b - a * alpha * (1 - alpha)), abs=5 * e1)
