r"""An independent reference solver for :mod:`grainflow.steady.kinetic`: the same channel by ``solve_bvp``.

:func:`~grainflow.steady.kinetic.solve_kinetic` collocates the balances on one Chebyshev
domain and solves them by Newton's method. This module solves the *same* equations by another
method, to check it: the balances are written as a first-order system of ODEs in Y = y/h and
handed to :func:`scipy.integrate.solve_bvp` (4th-order Lobatto IIIA collocation on an adaptive
mesh, with the residual control of Kierzenka & Shampine). The two share only the closures and
the wall laws (called here through their public SI methods, scaled here) and
:class:`~grainflow.steady.kinetic.KineticProblem`; the discretisation, the unknowns, the
treatment of the pressure balance, the start and the Newton iteration are all different.

Units (as kinetic.py): stresses in ρ_b g h, velocities in √(g h), Θ in g h, lengths in h,
energy fluxes in ρ_b (g h)^{3/2}, ρ_b = ``problem.bulk_density``.

The system, on 0 ≤ Y ≤ 1, with the state (z, F, τ, u, m, Q) and one unknown parameter
π = ln P:

.. math::

    z' &= F / K(φ, Θ)            && z = \ln Θ,\ F = κΘ' + μ_φ φ'\ \text{(the heat flux into −y)}\\
    F' &= Γ − μ\dot γ^2          && \text{fluctuation energy: the kinetic stress's work heats}\\
    τ' &= −r φ                  && \text{axial momentum},\ r = ρ_p/ρ_b\ (−r φ_{max}\ \text{at leading order})\\
    u' &= \dot γ(τ, φ, Θ)        && \text{the shear rate}\\
    m' &= φ                     && \text{the mass below Y}\\
    Q' &= u                     && \text{the discharge below Y}

where φ(Y) is not a state: at every point it is the root of the transverse momentum balance
p(φ, Θ) + p_f(φ) = P (p increases with φ, so the root is unique; it is found by a safeguarded
Newton iteration in w = ln(φ/(φ_max − φ)), where ln p is close to linear at both ends), and
μ, κ, Γ, μ_φ are the closure's at (φ, Θ). P is uniform, so φ' = (∂φ/∂z)_P z' and the heat
flux is K z' with K = κΘ + μ_φ (∂φ/∂z)_P, (∂φ/∂z)_P = −Θ ∂p/∂Θ / (∂p/∂φ + dp_f/dφ): the
Dufour flux μ_φ φ' of Garzó–Dufty (zero for the other closures) enters only through K. The
stress is τ = μγ̇ + τ_f with the frictional model's simple-shear stress τ_f = Y(φ) sign γ̇ +
μ_f(φ) γ̇ (Y = 0: OpenFOAM's Johnson–Jackson viscosity; μ_f = 0: a Coulomb yield, Schaeffer's),
so γ̇ = sign(τ) max(|τ| − Y, 0)/(μ + μ_f), and only the kinetic part μγ̇² heats the
fluctuations (the frictional work is heat). Seven boundary conditions close the six states
and π:

.. math::

    m(0) = 0,\quad m(1) = φ̄,\quad Q(0) = 0,\quad
    F(0) + q_{w0} = 0,\quad F(1) − q_{w1} = 0,\\
    τ(0) = τ_{w0}(u(0))\ \text{or}\ u(0) = 0\ \text{(no slip)},\quad
    −τ(1) = τ_{w1}(u(1))\ \text{or}\ u(1) = 0,

the wall laws evaluated at the wall's (φ, Θ) and the slip |u| with the stress given the sign
of the slip. The Jacobians (of the ODE right-hand side and of the boundary conditions) are
analytic — the closures' ∂/∂φ and ∂/∂Θ with ∂φ/∂z and ∂φ/∂π from the implicit pressure
balance, the wall laws' analytic derivatives — except the derivatives of the Dufour part of
K, which needs second derivatives of p and is differenced centrally (the Jacobian steers
Newton only; the solution does not depend on it).

These are the equations :func:`~grainflow.steady.kinetic.solve_kinetic` solves since its
frictional-stress and Dufour-flux revision (its module docstring's list of balances predates
those two terms; its code and docs/model.md have them).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_bvp

from ..closures.bundle import ZeroCoefficient
from ..closures.frictional import NoFriction
from ..errors import InputError, SolverError
from ..validate import Interval, integer, real
from .kinetic import KineticProblem, KineticSolution, continue_in_width

__all__ = ["KineticBVPSolution", "solve_kinetic_bvp"]

# state components
Z, FLUX, TAU, U, MASS, DISCHARGE = range(6)
N_STATES = 6

#: the logit w = ln(φ/(φ_max − φ)) of the pressure balance is kept in [W_LOW, W_HIGH]:
#: φ ≥ 4e-18 φ_max and φ_max − φ ≥ 9e-14 φ_max, so φ never rounds to 0 or to φ_max
W_LOW, W_HIGH = -40.0, 30.0


# ---------------------------------------------------------------------------------------------
# Result
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class KineticBVPSolution:
    r"""The solution of a :class:`~grainflow.steady.kinetic.KineticProblem` by ``solve_bvp`` (dimensionless).

    Names as :class:`~grainflow.steady.kinetic.KineticSolution` where they mean the same.

    Attributes
    ----------
    problem : KineticProblem
    y : ndarray
        The final mesh of ``solve_bvp`` (Y = y/h).
    solid_fraction, granular_temperature, flow_velocity, shear_stress, energy_flux : ndarray
        φ, Θ/(gh), u/√(gh), τ/(ρ_b g h) and F = κΘ' /(ρ_b (gh)^{3/2}) on ``y``.
    pressure : float
        P/(ρ_b g h), kinetic + frictional.
    wall_stress, wall_stress_right : float
        τ(0) and −τ(1).
    wall_slip_velocity, wall_slip_velocity_right : float
        u(0) and u(1).
    centre_flow_velocity : float
        u(1/2).
    mean_flow_velocity : float
        ∫₀¹ u dY (the state Q at Y = 1).
    status : int
        ``solve_bvp``'s status (0: converged).
    message : str
        ``solve_bvp``'s message.
    iterations : int
        ``solve_bvp``'s Newton iterations (``niter``).
    max_rms_residual : float
        The largest of ``solve_bvp``'s relative RMS collocation residuals over the mesh intervals.
    continuation_steps : int
        ``solve_bvp`` runs of the continuation in the channel width (0: solved directly).
    """

    problem: KineticProblem
    y: np.ndarray
    solid_fraction: np.ndarray
    granular_temperature: np.ndarray
    flow_velocity: np.ndarray
    shear_stress: np.ndarray
    energy_flux: np.ndarray
    pressure: float
    wall_stress: float
    wall_stress_right: float
    wall_slip_velocity: float
    wall_slip_velocity_right: float
    centre_flow_velocity: float
    mean_flow_velocity: float
    status: int
    message: str
    iterations: int
    max_rms_residual: float
    continuation_steps: int = 0
    _interpolant: object = field(default=None, repr=False)

    @property
    def nodes(self) -> int:
        """Points of the final mesh."""
        return int(self.y.size)

    def evaluate(self, y, name):
        """``flow_velocity``, ``shear_stress``, ``granular_temperature`` or ``energy_flux`` at other Y
        (``solve_bvp``'s C¹ cubic interpolant)."""
        component = {"log_granular_temperature": Z, "energy_flux": FLUX, "shear_stress": TAU,
                     "flow_velocity": U}
        states = self._interpolant(np.asarray(y, dtype=float))
        if name == "granular_temperature":
            return np.exp(states[Z])
        if name not in component:
            raise InputError("name", "one of granular_temperature, " + ", ".join(component), name)
        return states[component[name]]


# ---------------------------------------------------------------------------------------------
# The problem in the solver's units
# ---------------------------------------------------------------------------------------------
def _units(problem: KineticProblem) -> dict:
    """The SI size of each dimensionless unit of ``problem``."""
    g, h, rho = problem.gravity, problem.channel_width, problem.bulk_density
    return {"theta": g * h, "stress": rho * g * h, "transport": rho * h * math.sqrt(g * h),
            "dissipation": rho * g * math.sqrt(g * h), "flux": rho * (g * h) ** 1.5, "velocity": math.sqrt(g * h)}


class _Channel:
    """The closure, pressure balance, stress law and wall laws of one problem, in the solver's units."""

    def __init__(self, problem: KineticProblem):
        self.problem = problem
        self.closure = problem.closure
        self.material = problem.material
        self.units = _units(problem)
        self.phi_max = problem.closure.phi_max
        self.rho_ratio = problem.material.density / problem.bulk_density  # φ in units of ρ_b/ρ_p
        self.walls = problem.walls
        self.slips = tuple(w.kind == "slip" for w in self.walls)
        self.has_dufour = not isinstance(problem.closure.dufour_model, ZeroCoefficient)
        self.has_friction = not isinstance(problem.closure.frictional, NoFriction)
        # the last converged logit on a mesh: the start of the next pressure-balance solve
        self._last_x = None
        self._last_w = None

    # ---- closure ----------------------------------------------------------------------------
    def coefficients(self, phi, theta):
        """p, p_f, μ, κ, Γ, μ_φ and their ∂/∂φ, ∂/∂Θ̂ at (φ, Θ̂), scaled (keys as ``"viscosity_phi"``),
        and the frictional stress's yield Y and viscosity μ_f with their ∂/∂φ."""
        c, mat, un = self.closure, self.material, self.units
        th = theta * un["theta"]
        out = {}
        roles = [("pressure", un["stress"]), ("viscosity", un["transport"]),
                 ("conductivity", un["transport"]), ("dissipation", un["dissipation"])]
        if self.has_dufour:  # μ_φ: flux per unit gradient of φ in y, so in units of the flux × h
            roles.append(("dufour", un["flux"] * self.problem.channel_width))
        for role, unit in roles:
            out[role] = np.asarray(getattr(c, role)(phi, th, mat), dtype=float) / unit
            out[role + "_phi"] = np.asarray(getattr(c, role + "_dphi")(phi, th, mat), dtype=float) / unit
            out[role + "_theta"] = np.asarray(getattr(c, role + "_dtheta")(phi, th, mat), dtype=float) \
                * (un["theta"] / unit)
        out["frictional"] = np.asarray(c.frictional_pressure(phi), dtype=float) / un["stress"]
        out["frictional_phi"] = np.asarray(c.frictional_pressure_dphi(phi), dtype=float) / un["stress"]
        if self.has_friction:
            out.update(self._frictional_stress(phi))
        return out

    def _frictional_stress(self, phi):
        r"""Y, μ_f and their ∂/∂φ (scaled) of the simple-shear stress τ_f = Y sign γ̇ + μ_f γ̇.

        From the frictional model's own ``shear_stress``/``_dphi``/``_drate`` at γ̇ = 1 and 2 s⁻¹:
        for γ̇ > 0 the stress is affine in γ̇ (OpenFOAM's Johnson–Jackson: Y = 0; a Coulomb yield:
        μ_f = 0), so μ_f = ∂τ_f/∂γ̇, Y = τ_f(1) − μ_f, and the two ∂/∂φ separate the parts.
        """
        f, un = self.closure.frictional, self.units
        one, two = np.ones_like(phi), 2.0 * np.ones_like(phi)
        stress_one = np.asarray(f.shear_stress(phi, one), dtype=float)
        visc = np.asarray(f.shear_stress_drate(phi, one), dtype=float)
        dphi_one = np.asarray(f.shear_stress_dphi(phi, one), dtype=float)
        dphi_two = np.asarray(f.shear_stress_dphi(phi, two), dtype=float)
        stress_two = np.asarray(f.shear_stress(phi, two), dtype=float)
        if not np.allclose(stress_two - stress_one, visc, rtol=1e-9, atol=1e-12 * np.max(np.abs(stress_one) + 1.0)):
            raise InputError("frictional", "a frictional stress affine in the shear rate (Y sign γ̇ + μ_f γ̇)",
                             type(f).__name__)
        # γ̇ = 1 s⁻¹ is √(g/h) … in the solver's units; μ_f in ρ_b h √(gh), Y in ρ_b g h
        return {"yield": (stress_one - visc) / un["stress"], "yield_phi": (2.0 * dphi_one - dphi_two) / un["stress"],
                "frictional_viscosity": visc / un["transport"],
                "frictional_viscosity_phi": (dphi_two - dphi_one) / un["transport"]}

    def shear_rate(self, tau, co):
        """γ̇ from τ = μγ̇ + Y sign γ̇ + μ_f γ̇, with ∂γ̇/∂τ, ∂γ̇/∂φ, ∂γ̇/∂Θ̂ (zero where |τ| ≤ Y: a plug)."""
        mu = co["viscosity"]
        if not self.has_friction:
            rate = tau / mu
            return rate, 1.0 / mu, -rate * co["viscosity_phi"] / mu, -rate * co["viscosity_theta"] / mu
        visc = mu + co["frictional_viscosity"]
        excess = np.abs(tau) - co["yield"]
        moving = excess > 0
        sign = np.sign(tau)
        rate = np.where(moving, sign * excess, 0.0) / visc
        rate_tau = np.where(moving, 1.0, 0.0) / visc
        rate_phi = (np.where(moving, -sign * co["yield_phi"], 0.0)
                    - rate * (co["viscosity_phi"] + co["frictional_viscosity_phi"])) / visc
        rate_theta = -rate * co["viscosity_theta"] / visc
        return rate, rate_tau, rate_phi, rate_theta

    def _total_pressure(self, phi, theta):
        th = theta * self.units["theta"]
        c, mat, unit = self.closure, self.material, self.units["stress"]
        total = (np.asarray(c.pressure(phi, th, mat), dtype=float) + np.asarray(c.frictional_pressure(phi), dtype=float))
        slope = (np.asarray(c.pressure_dphi(phi, th, mat), dtype=float)
                 + np.asarray(c.frictional_pressure_dphi(phi), dtype=float))
        return total / unit, slope / unit

    def _phi_of_logit(self, w):
        return self.phi_max / (1.0 + np.exp(-w))

    def solid_fraction(self, theta, pressure, start=None, strict=True):
        r"""φ with p(φ, Θ̂) + p_f(φ) = P at every point: safeguarded Newton in w = ln(φ/(φ_max − φ)).

        The residual is ln(p + p_f) − ln P: for φ → 0, p ∝ φ and w ≈ ln φ; for φ → φ_max,
        p ∝ g0 ∝ 1/(φ_max − φ) and w ≈ −ln(1 − φ/φ_max); so it is nearly linear in w at both
        ends and Newton converges from far away. A bracket [lo, hi] on every point is kept
        from the signs of the residual, and a Newton step that leaves it is replaced by
        bisection, so the iteration converges whatever the start.

        Where no φ balances P (a closure whose p stays finite as φ → 0, Haff's gap law, at a
        trial state of ``solve_bvp`` with too small a P or too hot a Θ), ``strict=False``
        returns the end of the range the bracket closed on, a state that keeps ``solve_bvp``'s
        residuals finite and large so that its Newton iteration steps away; ``strict=True``
        raises.
        """
        theta = np.asarray(theta, dtype=float)
        log_p = math.log(pressure)
        if start is None:
            w = np.full(theta.shape, math.log(self.problem.mean_solid_fraction
                                              / (self.phi_max - self.problem.mean_solid_fraction)))
        else:
            w = np.clip(np.asarray(start, dtype=float), W_LOW, W_HIGH)
        lo = np.full(theta.shape, W_LOW)
        hi = np.full(theta.shape, W_HIGH)
        done = np.zeros(theta.shape, dtype=bool)
        previous = np.full(theta.shape, np.inf)  # |residual| one iteration back
        for _ in range(200):
            phi = self._phi_of_logit(w)
            total, slope = self._total_pressure(phi, theta)
            with np.errstate(divide="ignore", invalid="ignore"):
                f = np.log(total) - log_p
                dphi_dw = phi * (1.0 - phi / self.phi_max)
                w_new = w - f / (slope / total * dphi_dw)
            # a point is done at the round-off of ln p (a few ulps), or when Newton no longer moves it;
            # further steps would only bounce between neighbouring floats
            done |= np.abs(f) <= 4e-15 * np.maximum(1.0, abs(log_p))
            below = f < 0
            lo = np.where(below, np.maximum(lo, w), lo)
            hi = np.where(below, hi, np.minimum(hi, w))
            # bisect where Newton leaves the bracket, or where the last step did not halve the residual:
            # across a kink of p_f (the δ_min cap of Johnson–Jackson's) Newton can cycle between two sides
            slow = np.abs(f) > 0.5 * previous
            previous = np.abs(f)
            outside = ~np.isfinite(w_new) | (w_new <= lo) | (w_new >= hi) | slow
            w_new = np.where(outside, 0.5 * (lo + hi), w_new)
            w_new = np.where(done, w, w_new)
            done |= np.abs(w_new - w) <= 1e-14 * np.maximum(1.0, np.abs(w))
            w = w_new
            if np.all(done):
                break
        phi = self._phi_of_logit(w)
        total, _ = self._total_pressure(phi, theta)
        with np.errstate(divide="ignore", invalid="ignore"):
            miss = np.abs(np.log(total) - log_p)
        if strict and not np.all(miss < 1e-10):
            k = int(np.nanargmax(np.where(np.isfinite(miss), miss, np.inf)))
            raise _OutOfRange(f"no solid fraction balances the pressure P = {pressure:.4g} at Θ = {theta.flat[k]:.4g} "
                              f"(ln p misses by {miss.flat[k]:.1e})")
        return phi, w

    def solid_fraction_on_mesh(self, x, theta, pressure):
        """:meth:`solid_fraction` at the mesh points x, started from the last solve interpolated to x."""
        start = None if self._last_x is None else np.interp(x, self._last_x, self._last_w)
        phi, w = self.solid_fraction(theta, pressure, start, strict=False)
        if x.size > 2:
            self._last_x, self._last_w = x.copy(), w
        return phi

    def _dufour_part(self, phi, theta):
        """μ_φ (∂φ/∂z)_P, the Dufour part of K, at (φ, Θ̂) taken as independent."""
        th = theta * self.units["theta"]
        c, mat, un = self.closure, self.material, self.units
        dufour = np.asarray(c.dufour(phi, th, mat), dtype=float) / (un["flux"] * self.problem.channel_width)
        p_theta = np.asarray(c.pressure_dtheta(phi, th, mat), dtype=float) * un["theta"] / un["stress"]
        slope = (np.asarray(c.pressure_dphi(phi, th, mat), dtype=float)
                 + np.asarray(c.frictional_pressure_dphi(phi), dtype=float)) / un["stress"]
        return -dufour * p_theta * theta / slope

    def local(self, x, s, params, jacobian=False):
        """Everything the right-hand side needs at the points x of the states s (a dict).

        φ, Θ̂, P, the coefficients ``co``, ∂φ/∂z and ∂φ/∂π (implicit differentiation of
        p(φ, Θ) + p_f(φ) = P), the heat-flux factor K with ∂K/∂z, ∂K/∂π, and the shear rate γ̇
        with its partial derivatives.
        """
        theta = np.exp(s[Z])
        pressure = math.exp(params[0])
        phi = self.solid_fraction_on_mesh(x, theta, pressure)
        co = self.coefficients(phi, theta)
        slope = co["pressure_phi"] + co["frictional_phi"]
        phi_z = -co["pressure_theta"] * theta / slope
        phi_pi = pressure / slope
        kap = co["conductivity"]
        out = {"phi": phi, "theta": theta, "pressure": pressure, "co": co, "phi_z": phi_z, "phi_pi": phi_pi}
        big_k = kap * theta
        if self.has_dufour:
            big_k = big_k + co["dufour"] * phi_z
        out["K"] = big_k
        out["rate"] = self.shear_rate(s[TAU], co)
        if jacobian:
            k_phi = co["conductivity_phi"] * theta
            k_theta = co["conductivity_theta"] * theta + kap
            if self.has_dufour:  # central differences of μ_φ (∂φ/∂z)_P in φ and Θ̂
                h_phi = 1e-6 * np.minimum(phi, self.phi_max - phi)
                h_theta = 1e-6 * theta
                k_phi = k_phi + (self._dufour_part(phi + h_phi, theta) - self._dufour_part(phi - h_phi, theta)) / (2 * h_phi)
                k_theta = k_theta + (self._dufour_part(phi, theta + h_theta)
                                     - self._dufour_part(phi, theta - h_theta)) / (2 * h_theta)
            out["K_z"] = k_theta * theta + k_phi * phi_z
            out["K_pi"] = k_phi * phi_pi
        return out

    # ---- walls ------------------------------------------------------------------------------
    def wall(self, side, phi, theta, slip):
        """Scaled (τ_w, q_w) at one wall and their ∂/∂φ, ∂/∂Θ̂, ∂/∂u (u the signed slip).

        The laws take the slip speed |u|; the stress is given the sign of u (a wall opposes the
        slip either way) and q_w is even in u. A no-slip wall's law gets u = 0 (its condition
        is u = 0; its loss does not depend on u).
        """
        law, un, slips = self.walls[side], self.units, self.slips[side]
        speed = abs(slip) if slips else 0.0
        sign = math.copysign(1.0, slip) if slips and slip != 0 else 0.0
        th, us = theta * un["theta"], speed * un["velocity"]
        lin = law.linearization(phi, th, us, self.material, self.closure)
        q = float(lin["energy_flux"]) / un["flux"]
        dq = np.array([float(lin["energy_flux_dphi"]), float(lin["energy_flux_dtheta"]) * un["theta"],
                       float(lin["energy_flux_dslip"]) * un["velocity"] * sign]) / un["flux"]
        if not slips:
            return 0.0, np.zeros(3), q, dq
        tau = sign * float(lin["shear_stress"]) / un["stress"]
        dtau = np.array([sign * float(lin["shear_stress_dphi"]), sign * float(lin["shear_stress_dtheta"]) * un["theta"],
                         float(lin["shear_stress_dslip"]) * un["velocity"]]) / un["stress"]
        return tau, dtau, q, dq


class _OutOfRange(ArithmeticError):
    """A trial state the pressure balance or a closure cannot take."""


# ---------------------------------------------------------------------------------------------
# The ODE system and its boundary conditions
# ---------------------------------------------------------------------------------------------
def _system(ch: _Channel):
    """fun, fun_jac, bc, bc_jac for ``solve_bvp``."""
    problem = ch.problem
    r = ch.rho_ratio
    weight_density = r * ch.phi_max if problem.leading_order else None  # leading order: τ' = −r φ_max
    phibar = problem.mean_solid_fraction

    def fun(x, s, params):
        loc = ch.local(x, s, params)
        co, phi = loc["co"], loc["phi"]
        rate = loc["rate"][0]
        out = np.empty_like(s)
        out[Z] = s[FLUX] / loc["K"]
        out[FLUX] = co["dissipation"] - co["viscosity"] * rate**2
        out[TAU] = -weight_density if weight_density is not None else -r * phi
        out[U] = rate
        out[MASS] = phi
        out[DISCHARGE] = s[U]
        return out

    def fun_jac(x, s, params):
        loc = ch.local(x, s, params, jacobian=True)
        co, theta, phi_z, phi_pi = loc["co"], loc["theta"], loc["phi_z"], loc["phi_pi"]
        rate, rate_tau, rate_phi, rate_theta = loc["rate"]
        mu, big_k = co["viscosity"], loc["K"]

        def d_z(name):  # ∂/∂z at fixed π (through Θ and φ)
            return co[name + "_theta"] * theta + co[name + "_phi"] * phi_z

        def d_pi(name):  # ∂/∂π at fixed z (through φ)
            return co[name + "_phi"] * phi_pi

        m = x.size
        jac = np.zeros((N_STATES, N_STATES, m))
        jac_p = np.zeros((N_STATES, 1, m))
        dz = s[FLUX] / big_k
        jac[Z, Z] = -dz * loc["K_z"] / big_k
        jac[Z, FLUX] = 1.0 / big_k
        jac_p[Z, 0] = -dz * loc["K_pi"] / big_k
        # heating μγ̇²
        rate_z = rate_theta * theta + rate_phi * phi_z
        rate_pi = rate_phi * phi_pi
        jac[FLUX, Z] = d_z("dissipation") - (d_z("viscosity") * rate**2 + 2.0 * mu * rate * rate_z)
        jac[FLUX, TAU] = -2.0 * mu * rate * rate_tau
        jac_p[FLUX, 0] = d_pi("dissipation") - (d_pi("viscosity") * rate**2 + 2.0 * mu * rate * rate_pi)
        if weight_density is None:
            jac[TAU, Z] = -r * phi_z
            jac_p[TAU, 0] = -r * phi_pi
        jac[U, Z] = rate_z
        jac[U, TAU] = rate_tau
        jac_p[U, 0] = rate_pi
        jac[MASS, Z] = phi_z
        jac_p[MASS, 0] = phi_pi
        jac[DISCHARGE, U] = 1.0
        return jac, jac_p

    def ends(sa, sb, params):
        """The wall states: (φ, Θ̂, ∂φ/∂z, ∂φ/∂π) at Y = 0 and Y = 1."""
        loc = ch.local(np.array([0.0, 1.0]), np.stack([sa, sb], axis=1), params)
        return loc["phi"], loc["theta"], loc["phi_z"], loc["phi_pi"]

    def bc(sa, sb, params):
        phi, theta, _, _ = ends(sa, sb, params)
        tw0, _, qw0, _ = ch.wall(0, phi[0], theta[0], sa[U])
        tw1, _, qw1, _ = ch.wall(1, phi[1], theta[1], sb[U])
        return np.array([
            sa[MASS],
            sb[MASS] - phibar,
            sa[DISCHARGE],
            sa[FLUX] + qw0,
            sb[FLUX] - qw1,
            sa[TAU] - tw0 if ch.slips[0] else sa[U],
            -sb[TAU] - tw1 if ch.slips[1] else sb[U],
        ])

    def bc_jac(sa, sb, params):
        phi, theta, phi_z, phi_pi = ends(sa, sb, params)
        ja = np.zeros((7, N_STATES))
        jb = np.zeros((7, N_STATES))
        jp = np.zeros((7, 1))
        ja[0, MASS] = 1.0
        jb[1, MASS] = 1.0
        ja[2, DISCHARGE] = 1.0
        for k, (jac, s, sign, row_q, row_t) in enumerate(((ja, sa, 1.0, 3, 5), (jb, sb, -1.0, 4, 6))):
            _, dtau, _, dq = ch.wall(k, phi[k], theta[k], s[U])
            # rows F(0) + q_w0 and F(1) − q_w1: sign × q_w
            jac[row_q, FLUX] = 1.0
            jac[row_q, Z] = sign * (dq[0] * phi_z[k] + dq[1] * theta[k])
            jac[row_q, U] = sign * dq[2]
            jp[row_q, 0] = sign * dq[0] * phi_pi[k]
            if ch.slips[k]:  # rows τ(0) − τ_w0 and −τ(1) − τ_w1
                jac[row_t, TAU] = sign
                jac[row_t, Z] = -(dtau[0] * phi_z[k] + dtau[1] * theta[k])
                jac[row_t, U] = -dtau[2]
                jp[row_t, 0] = -dtau[0] * phi_pi[k]
            else:
                jac[row_t, U] = 1.0
        return ja, jb, jp

    return fun, fun_jac, bc, bc_jac


# ---------------------------------------------------------------------------------------------
# Starts
# ---------------------------------------------------------------------------------------------
def _mesh(nodes: int):
    """Chebyshev–Lobatto points on [0, 1]: the walls' boundary layers get the finer spacing."""
    return 0.5 * (1.0 - np.cos(np.pi * np.arange(nodes) / (nodes - 1)))


def _cold_start(ch: _Channel, x):
    """Uniform φ = φ̄ and the uniform Θ that balances shear heating and the sinks overall (as kinetic.py)."""
    p = ch.problem
    phibar = p.mean_solid_fraction
    weight = ch.rho_ratio * (ch.phi_max if p.leading_order else phibar)  # the weight, 1 unless at leading order
    tau = weight * (0.5 - x)
    phi = np.full(x.size, phibar)
    one = ch.coefficients(phi, np.ones(x.size))
    # ∫τ²/μ ∝ Θ^(-1/2) and the sinks (∫Γ, the walls' losses) ∝ Θ^(3/2): Θ² = heating/sinks at Θ̂ = 1
    heat = weight**2 / 12.0 / float(one["viscosity"][0])
    sink = float(one["dissipation"][0])
    for side in (0, 1):
        _, _, q, _ = ch.wall(side, phibar, 1.0, 0.0)
        sink += max(-q, 0.0)
    theta = math.sqrt(heat / sink) if sink > 0 else 1.0
    co = ch.coefficients(phi, np.full(x.size, theta))
    mu = float(co["viscosity"][0])
    s = np.zeros((N_STATES, x.size))
    s[Z] = math.log(theta)
    s[TAU] = tau
    s[U] = weight / mu * 0.5 * x * (1.0 - x)
    s[MASS] = phibar * x
    s[DISCHARGE] = weight / mu * (x**2 / 4.0 - x**3 / 6.0)
    pressure = float(co["pressure"][0] + co["frictional"][0])
    return s, math.log(pressure)


def _warm_start(ch: _Channel, start: KineticSolution, x):
    """The states of a solve_kinetic solution at x, converted to this problem's units.

    ``start`` may belong to a neighbouring problem (another φ̄, another width): its profiles
    are taken as functions of Y, in SI, then scaled by this problem's units; the flux
    F = K z' from this closure at the start's (φ, Θ).
    """
    mine, theirs = ch.units, _units(start.problem)
    stress = theirs["stress"] / mine["stress"]
    velocity = theirs["velocity"] / mine["velocity"]
    # the start's own interpolant: Chebyshev on each piece of its mesh (its profiles may have
    # kinks at the breakpoints), its integrals by the mesh's cumulative quadrature
    mesh = start.mesh

    def at(values):
        return mesh.evaluate(values, x)

    ln_theta = np.log(start.granular_temperature)
    z = at(ln_theta) + math.log(theirs["theta"] / mine["theta"])
    dz = at(mesh.dmat @ ln_theta)  # dz/dY (the profile keeps its shape in Y)
    phi = np.clip(at(start.solid_fraction), 1e-12 * ch.phi_max, ch.phi_max * (1.0 - 1e-12))
    theta = np.exp(z)
    co = ch.coefficients(phi, theta)
    big_k = co["conductivity"] * theta
    if ch.has_dufour:  # K = κΘ + μ_φ (∂φ/∂z)_P
        big_k = big_k - co["dufour"] * co["pressure_theta"] * theta / (co["pressure_phi"] + co["frictional_phi"])
    s = np.zeros((N_STATES, x.size))
    s[Z] = z
    s[FLUX] = big_k * dz
    s[TAU] = at(start.shear_stress * stress)
    s[U] = at(start.flow_velocity * velocity)
    s[MASS] = at(mesh.imat @ start.solid_fraction)
    s[DISCHARGE] = at(mesh.imat @ (start.flow_velocity * velocity))
    return s, math.log(start.pressure * stress)


def _bvp_start(ch: _Channel, start: KineticBVPSolution, x):
    """The states of a solve_kinetic_bvp solution at x, converted to this problem's units (as :func:`_warm_start`)."""
    mine, theirs = ch.units, _units(start.problem)
    s = start._interpolant(x).copy()
    s[Z] += math.log(theirs["theta"] / mine["theta"])
    s[FLUX] *= theirs["flux"] / mine["flux"]
    s[TAU] *= theirs["stress"] / mine["stress"]
    s[U] *= theirs["velocity"] / mine["velocity"]
    s[DISCHARGE] *= theirs["velocity"] / mine["velocity"]
    return s, math.log(start.pressure * theirs["stress"] / mine["stress"])


# ---------------------------------------------------------------------------------------------
# The solver
# ---------------------------------------------------------------------------------------------
def solve_kinetic_bvp(problem: KineticProblem, start=None, tol: float = 1e-10, max_nodes: int = 100000,
                      nodes: int | None = None, bc_tol: float | None = None,
                      continuation: bool = True) -> KineticBVPSolution:
    r"""Steady fully developed flow of a :class:`~grainflow.steady.kinetic.KineticProblem` by ``solve_bvp``.

    The reference for :func:`~grainflow.steady.kinetic.solve_kinetic`: the same equations as a
    first-order boundary-value problem (the module docstring writes it out), solved by
    :func:`scipy.integrate.solve_bvp` with analytic Jacobians.

    Parameters
    ----------
    problem : KineticProblem
    start : KineticSolution or KineticBVPSolution, optional
        A converged solution (of this problem or a neighbour: another φ̄ or width) whose
        profiles are the initial guess, on its own points unless ``nodes`` is given. None: the
        uniform start of solve_kinetic (φ = φ̄, the Θ that balances heating and sinks overall,
        the parabolic velocity of that uniform state).
    tol : float
        ``solve_bvp``'s tolerance on the relative collocation residual, in [1e-13, 1e-2]. Its
        error control is on the residual, |S' − f|/(1 + |f|) on each mesh interval, not on the
        error in P or u; on channels of 20–40 grains the error in P and u is 1e-4 to 1e-3 × tol
        (tol = 1e-5: ~5e-9; 1e-6: ~5e-10; 1e-8: ~1e-12).
    max_nodes : int
        Largest mesh ``solve_bvp`` may refine to, in [10, 10⁷].
    nodes : int, optional
        Points of the initial mesh (Chebyshev–Lobatto points on [0, 1]), in [5, 10⁶]; default
        the start's points, or 33 for the uniform start.
    bc_tol : float, optional
        Tolerance on the boundary-condition residuals (all O(1) in these units); default ``tol``.
    continuation : bool
        When ``solve_bvp`` fails from the uniform start (its Newton iteration takes at most four
        halvings of a step, then accepts it, and a plug's ln Θ can overflow), continue from a
        narrow channel (h = 10 d) to the requested width in steps of ln h, each from the last
        solution, halving a step that fails (as solve_kinetic does). Not with a ``start``.

    Returns
    -------
    KineticBVPSolution

    Raises
    ------
    SolverError
        ``solve_bvp`` did not converge (its message, the mesh size and the largest residual),
        or a trial state left the closure's range (φ outside (0, φ_max), Θ overflowing), and
        continuation (if allowed) found no way either.
    """
    if not isinstance(problem, KineticProblem):
        raise InputError("problem", "a grainflow.steady.kinetic.KineticProblem", problem)
    if start is not None and not isinstance(start, (KineticSolution, KineticBVPSolution)):
        raise InputError("start", "a KineticSolution, a KineticBVPSolution or None", start)
    tol = real("tol", tol, Interval(1e-13, 1e-2))
    bc_tol = tol if bc_tol is None else real("bc_tol", bc_tol, Interval(1e-14, 1e-2))
    max_nodes = integer("max_nodes", max_nodes, 10, 10**7)
    if nodes is not None:
        nodes = integer("nodes", nodes, 5, 10**6)
    if not isinstance(continuation, (bool, np.bool_)):
        raise InputError("continuation", "true or false", continuation)

    def solve(p, begin, stage_tol):
        return _solve_once(p, begin, stage_tol, max_nodes, nodes if begin is start else None,
                           min(bc_tol, stage_tol) if stage_tol != tol else bc_tol)

    try:
        return solve(problem, start, tol)
    except SolverError as first:
        if not continuation or start is not None:
            raise
        failure = first
    # continuation in ln h from a narrow, well-mixed channel, as solve_kinetic's; the intermediate
    # widths only need to be good starts, not accurate
    stage_tol = max(tol, 1e-4)
    sol, steps = continue_in_width(problem, lambda p, begin, final: solve(p, begin, tol if final else stage_tol),
                                   failure)
    steps += 1  # the narrow start counts as a step here
    return dataclasses.replace(sol, continuation_steps=steps)


def _solve_once(problem, start, tol, max_nodes, nodes, bc_tol) -> KineticBVPSolution:
    """One ``solve_bvp`` run from ``start`` (None: the uniform start); SolverError if it fails."""
    ch = _Channel(problem)
    if nodes is not None:
        x = _mesh(nodes)
    elif start is not None:
        # the start's points (a breakpoint of a solve_kinetic mesh once: solve_bvp's mesh increases)
        x = start.y[start.mesh.distinct()] if hasattr(start, "mesh") else start.y.copy()
    else:
        x = _mesh(33)
    try:
        with np.errstate(all="ignore"):
            if start is None:
                s0, log_p0 = _cold_start(ch, x)
            elif isinstance(start, KineticBVPSolution):
                s0, log_p0 = _bvp_start(ch, start, x)
            else:
                s0, log_p0 = _warm_start(ch, start, x)
            fun, fun_jac, bc, bc_jac = _system(ch)
            res = solve_bvp(fun, bc, x, s0, p=[log_p0], fun_jac=fun_jac, bc_jac=bc_jac, tol=tol,
                            max_nodes=max_nodes, bc_tol=bc_tol)
            if res.success:
                s, pressure = res.y, math.exp(float(res.p[0]))
                theta = np.exp(s[Z])
                phi, _ = ch.solid_fraction(theta, pressure)  # strict: the answer balances the pressure
    except (ArithmeticError, InputError, np.linalg.LinAlgError) as exc:
        raise SolverError(f"solve_bvp left the closure's range: {exc}") from None
    if not res.success:
        worst = float(np.max(res.rms_residuals)) if res.rms_residuals is not None else math.nan
        raise SolverError(f"solve_bvp failed (status {res.status}): {res.message} "
                          f"({res.x.size} nodes, largest relative residual {worst:.1e})")
    centre = res.sol(np.array([0.5]))[:, 0]
    return KineticBVPSolution(
        problem=problem, y=res.x.copy(), solid_fraction=phi, granular_temperature=theta,
        flow_velocity=s[U].copy(), shear_stress=s[TAU].copy(), energy_flux=s[FLUX].copy(), pressure=pressure,
        wall_stress=float(s[TAU, 0]), wall_stress_right=float(-s[TAU, -1]),
        wall_slip_velocity=float(s[U, 0]), wall_slip_velocity_right=float(s[U, -1]),
        centre_flow_velocity=float(centre[U]), mean_flow_velocity=float(s[DISCHARGE, -1]),
        status=int(res.status), message=str(res.message), iterations=int(res.niter),
        max_rms_residual=float(np.max(res.rms_residuals)), _interpolant=res.sol)
