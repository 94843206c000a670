r"""Manufactured-solution verification of the kinetic-theory channel solver (grainflow.steady.kinetic).

Usage::

    python examples/kinetic_mms.py

Exact profiles, smooth and non-trivial, shaped like the solver's own solutions (dilute and hot
at the walls, dense and cold inside; Y = y/h; every quantity in the solver's units: stresses
ρ_b g h, velocities √(gh), Θ in g h, lengths h, ρ_b = ρ_p φ̄)::

    φ*(Y)    = a0 + a1 sin(πY) + a2 Y
    ln Θ*(Y) = b0 + b1 sin(πY) + b2 Y          (Θ* varies by a factor of about 5)
    τ*(Y)    = τ0* − (ρ_p/ρ_b) ∫₀^Y φ*          (analytic)
    u*(Y)    = u_s0* + ∫₀^Y τ*/μ(φ*, Θ*)        (scipy.integrate.quad)

with a pressure P*, a wall stress τ0* and a slip u_s0* at Y = 0; then u_s1* = u*(1), and the
mean solid fraction is φ̄ = ∫₀¹φ* = a0 + 2a1/π + a2/2 exactly. The source terms of
``solve_kinetic(..., sources=...)`` that make these the exact solution of the forced problem:

* S_p = P* − p(φ*, Θ*) − p_f(φ*), S_τ = 0;
* S_e = −[F*' + μ*γ̇*² − Γ*], F = κΘ' + μ_φφ' the conducted flux (q = −F; μ_φ is the
  Dufour-like coefficient of Garzó–Dufty, zero for Lun), F' = κ_φφ'Θ' + κ_ΘΘ'² + κΘ'' +
  μ_φ,φ φ'² + μ_φ,Θ Θ'φ' + μ_φφ'' by the chain rule, from the closure's public SI values and
  partial derivatives (``closure.conductivity_dphi`` …) and φ*', Θ*', Θ*'' differentiated by hand;
* at the walls (q_w the law's flux into the flow, τ_w its stress against the slip):
  wall_flux = −F*(0) − q_w(0), wall_flux_right = F*(1) − q_w(1),
  wall_stress = τ*(0) − τ_w(0), wall_stress_right = −τ*(1) − τ_w(1).

Nothing here uses the solver's grid, matrices or scaled coefficients (``_Scaled``): the closure
and the wall laws are called in SI units and scaled here, so a wrong unit or sign in the solver
shows as an error that does not converge.

The start: the forced problem is not unique (from the solver's uniform default start Newton can
find another root, with a cold dense plug at one wall), so each grid starts from the solver's
unforced solution of the same problem and continues in the forcing amplitude, ½ S then S.

Printed: for each case the Markdown table of the errors against n (n + 1 Chebyshev points), the
step rate −Δlog10(max error)/Δn between successive rows and the least-squares rate above the
round-off floor.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import quad

from grainflow.closures import JohnsonJacksonWall, Material, closure
from grainflow.steady.kinetic import KineticProblem, solve_kinetic

#: the numbers of Chebyshev intervals of the convergence study
N_POINTS = (8, 12, 16, 24, 32, 48)
#: the errors reported, in table order
ERRORS = ("phi", "theta", "u", "P", "tau0", "us0", "us1")
#: below this an error is at the round-off floor (left out of the fitted rate)
FLOOR = 1e-11
#: Newton's tolerance on the scaled residuals (the solver's default 1e-10 leaves errors of ~1e-12)
TOL = 1e-12
#: the forcing amplitudes of the continuation from the unforced solution
AMPLITUDES = (0.5, 1.0)


@dataclass(frozen=True)
class Manufactured:
    r"""The manufactured solution of one :class:`KineticProblem` and the sources that force it.

    Parameters
    ----------
    problem : KineticProblem
        Closure, grains, channel and walls; its ``mean_solid_fraction`` must be ∫φ* (build it
        with :func:`make_problem`).
    phi : tuple of float
        (a0, a1, a2) of φ* = a0 + a1 sin(πY) + a2 Y.
    log_theta : tuple of float
        (b0, b1, b2) of ln Θ* = b0 + b1 sin(πY) + b2 Y (Θ in units of g h).
    pressure : float
        P* in units of ρ_b g h.
    wall_stress : float
        τ0* = τ*(0) in units of ρ_b g h (the weight is 1 in these units).
    slip : float
        u_s0* in units of √(gh).
    """

    problem: KineticProblem
    phi: tuple
    log_theta: tuple
    pressure: float
    wall_stress: float
    slip: float
    #: u_s1* = u*(1), by quadrature once in __post_init__
    slip_right: float = field(init=False)

    def __post_init__(self):
        if not math.isclose(self.problem.mean_solid_fraction, self.mean_solid_fraction, rel_tol=1e-14):
            raise ValueError("the problem's mean solid fraction must be ∫φ* = a0 + 2a1/π + a2/2")
        total = quad(self._rate, 0.0, 1.0, epsabs=0.0, epsrel=1e-13, limit=200)[0]
        object.__setattr__(self, "slip_right", self.slip + total)

    # --- SI units of the solver's dimensionless quantities ------------------------------------
    @property
    def units(self) -> dict:
        """SI values of the solver's units: Θ g h, stress ρ_b g h, μ and κ ρ_b h √(gh), Γ ρ_b g √(gh), …"""
        p = self.problem
        g, h, rho = p.gravity, p.channel_width, p.bulk_density
        vel = math.sqrt(g * h)
        return {"theta": g * h, "stress": rho * g * h, "visc": rho * h * vel, "diss": rho * g * vel,
                "flux": rho * vel**3, "dufour": rho * vel**3 * h, "vel": vel}

    # --- the exact profiles and their derivatives (by hand) -----------------------------------
    def solid_fraction(self, y):
        """φ*, φ*', φ*'' at Y."""
        a0, a1, a2 = self.phi
        y = np.asarray(y, dtype=float)
        return (a0 + a1 * np.sin(np.pi * y) + a2 * y, a1 * np.pi * np.cos(np.pi * y) + a2,
                -a1 * np.pi**2 * np.sin(np.pi * y))

    def solid_fraction_integral(self, y):
        """∫₀^Y φ* (exact)."""
        a0, a1, a2 = self.phi
        y = np.asarray(y, dtype=float)
        return a0 * y + a1 * (1.0 - np.cos(np.pi * y)) / np.pi + 0.5 * a2 * y * y

    @property
    def mean_solid_fraction(self) -> float:
        """φ̄ = ∫₀¹ φ* = a0 + 2a1/π + a2/2."""
        a0, a1, a2 = self.phi
        return a0 + 2.0 * a1 / math.pi + 0.5 * a2

    def granular_temperature(self, y):
        """Θ*, Θ*', Θ*'' at Y (units g h)."""
        b0, b1, b2 = self.log_theta
        y = np.asarray(y, dtype=float)
        theta = np.exp(b0 + b1 * np.sin(np.pi * y) + b2 * y)
        slope = b1 * np.pi * np.cos(np.pi * y) + b2   # (ln Θ)'
        curve = -b1 * np.pi**2 * np.sin(np.pi * y)     # (ln Θ)''
        return theta, theta * slope, theta * (slope**2 + curve)

    def shear_stress(self, y):
        """τ* = τ0* − (ρ_p/ρ_b) ∫₀^Y φ* (units ρ_b g h)."""
        p = self.problem
        return self.wall_stress - p.material.density / p.bulk_density * self.solid_fraction_integral(y)

    # --- the closure in the solver's units, from its SI values --------------------------------
    def coefficients(self, phi, theta) -> dict:
        """Scaled p, p_f, μ, Γ, and κ, μ_φ with their ∂/∂φ and ∂/∂Θ, at (φ, Θ) (Θ in g h)."""
        c, m, un = self.problem.closure, self.problem.material, self.units
        th = np.asarray(theta, dtype=float) * un["theta"]
        out = {"pressure": c.pressure(phi, th, m) / un["stress"],
               "frictional": np.asarray(c.frictional_pressure(phi), dtype=float) / un["stress"],
               "viscosity": c.viscosity(phi, th, m) / un["visc"],
               "dissipation": c.dissipation(phi, th, m) / un["diss"]}
        for name, unit in (("conductivity", un["visc"]), ("dufour", un["dufour"])):
            out[name] = getattr(c, name)(phi, th, m) / unit
            out[name + "_phi"] = getattr(c, name + "_dphi")(phi, th, m) / unit
            out[name + "_theta"] = getattr(c, name + "_dtheta")(phi, th, m) / unit * un["theta"]
        return {k: np.asarray(v, dtype=float) for k, v in out.items()}

    def _state(self, y):
        phi = self.solid_fraction(y)
        theta = self.granular_temperature(y)
        return phi, theta, self.coefficients(phi[0], theta[0])

    def flux(self, y):
        """The conducted flux F* = κΘ*' + μ_φφ*' (q = −F; units ρ_b (gh)^(3/2))."""
        (_, dphi, _), (_, dtheta, _), co = self._state(y)
        return co["conductivity"] * dtheta + co["dufour"] * dphi

    def flux_derivative(self, y):
        """F*' by the chain rule from the closure's partial derivatives."""
        (_, dphi, d2phi), (_, dtheta, d2theta), co = self._state(y)
        dkappa = co["conductivity_phi"] * dphi + co["conductivity_theta"] * dtheta
        ddufour = co["dufour_phi"] * dphi + co["dufour_theta"] * dtheta
        return dkappa * dtheta + co["conductivity"] * d2theta + ddufour * dphi + co["dufour"] * d2phi

    def shear_rate(self, y):
        """γ̇* = τ*/μ(φ*, Θ*) (no frictional stress)."""
        return self.shear_stress(y) / self._state(y)[2]["viscosity"]

    def _rate(self, s: float) -> float:
        return float(self.shear_rate(s))

    def flow_velocity(self, y):
        """u* = u_s0* + ∫₀^Y γ̇* at ascending Y: quad over each gap between the points, summed."""
        y = np.atleast_1d(np.asarray(y, dtype=float))
        edges = np.concatenate(([0.0], y))
        parts = [quad(self._rate, a, b, epsabs=0.0, epsrel=1e-13, limit=100)[0] if b > a else 0.0
                 for a, b in itertools.pairwise(edges)]
        return self.slip + np.cumsum(parts)

    def wall(self, law, y, slip):
        """(τ_w, q_w) of ``law`` at the exact state of the wall Y = y ∈ {0, 1}, scaled."""
        p, un = self.problem, self.units
        phi = float(self.solid_fraction(y)[0])
        th = float(self.granular_temperature(y)[0]) * un["theta"]
        us = slip * un["vel"]
        tau = float(law.shear_stress(phi, th, us, p.material, p.closure)) / un["stress"]
        q = float(law.energy_flux(phi, th, us, p.material, p.closure)) / un["flux"]
        return tau, q

    # --- the sources ---------------------------------------------------------------------------
    def sources(self, y) -> dict:
        """The source terms for :func:`solve_kinetic` at the points Y (see the module docstring)."""
        _, _, co = self._state(y)
        rate = self.shear_stress(y) / co["viscosity"]
        energy = -(self.flux_derivative(y) + co["viscosity"] * rate**2 - co["dissipation"])
        wall0, wall1 = self.problem.walls
        tw0, qw0 = self.wall(wall0, 0.0, self.slip)
        tw1, qw1 = self.wall(wall1, 1.0, self.slip_right)
        f0, f1 = (float(v) for v in self.flux(np.array([0.0, 1.0])))
        return {"normal_stress": self.pressure - co["pressure"] - co["frictional"],
                "shear_stress": np.zeros_like(np.asarray(y, dtype=float)), "energy": energy,
                "wall_flux": -f0 - qw0, "wall_flux_right": f1 - qw1,
                "wall_stress": float(self.shear_stress(0.0)) - tw0,
                "wall_stress_right": -float(self.shear_stress(1.0)) - tw1}

    # --- errors of a solution ------------------------------------------------------------------
    def errors(self, sol) -> dict:
        """Max-norm errors of a :class:`KineticSolution` against the exact solution at its points.

        φ absolute; Θ relative to max Θ*; u, u_s0, u_s1 relative to max u*; P relative; τ0
        absolute (in units of the weight).
        """
        y = sol.y
        phi = self.solid_fraction(y)[0]
        theta = self.granular_temperature(y)[0]
        u = self.flow_velocity(y)
        umax = float(np.max(np.abs(u)))
        return {"phi": float(np.max(np.abs(sol.solid_fraction - phi))),
                "theta": float(np.max(np.abs(sol.granular_temperature - theta)) / np.max(theta)),
                "u": float(np.max(np.abs(sol.flow_velocity - u)) / umax),
                "P": abs(sol.pressure - self.pressure) / self.pressure,
                "tau0": abs(sol.wall_stress - self.wall_stress),
                "us0": abs(sol.wall_slip_velocity - self.slip) / umax,
                "us1": abs(sol.wall_slip_velocity_right - self.slip_right) / umax}


