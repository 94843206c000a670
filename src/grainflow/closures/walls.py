r"""Wall laws for the granular phase: wall shear stress and the fluctuation energy given to the flow.

Sign conventions: ``shear_stress`` is the stress the wall exerts against the slip
velocity u_s ≥ 0 [Pa]; the momentum condition is μ ∂u/∂n = −τ_w with n the outward
normal (from the flow into the wall). ``energy_flux`` is the net flux of fluctuation
energy from the wall into the flow [W m⁻²], κ ∂Θ/∂n = energy_flux: slip work minus the
collisional loss. Arguments: (φ, Θ, u_s) at the wall, the :class:`~._common.Material`,
and the :class:`~.bundle.Closure` (for g0, p and μ).

Sources: MFIX ``model/calc_grbdry.f`` (``F_HW``: momentum) and ``model/bc_theta.f``
(``THETA_HW_CW``: energy; ``PHIP_JJ``: Li & Benyahia) and ``model/check_data/
check_bc_walls.f`` (default φ′_0); OpenFOAM ``kineticTheoryModels/derivedFvPatchFields/
JohnsonJacksonParticle{Slip,Theta}/*.C``; grainflow ``docs/model.md`` for Haff's [12]–[14].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..validate import Interval, real
from ._common import NON_NEGATIVE, UNIT, POSITIVE, check_material, number, plain, temperature

SQRT3 = math.sqrt(3.0)


def _slip(value):
    return number("slip_velocity", value, NON_NEGATIVE)


def _gap(closure):
    from .haff import HaffGap

    if not isinstance(closure.radial, HaffGap):
        raise InputError("closure", "a Haff closure (its radial role a HaffGap) for Haff's wall laws", closure.name)
    return closure.radial


@dataclass(frozen=True)
class HaffNoSlip:
    r"""Haff's wall: no slip (u = 0) and the collisional loss [12].

    Q_w = a ½ m v̄²(1 − e_w²) v̄/(d² s) with m = ρd³ (grainflow's convention), i.e. in (φ, Θ)
    Q_w = (a/2) ρ_p φ (1 − e_w²)(DΘ)^(3/2) d/s; energy_flux = −Q_w. Equated to the conducted
    flux this is Haff's [14], v̄ = (2rd/(a(1 − e_w²))) dv̄/dy.
    """

    wall_restitution: float = 1.0
    a: float = 1.0
    kind = "no-slip"

    def __post_init__(self):
        object.__setattr__(self, "wall_restitution", real("wall_restitution", self.wall_restitution, UNIT))
        object.__setattr__(self, "a", real("a", self.a, POSITIVE))

    def wall_loss(self, phi, theta, material, closure):
        """Q_w [W m⁻²]."""
        gap = _gap(closure)
        material = check_material(material)
        theta = temperature(theta)
        d_over_s = gap.g0(phi)
        D = gap.dimension
        return plain(0.5 * self.a * material.density * np.asarray(phi) * (1.0 - self.wall_restitution**2) * (D * np.asarray(theta)) ** 1.5 * d_over_s)

    def energy_flux(self, phi, theta, slip_velocity, material, closure):
        if np.any(np.asarray(_slip(slip_velocity)) != 0):
            raise InputError("slip_velocity", "0 at a no-slip wall", slip_velocity)
        return plain(-np.asarray(self.wall_loss(phi, theta, material, closure)))


@dataclass(frozen=True)
class HuiPartialSlip(HaffNoSlip):
    r"""Hui, Haff, Ungar & Jackson (1984) partial slip u_s = ℓ ∂u/∂y with Haff's wall loss [12].

    τ_w = μ u_s/ℓ (μ from the closure); energy_flux = τ_w u_s − Q_w (the slip work enters
    the flow, docs/model.md "Wall slip"). ℓ = ``slip_length_grains`` × d.
    :meth:`from_diffuse_fraction` takes ℓ/d = q(2 − f)/(2f) (Maxwell's averaging,
    docs/model.md; :func:`grainflow.model.slip_length_from_diffuse_fraction`) or, with ``maxwell=False``,
    q/f (no averaging, the older estimate).
    """

    slip_length_grains: float = 1.0
    kind = "partial-slip"

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, "slip_length_grains", real("slip_length_grains", self.slip_length_grains, POSITIVE))

    @classmethod
    def from_diffuse_fraction(cls, diffuse_fraction, q=1.0, maxwell=True, **kw):
        f = real("diffuse_fraction", diffuse_fraction, Interval(0.0, 1.0, lo_open=True))
        q = real("q", q, POSITIVE)
        return cls(slip_length_grains=q * (2.0 - f) / (2.0 * f) if maxwell else q / f, **kw)

    def shear_stress(self, phi, theta, slip_velocity, material, closure):
        material = check_material(material)
        mu = np.asarray(closure.viscosity(phi, theta, material))
        return plain(mu * np.asarray(_slip(slip_velocity)) / (self.slip_length_grains * material.diameter))

    def energy_flux(self, phi, theta, slip_velocity, material, closure):
        tau = np.asarray(self.shear_stress(phi, theta, slip_velocity, material, closure))
        return plain(tau * np.asarray(slip_velocity) - np.asarray(self.wall_loss(phi, theta, material, closure)))


def li_benyahia_default_phip0(k):
    """MFIX ``check_bc_walls.f``: the fitted φ′_0(k) (k ≤ 0.2: 0.09094568176225006 k)."""
    if k <= 0.2:
        return 0.09094568176225006 * k
    return (-0.0012596340709032689 + 0.10645510095633175 * k - 0.04281476447854031 * k**2
            + 0.009759402181229842 * k**3 - 0.0012508257938705263 * k**4
            + 0.00008369829630479206 * k**5 - 0.000002269550565981776 * k**6)


@dataclass(frozen=True)
class JohnsonJacksonWall:
    r"""Johnson & Jackson (1987) partial slip, as MFIX ``F_HW``/``THETA_HW_CW``.

    .. math::

        τ_w = \frac{π\sqrt3}{6}φ′\frac{φ}{φ_{max}}ρ_p g_0\sqrt{Θ}\,u_s,\qquad
        q_w = \frac{π\sqrt3}{6}φ′\frac{φ}{φ_{max}}ρ_p g_0\sqrt{Θ}\,u_s^2
              − \frac{π\sqrt3}{4}\frac{φ}{φ_{max}}(1 − e_w^2)ρ_p g_0 Θ^{3/2}.

    φ_max is the closure's (MFIX 1 − EP_STAR, OpenFOAM alphaMax). OpenFOAM's
    ``JohnsonJacksonParticleSlip`` is the same τ_w; its ``JohnsonJacksonParticleTheta``
    divides by ``kappa`` (which contains ρ_p) without a ρ_p in the numerator, i.e. its
    energy flux is this q_w/ρ_p — dimensionally inconsistent; MFIX's (with ρ_p) is used.

    ``variable_specularity=True``: Li & Benyahia (2012), MFIX ``PHIP_JJ``: with
    r = u_s/√(3Θ) and k = (7/2) μ_w (1 + e_w),
    φ′ = φ′_0 − (7√(6π) φ′_0²/(8k)) r for r ≤ 4k/(7√(6π) φ′_0), else φ′ = 2k/(7√(6π) r);
    φ′_0 defaults to MFIX's fit (:func:`li_benyahia_default_phip0`).
    """

    specularity: float = 0.5
    wall_restitution: float = 0.9
    variable_specularity: bool = False
    wall_friction: float = 0.3
    specularity_at_zero_slip: float | None = None
    kind = "stress"

    def __post_init__(self):
        s = object.__setattr__
        s(self, "specularity", real("specularity", self.specularity, UNIT))
        s(self, "wall_restitution", real("wall_restitution", self.wall_restitution, UNIT))
        if not isinstance(self.variable_specularity, (bool, np.bool_)):
            raise InputError("variable_specularity", "true or false", self.variable_specularity)
        s(self, "wall_friction", real("wall_friction", self.wall_friction, POSITIVE))
        if self.specularity_at_zero_slip is not None:
            s(self, "specularity_at_zero_slip", real("specularity_at_zero_slip", self.specularity_at_zero_slip, Interval(0.0, 1.0, lo_open=True)))

    def specularity_coefficient(self, theta, slip_velocity):
        """φ′ (constant, or Li & Benyahia's φ′(u_s/√(3Θ)))."""
        if not self.variable_specularity:
            return self.specularity
        k = 3.5 * self.wall_friction * (1.0 + self.wall_restitution)
        p0 = self.specularity_at_zero_slip if self.specularity_at_zero_slip is not None else li_benyahia_default_phip0(k)
        theta = np.asarray(temperature(theta), dtype=float)
        r = np.asarray(_slip(slip_velocity), dtype=float) / np.sqrt(3.0 * theta)
        c = math.sqrt(6.0 * math.pi)
        with np.errstate(divide="ignore"):
            return plain(np.where(r <= 4.0 * k / (7.0 * c * p0), p0 - 7.0 * c * p0**2 / (8.0 * k) * r, 2.0 * k / (7.0 * c * np.where(r > 0, r, 1.0))))

    def _base(self, phi, theta, material, closure):
        material = check_material(material)
        g0 = np.asarray(closure.g0(phi))
        return material, math.pi * SQRT3 * np.asarray(phi) / closure.radial.phi_max * material.density * g0 * np.sqrt(np.asarray(temperature(theta)))

    def shear_stress(self, phi, theta, slip_velocity, material, closure):
        material, base = self._base(phi, theta, material, closure)
        return plain(base / 6.0 * self.specularity_coefficient(theta, slip_velocity) * np.asarray(_slip(slip_velocity)))

    def energy_flux(self, phi, theta, slip_velocity, material, closure):
        material, base = self._base(phi, theta, material, closure)
        u = np.asarray(_slip(slip_velocity))
        work = base / 6.0 * self.specularity_coefficient(theta, slip_velocity) * u**2
        loss = base / 4.0 * (1.0 - self.wall_restitution**2) * np.asarray(theta)
        return plain(work - loss)

    def dshear_dslip(self, phi, theta, slip_velocity, material, closure):
        """∂τ_w/∂u_s (analytic for constant φ′)."""
        if self.variable_specularity:
            raise InputError("variable_specularity", "false for the analytic derivative", True)
        material, base = self._base(phi, theta, material, closure)
        return plain(base / 6.0 * self.specularity + 0.0 * np.asarray(_slip(slip_velocity)))


@dataclass(frozen=True)
class JenkinsLougeWall:
    r"""Jenkins & Louge (1997) flat, frictional wall in the sliding limit, as MFIX's ``JENKINS`` branch.

    τ_w = μ_w p (MFIX ``F_2 = tan_Phi_w*Ps/VSLIP`` times u_s), and
    q_w = (21/16) μ_w² (1 + e_w) √(3Θ) p − (3/8)(1 − e_w) √(3Θ) p
    (MFIX ``CW`` − ``HW`` Θ), p the closure's pressure (MFIX: Lun's).
    """

    wall_friction: float = 0.3
    wall_restitution: float = 0.9
    kind = "stress"

    def __post_init__(self):
        object.__setattr__(self, "wall_friction", real("wall_friction", self.wall_friction, POSITIVE))
        object.__setattr__(self, "wall_restitution", real("wall_restitution", self.wall_restitution, UNIT))

    def shear_stress(self, phi, theta, slip_velocity, material, closure):
        p = np.asarray(closure.pressure(phi, theta, material))
        u = np.asarray(_slip(slip_velocity))
        return plain(np.where(u > 0, self.wall_friction * p, 0.0))

    def energy_flux(self, phi, theta, slip_velocity, material, closure):
        _slip(slip_velocity)
        p = np.asarray(closure.pressure(phi, theta, material))
        root = np.sqrt(3.0 * np.asarray(temperature(theta)))
        mu, ew = self.wall_friction, self.wall_restitution
        return plain((21.0 / 16.0 * mu**2 * (1.0 + ew) - 3.0 / 8.0 * (1.0 - ew)) * root * p)


WALL_LAWS = {
    "haff": HaffNoSlip,
    "hui": HuiPartialSlip,
    "johnson-jackson": JohnsonJacksonWall,
    "jenkins-louge": JenkinsLougeWall,
}
