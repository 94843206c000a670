r"""Constitutive relations of Haff's kinetic grain-flow model (paper eqs. [4]-[8], [12]-[14]).

Plain functions of dimensional quantities (SI or any consistent units). The
constants :math:`t, q, r, a, b` are the paper's order-one dimensionless
constants (default 1).

Glossary (paper symbol -> name here)

=========  ==========================  =============================================
symbol     name                        meaning
=========  ==========================  =============================================
d          ``diameter``                grain diameter [m]
s          ``gap``                     mean surface-to-surface separation [m]
rho        ``density``                 bulk density of the granular fluid [kg m^-3]
v-bar      ``thermal_velocity``        fluctuation ("thermal") velocity [m s^-1]
epsilon    ``restitution``             grain-grain coefficient of restitution [-]
e_w        ``wall_restitution``        grain-wall coefficient of restitution [-]
gamma      ``inelasticity``            :math:`b(1-\epsilon^2)` [-]
=========  ==========================  =============================================
"""

from __future__ import annotations

import numpy as np


def pressure(diameter, density, thermal_velocity, gap, t=1.0):
    r"""Collisional pressure, eq. [4]: :math:`p = t\,d\,\rho\,\bar v^2 / s` [Pa]."""
    return t * diameter * density * thermal_velocity**2 / gap


def viscosity(diameter, density, thermal_velocity, gap, q=1.0):
    r"""Dynamic viscosity, eq. [5]: :math:`\eta = q\,d^2\rho\,\bar v / s` [Pa s]."""
    return q * diameter**2 * density * thermal_velocity / gap


def conductivity(diameter, thermal_velocity, gap, r=1.0):
    r"""Diffusivity of fluctuation energy, eq. [6]: :math:`\kappa = r\,d^2\bar v/s` [m^2 s^-1].

    It multiplies the gradient of the energy density :math:`\tfrac12\rho\bar v^2`
    in eq. [3], so its units are those of a diffusivity.
    """
    return r * diameter**2 * thermal_velocity / gap


def dissipation(density, thermal_velocity, gap, inelasticity):
    r"""Collisional dissipation rate per volume, eq. [7]: :math:`I = \gamma\rho\bar v^3/s` [W m^-3]."""
    return inelasticity * density * thermal_velocity**3 / gap


def inelasticity(restitution, b=1.0):
    r"""Inelasticity parameter :math:`\gamma = b(1-\epsilon^2)` [-] (0 for elastic grains)."""
    restitution = np.asarray(restitution, dtype=float)
    return b * (1.0 - restitution**2)


def density_from_gap(grain_mass, diameter, gap):
    r"""Bulk density, eq. [8]: :math:`\rho = m/(s+d)^3` [kg m^-3]."""
    return grain_mass / (gap + diameter) ** 3


def wall_energy_loss(grain_mass, diameter, thermal_velocity, gap, wall_restitution, a=1.0):
    r"""Energy absorbed by a wall per area and time, eq. [12] [W m^-2].

    .. math:: Q_w = a\,\tfrac12 m\bar v^2 (1-e_w^2)\,\frac{1}{d^2}\,\frac{\bar v}{s}

    (kinetic energy lost per collision times the collision rate per wall area).
    """
    return a * 0.5 * grain_mass * thermal_velocity**2 * (1.0 - wall_restitution**2) * thermal_velocity / (
        diameter**2 * gap
    )


def conducted_energy_flux(diameter, density, thermal_velocity, gap, thermal_velocity_gradient, r=1.0):
    r"""Fluctuation energy conducted towards a wall, eq. [13] [W m^-2].

    .. math:: Q = \kappa\,\frac{d}{dy}\left(\tfrac12\rho\bar v^2\right)
              = \kappa\rho\bar v\,\frac{d\bar v}{dy}

    with :math:`\rho` constant to leading order in :math:`s/d`.
    """
    kappa = conductivity(diameter, thermal_velocity, gap, r)
    return kappa * density * thermal_velocity * thermal_velocity_gradient


def wall_slip_length(diameter, wall_restitution, r=1.0, a=1.0):
    r"""Length :math:`\ell` of the wall condition [14], :math:`\bar v_0 = \ell\,(d\bar v/dy)_0` [m].

    Equating [12] and [13] with :math:`m = \rho d^3`:

    .. math:: \ell = \frac{2 r d}{a (1 - e_w^2)}

    Infinite for an adiabatic wall (:math:`e_w = 1`, then :math:`d\bar v/dy = 0`).
    """
    e2 = 1.0 - np.asarray(wall_restitution, dtype=float) ** 2
    with np.errstate(divide="ignore"):
        return np.where(e2 > 0, 2.0 * r * diameter / (a * np.where(e2 > 0, e2, 1.0)), np.inf)


def damping_length(diameter, inelasticity_, r=1.0):
    r"""Damping length of fluctuation energy, eq. [18]: :math:`\lambda = d\sqrt{r/\gamma}` [m].

    Infinite for elastic grains (:math:`\gamma = 0`).
    """
    g = np.asarray(inelasticity_, dtype=float)
    with np.errstate(divide="ignore"):
        return np.where(g > 0, diameter * np.sqrt(r) / np.sqrt(np.where(g > 0, g, 1.0)), np.inf)  # no overflow of r/g


def slip_length_from_diffuse_fraction(diffuse_fraction: float, q: float = 1.0) -> float:
    r"""Wall slip length in grain diameters, :math:`c/d = q(2 - f)/(2f)`, for a fraction f of diffuse wall collisions.

    Derivation in the spirit of Hui, Haff, Ungar & Jackson (1984) and of [12]-[14]
    (docs/model.md, "The slip length from a diffuse fraction"): grains next to the wall
    hit it :math:`\bar v/s` times per unit time, with areal number density :math:`1/d^2`
    and mass :math:`m = \rho d^3`. A specular collision keeps the tangential momentum; a
    diffuse one (fraction f) re-emits the grain with none. Incident grains with the mean
    tangential velocity :math:`u_i` leave with :math:`(1 - f)u_i`, so the wall stress is
    :math:`f\rho d\bar v u_i/s`; the slip velocity is the mean of the incident and
    reflected streams (Maxwell's averaging), :math:`u_0 = (1 - f/2)u_i`. Equating the
    stress to :math:`\eta\,du/dy = q d^2\rho\bar v/s\;du/dy` of [5] gives
    :math:`u_0 = q d\,(2 - f)/(2f)\,du/dy`: Maxwell's slip coefficient (2 − f)/f with
    Haff's collision length q d/2 in place of the mean free path; both :math:`\bar v` and
    s cancel, as they do in [14]. The collision rate carries an order-one prefactor (like
    the constant a of [12]) that the slip length absorbs: the formula fixes the dependence
    on f and the order of magnitude.

    Parameters
    ----------
    diffuse_fraction : float
        f in (0, 1]; f = 1 (fully rough wall) gives c = q d/2; f -> 0 (smooth wall) gives
        unbounded slip (c/d ~ q/f), for which no steady state exists.
    q : float
        Viscosity constant of [5].
    """
    from .errors import InputError

    f = float(diffuse_fraction)
    if not 0 < f <= 1:
        raise InputError("diffuse_fraction", "in (0, 1]", diffuse_fraction)
    if not q > 0:
        raise InputError("q", "in (0, inf)", q)
    return q * (2.0 - f) / (2.0 * f)