# -------------------------------------------------------------------------------------------------
# The cases
# -------------------------------------------------------------------------------------------------
#: case -> (closure registry name, its options, ρ_p, φ* coefficients, ln Θ* coefficients, P*, τ0*, u_s0*):
#: round numbers near the unforced solution of each problem.
#: Disks: ρ_p is a mass per area, 2.5 kg m⁻² (2500 kg m⁻³ disks 1 mm thick); only ratios enter.
CASES = {
    "lun": ("lun", {}, 2500.0, (0.17, 0.25, 0.05), (math.log(0.8), -1.6, -0.3), 1.1, 0.52, 0.9),
    "garzo-dufty": ("garzo-dufty", {}, 2500.0, (0.17, 0.25, 0.05), (math.log(0.8), -1.6, -0.3), 1.1, 0.52, 0.9),
    "garzo-dufty-2d": ("garzo-dufty", {"dimension": 2}, 2.5, (0.21, 0.15, 0.11), (math.log(0.9), -1.4, -0.5),
                       0.9, 0.53, 0.8),
}


def make_problem(name: str, phi, density: float = 2500.0, channel_grains: float = 10.0,
                 **options) -> KineticProblem:
    """A channel of ``channel_grains`` grains with the closure ``name`` and unequal Johnson–Jackson walls.

    e = 0.8 (the dissipation matters); φ' = 0.5, e_w = 0.9 at Y = 0 and φ' = 0.15, e_w = 0.6 at
    Y = 1, packing 0.63; φ̄ = ∫φ* of ``phi``.
    """
    d = 1e-3
    grains = Material(density=density, diameter=d, restitution=0.8)
    left = JohnsonJacksonWall(specularity=0.5, wall_restitution=0.9, packing=0.63)
    right = JohnsonJacksonWall(specularity=0.15, wall_restitution=0.6, packing=0.63)
    a0, a1, a2 = phi
    return KineticProblem(closure(name, **options), grains, channel_grains * d, a0 + 2.0 * a1 / math.pi + 0.5 * a2,
                          wall=left, wall_right=right)


