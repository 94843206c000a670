"""The semi-discrete system: the collocated equations of one problem on one grid, and the default grid.

:class:`Discretisation` gives the right-hand sides (∂τU, ∂τz), their analytic Jacobians, the wall
conditions as rows of the Jacobian and the energy budget terms; :func:`default_points` the number
of Chebyshev intervals that resolves the shear band.
"""

from __future__ import annotations

import math

import numpy as np

from ..problem import ChannelProblem
from .chebyshev import chebyshev_grid


class Discretisation:
    """The collocated equations of one problem on one grid.

    The state is ``y = [U_0..U_n, w_0..w_n]`` with w = ln V. Interior rows are the
    two evolution equations (for U and for z); rows 0 and n of each block are the
    wall conditions, which are linear:

    * U: U − c₀ U' = 0 at Y = 0 and U + c₁ U' = 0 at Y = 1 (c = slip length · δ; 0 is no slip);
    * w: w' = 1/α₀ at Y = 0 and w' = −1/α₁ at Y = 1 (paper [14], 1/α = a(1 − e_w²)/(2rδ)).

    With slip (finite c > 0) the w rows gain the slip heating: the energy flux from the wall
    into the grains is the wall stress's work against the slip, η U' · U = c η U'², minus the
    collisional loss, so (rδP/t) V' = (rδP/t) V/α₀ − c₀ η U'² at Y = 0, i.e.
    w' = 1/α₀ − (c₀ q/r)(U'/V)² (and w' = −1/α₁ + (c₁ q/r)(U'/V)² at Y = 1): nonlinear rows,
    with their Jacobian from :meth:`boundary_jacobian`. A frictionless wall (c = ∞) carries
    no stress and does no work.
    """

    def __init__(self, problem: ChannelProblem, n: int):
        self.problem = problem
        self.grid = chebyshev_grid(n)
        self.n = n
        p = problem
        self.t, self.q, self.r = p.t, p.q, p.r
        self.delta, self.gamma, self.free_space = p.delta, p.gamma, p.free_space
        self.robin = (p.wall_robin, p.wall_robin_right)
        self.slip = (p.slip_coefficient, p.slip_coefficient_right)
        # Two frictionless walls: the channel falls freely as a whole. The state then
        # holds U − τ (the frame falling with gravity), because U ~ τ grows without
        # bound while V ~ 1/τ: the round-off of U' in the lab frame, divided by V²
        # in the heating term, would otherwise swamp the heating itself.
        self.falling_frame = math.isinf(self.slip[0]) and math.isinf(self.slip[1])
        self._gravity = 0.0 if self.falling_frame else 1.0
        m = n + 1
        self.m = m
        self.interior = np.r_[1:n]
        self._brows = self._boundary_rows()
        # slip heating at each wall: (c q / r) (U'/V)^2 in the w rows (0: no slip, or a frictionless wall)
        self._heat = tuple(0.0 if (c == 0 or math.isinf(c)) else c * p.q / p.r for c in self.slip)

    # -- fields ---------------------------------------------------------------------------
    def split(self, y):
        return y[: self.m], y[self.m:]

    def pressure(self, w):
        """P = (3t/ΔH) Σ w_k V_k² (the same quadrature defines ΔH: conserved to round-off)."""
        return 3.0 * self.t / self.free_space * float(self.grid.weights @ np.exp(2.0 * w))

    def z_of(self, w):
        """Entropy-like variable z = (1 + 6t) w − 3t ln Q advanced in time (Q = ∫V²)."""
        q = float(self.grid.weights @ np.exp(2.0 * w))
        return (1.0 + 6.0 * self.t) * w - 3.0 * self.t * math.log(q)

    def rates(self, y):
        """Right-hand sides (∂τU, ∂τz) at every node and the fields they use."""
        g = self.grid
        u, w = self.split(y)
        v = np.exp(w)
        p = self.pressure(w)
        uy = g.d1 @ u
        wy = g.d1 @ w
        eta = self.q * self.delta * p / (self.t * v)
        flux = eta * uy
        fu = g.d1 @ flux + self._gravity
        b = self.r * self.delta * (g.d2 @ w + wy * wy) + self.q * self.delta * (uy / v) ** 2 - self.gamma / self.delta
        gz = p / (self.t * v) * b
        return fu, gz, dict(v=v, p=p, uy=uy, wy=wy, eta=eta, flux=flux, b=b)

    def boundary_residual(self, y):
        """Residuals of the four wall conditions (linear in y without slip heating)."""
        _, rows = self.boundary_rows()
        res = rows @ y - np.array([0.0, 0.0, self.robin[0], -self.robin[1]])
        if any(self._heat):
            g, m = self.grid, self.m
            u, w = self.split(y)
            for k, (node, sign) in enumerate(((0, 1.0), (m - 1, -1.0))):
                if self._heat[k]:
                    uy = float(g.d1[node] @ u)
                    res[2 + k] += sign * self._heat[k] * uy * uy * math.exp(-2.0 * w[node])
        return res

    def boundary_rows(self):
        """The linear parts of the wall conditions as rows of the Jacobian: (indices of the rows, rows)."""
        return self._brows

    def boundary_jacobian(self, y):
        """(indices, rows): the wall conditions' rows of the Jacobian at y (:meth:`boundary_rows` plus,
        with slip heating, the derivative of its term)."""
        bidx, rows = self._brows
        if not any(self._heat):
            return bidx, rows
        rows = rows.copy()
        g, m = self.grid, self.m
        u, w = self.split(y)
        for k, (node, sign) in enumerate(((0, 1.0), (m - 1, -1.0))):
            if self._heat[k]:
                uy = float(g.d1[node] @ u)
                e = math.exp(-2.0 * w[node])
                rows[2 + k, :m] += sign * self._heat[k] * 2.0 * uy * e * g.d1[node]
                rows[2 + k, m + node] += -2.0 * sign * self._heat[k] * uy * uy * e
        return bidx, rows

    def _boundary_rows(self):
        g, m = self.grid, self.m
        rows = np.zeros((4, 2 * m))
        for k, (node, sign) in enumerate(((0, -1.0), (m - 1, 1.0))):
            c = self.slip[k]
            if math.isinf(c):  # frictionless wall: U' = 0
                rows[k, :m] = g.d1[node]
            else:
                rows[k, :m] = sign * c * g.d1[node]
                rows[k, node] += 1.0
        rows[2, m:] = g.d1[0]
        rows[3, m:] = g.d1[-1]
        return np.array([0, m - 1, m, 2 * m - 1]), rows

    def jacobians(self, y):
        """∂(∂τU, ∂τz)/∂(U, w) and ∂z/∂w, analytic (dense)."""
        g, t, q, r, dl = self.grid, self.t, self.q, self.r, self.delta
        u, w = self.split(y)
        fu, gz, f = self.rates(y)
        v, p, uy, wy, eta, flux, b = (f[k] for k in ("v", "p", "uy", "wy", "eta", "flux", "b"))
        dp = 3.0 * t / self.free_space * 2.0 * g.weights * v * v  # ∂P/∂w_k
        d1, d2 = g.d1, g.d2
        fu_u = (d1 * eta[None, :]) @ d1
        fu_w = np.outer(d1 @ flux, dp) / p - d1 * flux[None, :]
        coef = p / (t * v)
        gz_u = (coef * 2.0 * q * dl * uy / (v * v))[:, None] * d1
        db = r * dl * (d2 + 2.0 * wy[:, None] * d1) - np.diag(2.0 * q * dl * (uy / v) ** 2)
        gz_w = np.outer(gz, dp) / p - np.diag(gz) + coef[:, None] * db
        qq = float(g.weights @ (v * v))
        z_w = (1.0 + 6.0 * t) * np.eye(self.m) - 3.0 * t * np.outer(np.ones(self.m), 2.0 * g.weights * v * v / qq)
        return (fu, gz, f), (fu_u, fu_w, gz_u, gz_w), z_w

    # -- energy -----------------------------------------------------------------------------
    def frame_velocity(self, tau: float) -> float:
        """U of the frame in which the state is held: τ for two frictionless walls, else 0."""
        return float(tau) if self.falling_frame else 0.0

    def energy_rates(self, y, fields=None, tau: float = 0.0):
        """Energy budget terms (per unit channel length, units ρ g^{3/2} h^{3/2}).

        Returns kinetic energy ∫U²/2, fluctuation energy ∫V²/2, and the rates of
        gravity work ∫U, collisional dissipation ∫γPV/(tδ), wall loss
        (rδP/t)(V₀/α₀ + V₁/α₁) and slip work Σ c η U'² at the walls. The slip work leaves
        the kinetic energy and heats the grains at the walls (slip heating), so in the
        continuum d/dτ kinetic = gravity − shear heating − slip work,
        d/dτ fluctuation = shear heating + slip work − dissipation − wall loss, and
        d/dτ(kinetic + fluctuation) = gravity − dissipation − wall loss exactly (the
        compression work integrates to zero).
        """
        g = self.grid
        u, w = self.split(y)
        if fields is None:
            fields = self.rates(y)[2]
        u = u + self.frame_velocity(tau)
        v, p, uy, eta = fields["v"], fields["p"], fields["uy"], fields["eta"]
        wt = g.weights
        return dict(
            kinetic_energy=0.5 * float(wt @ (u * u)),
            fluctuation_energy=0.5 * float(wt @ (v * v)),
            gravity_work_rate=float(wt @ u),
            dissipation_rate=self.gamma * p / (self.t * self.delta) * float(wt @ v),
            wall_loss_rate=self.r * self.delta * p / self.t * (v[0] * self.robin[0] + v[-1] * self.robin[1]),
            # U η U' at the walls; a frictionless wall (c = inf, U' = 0) does no work
            slip_work_rate=sum(0.0 if math.isinf(c) else c * eta[i] * uy[i] ** 2 for c, i in zip(self.slip, (0, -1))),
        )


def default_points(problem: ChannelProblem) -> int:
    r"""Chebyshev intervals that resolve the shear band: 16·⌈0.5/ℓ_A⌉ in [48, 256].

    ℓ_A = (rδ²/4γ)^{1/3} is the Airy length over which V decays into the plug
    (docs/validation.md, "The Airy law": the band is 4.6 ℓ_A thick at a dissipative wall, 3.6 ℓ_A
    at an adiabatic one); the collocation error
    falls geometrically with the points per ℓ_A.
    """
    if problem.gamma == 0:
        return 48
    ell = (problem.r * problem.delta ** 2 / (4.0 * problem.gamma)) ** (1.0 / 3.0)
    return int(min(256, max(48, 16 * math.ceil(0.5 / ell))))