def manufactured(case: str) -> Manufactured:
    """The manufactured solution of ``case`` (a key of :data:`CASES`)."""
    name, options, density, phi, log_theta, pressure, wall_stress, slip = CASES[case]
    problem = make_problem(name, phi, density, **options)
    return Manufactured(problem, phi, log_theta, pressure, wall_stress, slip)


def scaled(sources, amplitude):
    """The sources times ``amplitude`` (the continuation in the forcing)."""
    return lambda y: {k: amplitude * np.asarray(v) if k in ("normal_stress", "shear_stress", "energy")
                      else amplitude * v for k, v in sources(y).items()}


def solve_forced(case: Manufactured, n: int, unforced=None, sources=None):
    """The forced problem on n intervals, from the unforced solution through the amplitudes ½, 1."""
    sources = case.sources if sources is None else sources
    sol = solve_kinetic(case.problem, n_points=24) if unforced is None else unforced
    for amplitude in AMPLITUDES:
        sol = solve_kinetic(case.problem, n_points=n, tol=TOL, start=sol, sources=scaled(sources, amplitude))
    return sol


def convergence(case: Manufactured, n_points=N_POINTS) -> list[dict]:
    """The errors and Newton iterations (at full forcing) for each n."""
    unforced = solve_kinetic(case.problem, n_points=24)
    rows = []
    for n in n_points:
        sol = solve_forced(case, n, unforced)
        rows.append({"n": n, **case.errors(sol), "iterations": sol.iterations})
    return rows


def largest(row) -> float:
    """The largest of a row's errors."""
    return max(row[k] for k in ERRORS)


def observed_rate(rows, floor: float = FLOOR) -> float:
    """Least-squares slope −d log10(max error)/dn over the rows above ``floor``."""
    n = np.array([r["n"] for r in rows if largest(r) > floor], dtype=float)
    err = np.array([largest(r) for r in rows if largest(r) > floor])
    return float(-np.polyfit(n, np.log10(err), 1)[0])


def markdown(name: str, rows) -> str:
    """The convergence table of one case in Markdown."""
    head = "| n | " + " | ".join(f"err {k}" for k in ERRORS) + " | max | rate/pt | Newton its |"
    lines = [f"### {name}", "", head, "|" + "---:|" * (len(ERRORS) + 4)]
    prev = None
    for r in rows:
        big = largest(r)
        rate = "" if prev is None else f"{-math.log10(big / prev[1]) / (r['n'] - prev[0]):.3f}"
        lines.append(f"| {r['n']} | " + " | ".join(f"{r[k]:.2e}" for k in ERRORS)
                     + f" | {big:.2e} | {rate} | {r['iterations']} |")
        prev = (r["n"], big)
    rate = observed_rate(rows)
    summary = (f"least-squares rate of the max error above {FLOOR:g}: {rate:.3f} decades per point "
               f"(error ~ C ρ^-n, ρ = {10**rate:.2f})")
    lines += ["", summary]
    return "\n".join(lines)


def main():
    print("Errors: phi absolute; theta relative to max Theta*; u, us0, us1 relative to max u*; "
          "P relative; tau0 absolute (units of the weight). rate/pt = -dlog10(max)/dn. "
          "Newton its: of the solve at full forcing.\n")
    for name in CASES:
        case = manufactured(name)
        print(markdown(name, convergence(case)))
        print()


if __name__ == "__main__":
    main()
