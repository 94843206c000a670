r"""Transient channel flow: the one-dimensional equations of docs/model.md (Transient flow).

Across the channel (Y = y/h in [0, 1], time τ in units of √(h/g)), to leading order
in s/d the density is uniform and the pressure P(τ) is uniform, fixed at each
instant by the grain content ΔH (paper [15]–[16] with the corrected 3/δ):

.. math::

    \partial_\tau U &= \partial_Y\!\left[\frac{q\delta P}{tV}\,\partial_Y U\right] + 1,\\
    (1+6t)\,V\,\partial_\tau V - 3t V^2\,\frac{\dot P}{P}
        &= \frac{r\delta P}{t}\,\partial_Y^2 V + \frac{q\delta P}{tV}(\partial_Y U)^2
           - \frac{\gamma P V}{t\delta},\\
    P(\tau) &= \frac{3t}{\Delta H}\int_0^1 V^2\,dY,

with the wall condition [14] for V at each wall and no slip (or the slip of Hui et
al. 1984) for U. With slip, the wall stress's work against the slip velocity heats the
grains at the wall: the conducted flux into the wall is the collisional loss [12] minus
this slip heating (docs/model.md, "Slip heating"). The term in :math:`\dot P` is the compression work of the small
transverse drift that mass conservation requires when the gap s ∝ V²/P changes
(docs/model.md derives it). Its steady state is exactly the steady eigenproblem.

Numerics (choices and why)
--------------------------
* Unknowns U and w = ln V on the Chebyshev–Gauss–Lobatto points of [0, 1]:
  V > 0 by construction, and the wall condition V = α V' becomes the *linear*
  Neumann condition w' = 1/α (with slip heating, w' = 1/α − (cq/r)(U'/V)²). Both profiles are analytic, so collocation
  converges geometrically (ln V stays smooth even where V falls by 10⁻⁵ in the plug).
* The energy equation divided by V² is a conservation law for the entropy-like
  variable z = (1+6t) w − 3t ln Q, Q = ∫V² dY (z = ln V + 3t ln s + const):
  :math:`\partial_\tau z = (P/tV)[r\delta(w'' + w'^2) + q\delta U'^2/V^2 - \gamma/\delta]`.
  Time stepping advances z, so no mass matrix depends on the solution; P is
  computed from V by the same Clenshaw–Curtis rule that defines ΔH, which is
  therefore conserved to round-off.
* Time: the two-stage, L-stable, stiffly accurate SDIRK of order 2 of Alexander
  (1977), γ = 1 − 1/√2: the viscosity ∝ 1/V is stiff in the plug, and L-stability
  damps those modes instead of letting them ring. Each stage is a Newton solve with
  the analytic Jacobian; the wall conditions are algebraic rows of it. The step is
  controlled by the embedded first-order estimate, filtered through the stage
  matrix (Shampine's filter, so stiff components do not swamp it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import scipy.interpolate
import scipy.linalg

from .errors import InputError, SolverError
from .problem import ChannelProblem

#: SDIRK2 coefficient (Alexander 1977): L-stable, stiffly accurate, order 2
SDIRK_GAMMA = 1.0 - 1.0 / math.sqrt(2.0)

#: outcomes of a transient run
OUTCOMES = {
    "steady": "reached the steady state (rate of change below steady_tol)",
    "end_time": "reached t_end before the steady state",
    "collapse": "V fell below collapse_fraction of its initial maximum everywhere: the grains stop "
                "colliding, P and the viscosity vanish, and the channel falls freely",
    "runaway": "V grew beyond runaway_factor times its initial maximum: heating without an energy sink",
}


# ---------------------------------------------------------------------------------------------
# Chebyshev collocation on [0, 1]
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ChebyshevGrid:
    """Chebyshev–Gauss–Lobatto points of [0, 1] with differentiation and quadrature.

    Attributes
    ----------
    y : ndarray, shape (n + 1,)
        Points Y_k = (1 − cos(πk/n))/2, ascending from the wall Y = 0 to the wall Y = 1.
    d1, d2 : ndarray, shape (n + 1, n + 1)
        First and second derivative matrices (exact for polynomials of degree ≤ n).
    weights : ndarray, shape (n + 1,)
        Clenshaw–Curtis weights: Σ w_k f(Y_k) = ∫₀¹ f dY for polynomials of degree ≤ n.
    """

    n: int
    y: np.ndarray = field(repr=False)
    d1: np.ndarray = field(repr=False)
    d2: np.ndarray = field(repr=False)
    weights: np.ndarray = field(repr=False)

    def interpolate(self, values, y):
        """Barycentric interpolation of nodal ``values`` (last axis) to points ``y``."""
        return scipy.interpolate.barycentric_interpolate(self.y, np.asarray(values).T, np.asarray(y)).T


@lru_cache(maxsize=16)
def chebyshev_grid(n: int) -> ChebyshevGrid:
    """Chebyshev–Gauss–Lobatto grid of n intervals on [0, 1] (Trefethen, *Spectral Methods in MATLAB*, 2000)."""
    k = np.arange(n + 1)
    x = np.cos(np.pi * k / n)  # 1 ... -1
    c = np.where((k == 0) | (k == n), 2.0, 1.0) * (-1.0) ** k
    dx = x[:, None] - x[None, :]
    d = np.outer(c, 1.0 / c) / (dx + np.eye(n + 1))
    d -= np.diag(d.sum(axis=1))  # negative-sum trick: exact derivative of constants
    # Clenshaw–Curtis weights on [-1, 1]
    theta = np.pi * k / n
    w = np.zeros(n + 1)
    inner = np.arange(1, n)
    v = np.ones(n - 1)
    if n % 2 == 0:
        w[0] = w[n] = 1.0 / (n * n - 1)
        for j in range(1, n // 2):
            v -= 2.0 * np.cos(2 * j * theta[inner]) / (4 * j * j - 1)
        v -= np.cos(n * theta[inner]) / (n * n - 1)
    else:
        w[0] = w[n] = 1.0 / (n * n)
        for j in range(1, (n - 1) // 2 + 1):
            v -= 2.0 * np.cos(2 * j * theta[inner]) / (4 * j * j - 1)
    w[inner] = 2.0 * v / n
    # map x in [-1, 1] to Y = (1 - x)/2 in [0, 1]: d/dY = -2 d/dx, dY = dx/2
    y = (1.0 - x) / 2.0
    d1 = -2.0 * d
    for arr in (y, d1, w):
        arr.setflags(write=False)
    d2 = d1 @ d1
    d2.setflags(write=False)
    return ChebyshevGrid(n=n, y=y, d1=d1, d2=d2, weights=w / 2.0)


# ---------------------------------------------------------------------------------------------
# The semi-discrete system
# ---------------------------------------------------------------------------------------------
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


# ---------------------------------------------------------------------------------------------
# SDIRK2 stepping
# ---------------------------------------------------------------------------------------------
class _NewtonFailure(Exception):
    pass


@dataclass
class _Stage:
    y: np.ndarray
    k_u: np.ndarray  # stage derivatives on the interior rows
    k_z: np.ndarray
    lu: tuple
    iterations: int


def _stage_residual(disc, y, base_u, base_z, h, source):
    fu, gz, _ = disc.rates(y)
    if source is not None:
        fu = fu + source[0]
        gz = gz + source[1]
    u, w = disc.split(y)
    res = np.r_[u - base_u - h * fu, disc.z_of(w) - base_z - h * gz]
    bidx, _ = disc.boundary_rows()
    res[bidx] = disc.boundary_residual(y)
    return res


def _stage_matrix(disc, y, h):
    """LU of ∂(stage residual)/∂(U, w) at y (wall rows included)."""
    m = disc.m
    (_, _, _), (fu_u, fu_w, gz_u, gz_w), z_w = disc.jacobians(y)
    jac = np.empty((2 * m, 2 * m))
    jac[:m, :m] = np.eye(m) - h * fu_u
    jac[:m, m:] = -h * fu_w
    jac[m:, :m] = -h * gz_u
    jac[m:, m:] = z_w - h * gz_w
    bidx, brows = disc.boundary_jacobian(y)
    jac[bidx] = brows
    return scipy.linalg.lu_factor(jac, check_finite=False)


def _solve_stage(disc: Discretisation, guess, base_u, base_z, h, source, newton_tol, max_iter, lu=None) -> _Stage:
    """Solve U − base_u − h ∂τU = 0, z − base_z − h ∂τz = 0 (interior) with the wall rows.

    Simplified Newton: the stage matrix ``lu`` (from the previous stage of the same
    step, whose h is the same) is reused while it contracts well, and rebuilt at the
    current iterate when it does not (then the iteration is full Newton).
    """
    m, inner = disc.m, disc.interior
    y = guess.copy()
    built_at = 0  # iteration at which lu was built (0: passed in)
    prev = math.inf
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        for it in range(1, max_iter + 1):
            try:
                if lu is None:
                    lu, built_at = _stage_matrix(disc, y, h), it
                res = _stage_residual(disc, y, base_u, base_z, h, source)
            except FloatingPointError as exc:
                raise _NewtonFailure(str(exc)) from None
            dy = scipy.linalg.lu_solve(lu, -res, check_finite=False)
            if not np.all(np.isfinite(dy)):
                raise _NewtonFailure("non-finite Newton update")
            # Where V is within 1e-3 of its maximum, ln V may not jump by more than 2 in
            # one iteration (a factor e² in V); colder points by at most 20.
            v = np.exp(y[m:])
            warm = v >= 1e-3 * v.max()
            big = np.max(np.abs(dy[m:][warm]))
            if big > 2.0:
                dy *= 2.0 / big
            np.clip(dy[m:], -20.0, 20.0, out=dy[m:])
            y = y + dy
            # converged: the updates of U and of V = e^w, relative to their maxima, are below
            # newton_tol (in a cold plug ln V itself cannot settle to 1e-11: the terms ∝ 1/V
            # amplify round-off there, and nothing depends on it) ...
            size = max(np.max(np.abs(dy[:m])) / (1.0 + np.max(np.abs(y[:m]))),
                       np.max(v * np.abs(dy[m:])) / v.max())
            # ... or stagnating at the round-off floor under full Newton (measured ~1e-10 in
            # U for a plug with V/max V ~ 1e-8, where the viscosity ∝ 1/V is 1e8 times larger)
            floor = built_at == it and size < 1e3 * newton_tol and size > 0.5 * prev
            if (size < newton_tol or floor) and big <= 2.0:
                u, w = disc.split(y)
                k_u = (u - base_u)[inner] / h
                k_z = (disc.z_of(w) - base_z)[inner] / h
                return _Stage(y, k_u, k_z, lu, it)
            if size > 0.3 * prev and built_at != it:  # slow contraction: a fresh matrix next
                lu = None
            prev = size
    raise _NewtonFailure(f"Newton did not converge in {max_iter} iterations")


def _sdirk2_step(disc, y, tau, dt, source_fn, newton_tol, max_iter):
    """One SDIRK2 step: returns (y_new, stages, error estimate in (U, w) on all rows)."""
    g = SDIRK_GAMMA
    m, inner = disc.m, disc.interior
    u0, w0 = disc.split(y)
    z0 = disc.z_of(w0)
    h = g * dt
    src1 = None if source_fn is None else source_fn(tau + g * dt)
    s1 = _solve_stage(disc, y, u0, z0, h, src1, newton_tol, max_iter)
    bu, bz = u0.copy(), z0.copy()
    bu[inner] += dt * (1.0 - g) * s1.k_u
    bz[inner] += dt * (1.0 - g) * s1.k_z
    src2 = None if source_fn is None else source_fn(tau + dt)
    s2 = _solve_stage(disc, s1.y, bu, bz, h, src2, newton_tol, max_iter, lu=s1.lu)
    est = np.zeros(2 * m)
    est[inner] = dt * g * (s1.k_u - s2.k_u)
    est[m + inner] = dt * g * (s1.k_z - s2.k_z)
    # Shampine's filter: (stage matrix)^-1 · estimate, in the variables (U, w)
    err = scipy.linalg.lu_solve(s2.lu, est, check_finite=False)
    return s2.y, (s1, s2), err


# ---------------------------------------------------------------------------------------------
# Result type
# ---------------------------------------------------------------------------------------------
#: per-step time series recorded by :func:`solve_transient` (name: (long name, units))
SERIES = {
    "time": ("time τ", "sqrt(h/g)"),
    "step_size": ("accepted step Δτ", "sqrt(h/g)"),
    "mean_flow_velocity": ("discharge per unit width over ρh: ∫U dY", "sqrt(g h)"),
    "center_flow_velocity": ("U at Y = 1/2", "sqrt(g h)"),
    "pressure": ("wall pressure P = (3t/ΔH)∫V² dY", "rho g h"),
    "max_thermal_velocity": ("max V", "sqrt(g h)"),
    "min_thermal_velocity": ("min V", "sqrt(g h)"),
    "kinetic_energy": ("∫U²/2 dY", "rho g h^2"),
    "fluctuation_energy": ("∫V²/2 dY", "rho g h^2"),
    "gravity_work": ("∫ gravity work rate dτ since τ = 0", "rho g h^2"),
    "dissipation": ("∫ collisional dissipation dτ since τ = 0", "rho g h^2"),
    "wall_loss": ("∫ wall energy loss [12] dτ since τ = 0", "rho g h^2"),
    "slip_work": ("∫ work of the wall stresses against the slip dτ since τ = 0 (slip heating: from the kinetic "
                  "to the fluctuation energy)", "rho g h^2"),
    "budget_residual": ("Δ(kinetic + fluctuation) − (gravity − dissipation − wall loss)", "rho g h^2"),
    "rate_of_change": ("max(|ΔU|/max|U|, |Δ ln V|)/Δτ over the step", "sqrt(g/h)"),
}
_RATE_KEYS = ("gravity_work_rate", "dissipation_rate", "wall_loss_rate", "slip_work_rate")
_CUMULATIVE = ("gravity_work", "dissipation", "wall_loss", "slip_work")


@dataclass(frozen=True)
class TransientSolution:
    """Result of :func:`solve_transient`.

    Attributes
    ----------
    problem : ChannelProblem
    y : ndarray (m,)
        The Chebyshev points (profiles are given there; :meth:`evaluate` interpolates).
    times : ndarray (k,)
        Snapshot times τ (units √(h/g)).
    flow_velocity, thermal_velocity : ndarray (k, m)
        U and V at the snapshot times (units √(gh)).
    series : dict of ndarray
        Per accepted step, see :data:`SERIES` (index 0 is the initial state).
    outcome : str
        A key of :data:`OUTCOMES`.
    outcome_time : float
        τ at which the outcome was reached (the final time).
    development_time : float
        First τ after which the discharge stays within 1 % of the steady solver's
        (NaN if it never does or the steady state is unknown).
    steady : ChannelSolution or None
        The steady solver's state for the same problem.
    comparison : dict
        Relative differences of the final state from ``steady``: pressure, centre
        flow velocity, discharge (mean flow velocity).
    numerics : dict
        The numerical arguments of the run.
    stats : dict
        Accepted and rejected steps, Newton iterations, Jacobians.
    """

    problem: ChannelProblem
    y: np.ndarray = field(repr=False)
    times: np.ndarray = field(repr=False)
    flow_velocity: np.ndarray = field(repr=False)
    thermal_velocity: np.ndarray = field(repr=False)
    series: dict = field(repr=False)
    outcome: str
    outcome_time: float
    development_time: float
    steady: object = field(repr=False)
    comparison: dict
    numerics: dict
    stats: dict

    @property
    def final_flow_velocity(self):
        return self.flow_velocity[-1]

    @property
    def final_thermal_velocity(self):
        return self.thermal_velocity[-1]

    @property
    def final_pressure(self) -> float:
        return float(self.series["pressure"][-1])

    def evaluate(self, y, index: int = -1):
        """U and V of snapshot ``index`` at points ``y`` in [0, 1] (spectral interpolation of ln V and U)."""
        y = np.asarray(y, dtype=float)
        if np.any((y < 0) | (y > 1)) or not np.all(np.isfinite(y)):
            raise InputError("y", "in [0, 1]", y)
        grid = chebyshev_grid(len(self.y) - 1)
        u = grid.interpolate(self.flow_velocity[index], y)
        v = np.exp(grid.interpolate(np.log(self.thermal_velocity[index]), y))
        return {"y": y, "flow_velocity": u, "thermal_velocity": v}

    def to_dataset(self):
        """An :class:`xarray.Dataset`: snapshot profiles on (time, y) and the series on (step,)."""
        import xarray as xr

        p = self.problem
        ds = xr.Dataset(
            {
                "flow_velocity": (("time", "y"), self.flow_velocity,
                                  {"long_name": "flow velocity U = u/sqrt(gh)", "units": "sqrt(g h)"}),
                "thermal_velocity": (("time", "y"), self.thermal_velocity,
                                     {"long_name": "thermal velocity V = v/sqrt(gh)", "units": "sqrt(g h)"}),
                "gap": (("time", "y"),
                        p.t * p.delta * self.thermal_velocity ** 2
                        / np.interp(self.times, self.series["time"], self.series["pressure"])[:, None],
                        {"long_name": "gap S = s/h = t δ V²/P", "units": "h"}),
            },
            coords={"time": ("time", self.times, {"long_name": "time τ", "units": "sqrt(h/g)"}),
                    "y": ("y", self.y, {"long_name": "Y = y/h (Chebyshev points)", "units": "h"})},
        )
        for k, (name, unit) in SERIES.items():
            ds[f"series_{k}"] = (("step",), np.asarray(self.series[k]), {"long_name": name, "units": unit})
        if self.steady is not None:
            ev = self.steady.evaluate(self.y)
            ds["steady_flow_velocity"] = (("y",), ev["flow_velocity"], {"long_name": "steady solver's U"})
            ds["steady_thermal_velocity"] = (("y",), ev["thermal_velocity"], {"long_name": "steady solver's V"})
        attrs = {f"parameter_{k}": ("none" if v is None else v) for k, v in p.to_dict().items()}
        attrs.update({f"numerics_{k}": (str(v) if not isinstance(v, (int, float)) else v)
                      for k, v in self.numerics.items()})
        attrs.update(outcome=self.outcome, outcome_description=OUTCOMES[self.outcome],
                     outcome_time=self.outcome_time, development_time=self.development_time,
                     title="grainflow transient channel flow (Haff's kinetic model, docs/model.md: Transient flow)")
        attrs.update({f"relative_difference_{k}": v for k, v in self.comparison.items()})
        # not "resumed": a resumed run writes the same file as an uninterrupted one
        attrs.update({f"stats_{k}": v for k, v in self.stats.items() if k != "resumed"})
        ds.attrs = attrs
        return ds


# ---------------------------------------------------------------------------------------------
# Driver
# ---------------------------------------------------------------------------------------------
def _check_numerics(points, t_end, rtol, atol, dt_initial, dt_max, fixed_dt, steady_tol,
                    collapse_fraction, output_times):
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 8 or points > 512 \
            or points % 2:
        raise InputError("points", "an even integer in [8, 512] (Chebyshev intervals)", points)
    for name, val, lo, hi in (("t_end", t_end, 0.0, 1e12), ("rtol", rtol, 1e-13, 1e-1), ("atol", atol, 1e-16, 1.0),
                              ("dt_initial", dt_initial, 1e-14, 1e6), ("dt_max", dt_max, 1e-12, 1e12),
                              ("steady_tol", steady_tol, 0.0, 1.0), ("collapse_fraction", collapse_fraction, 0.0, 0.5)):
        if isinstance(val, bool) or not isinstance(val, (int, float, np.floating)) or not math.isfinite(val) \
                or not (lo < val <= hi if name in ("t_end", "dt_initial", "dt_max", "rtol", "atol") else lo <= val <= hi):
            raise InputError(name, f"a number in {'(' if name in ('t_end', 'dt_initial', 'dt_max', 'rtol', 'atol') else '['}"
                             f"{lo:g}, {hi:g}]", val)
    if fixed_dt is not None and (isinstance(fixed_dt, bool) or not isinstance(fixed_dt, (int, float))
                                 or not math.isfinite(fixed_dt) or fixed_dt <= 0 or fixed_dt > t_end):
        raise InputError("fixed_dt", "a number in (0, t_end]", fixed_dt)
    if output_times is not None:
        ot = np.asarray(output_times, dtype=float)
        if ot.ndim != 1 or not np.all(np.isfinite(ot)) or np.any(ot < 0) or np.any(ot > t_end) \
                or np.any(np.diff(ot) <= 0):
            raise InputError("output_times", "increasing times in [0, t_end]", output_times)


def initial_state(problem: ChannelProblem, points: int, initial="rest", initial_thermal_velocity=None,
                  steady=None):
    """Nodal (U, V) to start from.

    ``"rest"``: U = 0 and a uniform V (``initial_thermal_velocity``, by default the
    uniform V with the steady pressure: V = √(P₀ΔH/3t)); ``"steady"``: the steady
    solver's state; a callable ``f(Y) -> (U, V)``: any profiles (V > 0).
    """
    grid = chebyshev_grid(points)
    if isinstance(initial, str) and initial == "rest":
        if initial_thermal_velocity is None:
            if steady is None:
                raise InputError("initial_thermal_velocity", "a positive number (no steady state to take it from)", None)
            initial_thermal_velocity = math.sqrt(steady.scalars["pressure"] * problem.free_space / (3.0 * problem.t))
        v0 = initial_thermal_velocity
        if isinstance(v0, bool) or not isinstance(v0, (int, float)) or not math.isfinite(v0) or not 0 < v0 <= 1e6:
            raise InputError("initial_thermal_velocity", "a number in (0, 1e6]", v0)
        return np.zeros(grid.n + 1), np.full(grid.n + 1, float(v0))
    if isinstance(initial, str) and initial == "steady":
        if steady is None:
            raise InputError("initial", "'rest' or a callable when the steady state is not solved", initial)
        ev = steady.evaluate(grid.y)
        return ev["flow_velocity"].copy(), ev["thermal_velocity"].copy()
    if callable(initial):
        u, v = (np.asarray(a, dtype=float) * np.ones_like(grid.y) for a in initial(grid.y.copy()))
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(v)) and np.all(v > 0)):
            raise InputError("initial", "profiles with finite U and finite V > 0", "callable")
        return u, v
    raise InputError("initial", "'rest', 'steady' or a callable Y -> (U, V)", initial)


def _development_time(times, discharge, target, tol=0.01):
    """First time after which |discharge/target − 1| ≤ tol for the rest of the record (NaN if never)."""
    if not math.isfinite(target) or target == 0:
        return math.nan
    dev = np.abs(np.asarray(discharge) / target - 1.0)
    if dev[-1] > tol:
        return math.nan
    out = np.nonzero(dev > tol)[0]
    if len(out) == 0:
        return float(times[0])
    i = out[-1]  # last point outside; crossing between i and i + 1, linear in the deviation
    t0, t1, d0, d1 = times[i], times[i + 1], dev[i], dev[i + 1]
    return float(t0 + (d0 - tol) / (d0 - d1) * (t1 - t0))


def default_points(problem: ChannelProblem) -> int:
    r"""Chebyshev intervals that resolve the shear band: 16·⌈0.5/ℓ_A⌉ in [48, 256].

    ℓ_A = (rδ²/4γ)^{1/3} is the Airy length over which V decays into the plug
    (docs/validation.md: the band is about 4.5 ℓ_A thick); the collocation error
    falls geometrically with the points per ℓ_A.
    """
    if problem.gamma == 0:
        return 48
    ell = (problem.r * problem.delta ** 2 / (4.0 * problem.gamma)) ** (1.0 / 3.0)
    return int(min(256, max(48, 16 * math.ceil(0.5 / ell))))


def _default_output_times(t_end):
    return np.unique(np.r_[0.0, np.geomspace(min(1e-2, t_end), t_end, 60)])


def solve_transient(problem: ChannelProblem, t_end: float = 1e3, *, initial="rest",
                    initial_thermal_velocity: float | None = None, points: int | None = None,
                    rtol: float = 1e-4, atol: float = 1e-9, dt_initial: float = 1e-4, dt_max: float | None = None,
                    fixed_dt: float | None = None, output_times=None, stop_at_steady: bool = True,
                    steady_tol: float = 1e-10, collapse_fraction: float = 1e-6, runaway_factor: float = 1e6,
                    source=None, steady=True, newton_tol: float = 1e-10, max_newton: int = 25,
                    checkpoint=None, checkpoint_every: float = 30.0, progress: bool = False) -> TransientSolution:
    r"""Integrate the transient channel equations (module docstring; derived in docs/model.md, Transient flow) in time.

    Parameters
    ----------
    problem : ChannelProblem
        The physics (any walls, slip included).
    t_end : float
        Last time τ (units √(h/g)).
    initial : {"rest", "steady"} or callable
        Start from rest with uniform V, from the steady solver's state, or from
        ``initial(Y) -> (U, V)`` (see :func:`initial_state`).
    initial_thermal_velocity : float, optional
        The uniform V of ``"rest"`` (units √(gh)); default the V whose pressure is
        the steady one, √(P₀ΔH/3t).
    points : int, optional
        Chebyshev intervals (even: Y = 1/2 is a point). Default
        :func:`default_points`: about 8 points per Airy length of the band, which puts
        the steady state within 1e-7 of the steady solver on the paper's cases.
    rtol, atol : float
        Local error tolerances, relative and absolute (units √(gh)), of U and V; the
        relative part uses at least 10⁻³ of each field's maximum.
    dt_initial, dt_max : float
        First and largest step (``dt_max`` default t_end/10).
    fixed_dt : float, optional
        Constant step instead of the controller (for convergence studies).
    output_times : array_like, optional
        Snapshot times (default 0 and 60 log-spaced times up to t_end); the final
        state is always a snapshot.
    stop_at_steady : bool
        Stop when max(|ΔU|/max|U|, |Δ ln V|)/Δτ < ``steady_tol``.
    collapse_fraction, runaway_factor : float
        Stop with outcome "collapse" when max V < collapse_fraction · initial max V,
        or "runaway" when max V > runaway_factor · initial max V.
    source : callable, optional
        ``source(τ) -> (S_U, S_z)`` nodal forcing added to ∂τU and ∂τz
        (manufactured solutions).
    steady : bool or ChannelSolution
        Solve (True), give, or skip (False) the steady state used for the default
        initial V, the development time and the final comparison.
    newton_tol, max_newton : float, int
        Newton tolerance (on U relative and ln V) and iteration limit per stage.
    checkpoint : path, optional
        File (``.npz``) to which the run state is written every ``checkpoint_every``
        seconds of wall time, at snapshots and on interruption; an existing
        checkpoint of the same run is resumed (the result is identical to an
        uninterrupted run).
    progress : bool
        A tqdm bar on simulated time.

    Returns
    -------
    TransientSolution

    Raises
    ------
    InputError
        Bad arguments (named, with their range).
    SolverError
        The step size underflowed (the message gives τ and the Newton failure).
    """
    import json
    import os
    import time as _time
    from pathlib import Path

    if not isinstance(problem, ChannelProblem):
        raise InputError("problem", "a ChannelProblem", type(problem).__name__)
    if points is None:
        points = default_points(problem)
    if dt_max is None:
        dt_max = t_end / 10.0 if (isinstance(t_end, (int, float)) and math.isfinite(t_end) and t_end > 0) else 1.0
    _check_numerics(points, t_end, rtol, atol, dt_initial, dt_max, fixed_dt, steady_tol, collapse_fraction,
                    output_times)
    steady_sol = None
    if steady is True:
        from .solution import solve_steady

        try:
            steady_sol = solve_steady(problem)
        except SolverError:
            steady_sol = None
    elif steady is not False and steady is not None:
        steady_sol = steady
    out_times = _default_output_times(t_end) if output_times is None else np.asarray(output_times, dtype=float)
    numerics = dict(t_end=float(t_end), points=int(points), rtol=rtol, atol=atol, dt_initial=dt_initial,
                    dt_max=float(dt_max), fixed_dt=fixed_dt if fixed_dt is None else float(fixed_dt),
                    stop_at_steady=bool(stop_at_steady), steady_tol=steady_tol, collapse_fraction=collapse_fraction,
                    runaway_factor=runaway_factor, newton_tol=newton_tol, max_newton=max_newton,
                    initial=initial if isinstance(initial, str) else "callable",
                    initial_thermal_velocity=initial_thermal_velocity)
    disc = Discretisation(problem, points)
    grid, m = disc.grid, disc.m
    meta = json.dumps({"problem": problem.to_dict(), "numerics": numerics,
                       "output_times": [float(x) for x in out_times], "source": source is not None}, sort_keys=True)

    # ---- state ---------------------------------------------------------------------------
    ck = Path(checkpoint) if checkpoint is not None else None
    resumed = False
    if ck is not None and ck.exists():
        try:
            with np.load(ck, allow_pickle=False) as z:
                saved = {k: z[k] for k in z.files}
        except Exception:  # noqa: BLE001 (a torn or foreign file: start again)
            saved = None
        if saved is not None:
            if str(saved["meta"]) != meta:
                raise InputError("checkpoint", "a checkpoint of this same run (delete it to start again)", str(ck))
            resumed = True
    if resumed:
        tau, dt = float(saved["tau"]), float(saved["dt"])
        y = saved["y"].copy()
        counters = {k: int(v) for k, v in zip(("steps", "rejected", "newton_iterations", "next_out"), saved["counters"])}
        cum = saved["cum"].copy()
        series = {k: list(saved["series"][i]) for i, k in enumerate(SERIES)}
        snap_t = list(saved["snap_t"])
        snap_u = list(saved["snap_u"])
        snap_v = list(saved["snap_v"])
        e0 = float(saved["e0"])
        vmax0 = float(saved["vmax0"])
    else:
        u0, v0 = initial_state(problem, points, initial, initial_thermal_velocity, steady_sol)
        y = np.r_[u0, np.log(v0)]  # frame velocity 0 at τ = 0
        tau, dt = 0.0, float(fixed_dt if fixed_dt is not None else dt_initial)
        counters = dict(steps=0, rejected=0, newton_iterations=0, next_out=0)
        cum = np.zeros(4)
        series = {k: [] for k in SERIES}
        snap_t, snap_u, snap_v = [], [], []
        er = disc.energy_rates(y, tau=0.0)
        e0 = er["kinetic_energy"] + er["fluctuation_energy"]
        vmax0 = float(np.max(v0))

    def record(y_now, tau_now, dt_now, rate):
        er = disc.energy_rates(y_now, tau=tau_now)
        u_now, w_now = disc.split(y_now)
        u_now = u_now + disc.frame_velocity(tau_now)
        v_now = np.exp(w_now)
        row = dict(time=tau_now, step_size=dt_now, mean_flow_velocity=er["gravity_work_rate"],
                   center_flow_velocity=float(u_now[m // 2]), pressure=disc.pressure(w_now),
                   max_thermal_velocity=float(v_now.max()), min_thermal_velocity=float(v_now.min()),
                   kinetic_energy=er["kinetic_energy"], fluctuation_energy=er["fluctuation_energy"],
                   gravity_work=cum[0], dissipation=cum[1], wall_loss=cum[2], slip_work=cum[3],
                   # the slip work moves energy from U to V (slip heating): no term of the total
                   budget_residual=er["kinetic_energy"] + er["fluctuation_energy"] - e0
                   - (cum[0] - cum[1] - cum[2]),
                   rate_of_change=rate)
        for k in SERIES:
            series[k].append(float(row[k]))

    def snapshot(y_now, tau_now):
        u_now, w_now = disc.split(y_now)
        snap_t.append(tau_now)
        snap_u.append(u_now + disc.frame_velocity(tau_now))
        snap_v.append(np.exp(w_now))

    def save():
        if ck is None:
            return
        tmp = ck.with_name(ck.name + ".tmp.npz")
        np.savez(tmp, meta=np.array(meta), tau=tau, dt=dt, y=y,
                 counters=np.array([counters[k] for k in ("steps", "rejected", "newton_iterations", "next_out")]),
                 cum=cum, series=np.array([series[k] for k in SERIES], dtype=float),
                 snap_t=np.array(snap_t, dtype=float), snap_u=np.array(snap_u, dtype=float).reshape(-1, m),
                 snap_v=np.array(snap_v, dtype=float).reshape(-1, m), e0=e0, vmax0=vmax0)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, ck)

    if not resumed:
        record(y, 0.0, 0.0, math.inf)
        if len(out_times) and out_times[0] == 0.0:
            snapshot(y, 0.0)
            counters["next_out"] = 1

    outcome = "end_time"
    bar = None
    if progress:
        from tqdm import tqdm

        # tqdm puts its own ", " before a postfix: the format must not add another
        bar = tqdm(total=float(t_end), initial=tau, unit="τ", desc="transient",
                   bar_format="{l_bar}{bar}| τ = {n:.4g}/{total:.4g} [{elapsed}<{remaining}{postfix}]")
    last_save = _time.monotonic()
    g = SDIRK_GAMMA
    from threadpoolctl import threadpool_limits

    # The dense systems are small (≤ 1026 rows): BLAS threads only fight each other
    # (measured 10x slower with 2 threads on this 2-core machine).
    limiter = threadpool_limits(limits=1, user_api="blas")
    try:
        while True:
            # outcomes already reached by the last accepted state (also on resume)
            vmax = series["max_thermal_velocity"][-1]
            if vmax < collapse_fraction * vmax0:
                outcome = "collapse"
                break
            if vmax > runaway_factor * vmax0:
                outcome = "runaway"
                break
            if stop_at_steady and series["rate_of_change"][-1] < steady_tol:
                outcome = "steady"
                break
            if tau >= t_end * (1 - 1e-14):
                outcome = "end_time"
                break
            step = dt
            hit = False
            k_out = counters["next_out"]
            if k_out < len(out_times) and tau + step >= out_times[k_out] - 1e-12 * max(1.0, out_times[k_out]):
                step, hit = out_times[k_out] - tau, True
            if tau + step > t_end:
                step, hit = t_end - tau, hit
            try:
                y_new, stages, err = _sdirk2_step(disc, y, tau, step, source, newton_tol, max_newton)
            except _NewtonFailure as exc:
                if fixed_dt is not None:
                    raise SolverError(f"Newton failed at τ = {tau:.6g} with the fixed step {step:.3g}: {exc}") from None
                counters["rejected"] += 1
                if counters["rejected"] > 200 and counters["rejected"] > counters["steps"] / 4:
                    vr = series["min_thermal_velocity"][-1] / series["max_thermal_velocity"][-1]
                    save()
                    raise SolverError(
                        f"the time step keeps failing at τ = {tau:.6g} ({counters['rejected']} rejected steps; "
                        f"min V / max V = {vr:.1e}): a plug this cold is beyond double precision in this "
                        "formulation (the viscosity ∝ 1/V spans more than 1e10); see docs/user-guide.md") from None
                dt = step / 4.0
                if dt < 1e-13 * max(1.0, tau):
                    raise SolverError(f"step size underflow at τ = {tau:.6g}: {exc}") from None
                continue
            if fixed_dt is None:
                u_a, w_a = disc.split(y)
                u_b, w_b = disc.split(y_new)
                # errors in U and in V = e^w (δV = V δw), each relative to the field where
                # it matters, with a floor of 1e-3 of its maximum: in a cooling plug ln V
                # races down at a rate ∝ 1/V, which nobody needs resolved to rtol.
                ua = np.maximum(np.abs(u_a), np.abs(u_b))
                va = np.exp(np.maximum(w_a, w_b))
                v_new = np.exp(w_b)
                sc = np.r_[atol + rtol * np.maximum(ua, 1e-3 * ua.max()),
                           (atol + rtol * np.maximum(va, 1e-3 * va.max())) / v_new]
                en = float(np.sqrt(np.mean((err / sc) ** 2)))
                fac = 0.9 * en ** -0.5 if en > 0 else 4.0
                if en > 1.0:
                    counters["rejected"] += 1
                    dt = step * max(0.2, fac)
                    if dt < 1e-13 * max(1.0, tau):
                        raise SolverError(f"step size underflow at τ = {tau:.6g} (error estimate {en:.3g})")
                    continue
                dt_new = step * min(4.0, max(0.2, fac))
                dt = min(max(dt, dt_new) if hit else dt_new, dt_max)
            counters["steps"] += 1
            counters["newton_iterations"] += stages[0].iterations + stages[1].iterations
            r1, r2 = (disc.energy_rates(s.y, tau=tau + c * step) for s, c in zip(stages, (g, 1.0)))
            cum += step * np.array([(1 - g) * r1[k] + g * r2[k] for k in _RATE_KEYS])
            u_a, w_a = disc.split(y)
            u_b, w_b = disc.split(y_new)
            rate = max(np.max(np.abs(u_b - u_a)) / max(np.max(np.abs(u_b)), 1e-300), np.max(np.abs(w_b - w_a))) / step
            tau += step
            if hit and abs(tau - out_times[k_out]) < 1e-9 * max(1.0, tau):
                tau = float(out_times[k_out])
            y = y_new
            record(y, tau, step, rate)
            if hit and counters["next_out"] < len(out_times) and tau >= out_times[counters["next_out"]]:
                snapshot(y, tau)
                counters["next_out"] += 1
                if ck is not None:
                    save()
                    last_save = _time.monotonic()
            if ck is not None and _time.monotonic() - last_save > checkpoint_every:
                save()
                last_save = _time.monotonic()
            if bar is not None:  # tqdm redraws at most every mininterval
                bar.set_postfix_str(f"Δτ={step:.2g}, Q={series['mean_flow_velocity'][-1]:.5g}", refresh=False)
                bar.update(min(tau, float(t_end)) - bar.n)
        if bar is not None:
            # the run may stop before t_end (steady state, collapse, runaway): the bar then ends at 100 %
            # of the time actually run, with the outcome in place of the step size
            bar.total = max(min(tau, float(t_end)), bar.n)
            bar.set_postfix_str(f"{outcome.replace('_', ' ')}" + (f" before t_end = {float(t_end):.4g}"
                                                                 if tau < float(t_end) * (1 - 1e-14) else ""),
                                refresh=False)
            bar.update(bar.total - bar.n)
            bar.refresh()
    except KeyboardInterrupt:
        save()
        raise
    finally:
        limiter.restore_original_limits()
        if bar is not None:
            bar.close()
    if not snap_t or snap_t[-1] != tau:
        snapshot(y, tau)
    save()

    comparison = {}
    dev = math.nan
    if steady_sol is not None:
        sc_ = steady_sol.scalars
        comparison = {
            "pressure": series["pressure"][-1] / sc_["pressure"] - 1.0,
            "center_flow_velocity": series["center_flow_velocity"][-1] / sc_["center_flow_velocity"] - 1.0,
            "mean_flow_velocity": series["mean_flow_velocity"][-1] / sc_["mean_flow_velocity"] - 1.0,
        }
        dev = _development_time(series["time"], series["mean_flow_velocity"], sc_["mean_flow_velocity"])
    return TransientSolution(
        problem=problem, y=grid.y.copy(), times=np.array(snap_t), flow_velocity=np.array(snap_u),
        thermal_velocity=np.array(snap_v), series={k: np.array(v) for k, v in series.items()}, outcome=outcome,
        outcome_time=float(tau), development_time=dev, steady=steady_sol, comparison=comparison, numerics=numerics,
        stats=dict(steps=counters["steps"], rejected=counters["rejected"],
                   newton_iterations=counters["newton_iterations"], resumed=int(resumed)),
    )


# ---------------------------------------------------------------------------------------------
# The discrete steady state and the spectrum of the linearised operator
# ---------------------------------------------------------------------------------------------
def discrete_steady_state(problem: ChannelProblem, points: int | None = None, *, guess=None, source=None,
                          tol: float = 1e-13, max_iter: int = 60):
    """The steady state of the collocated equations, by Newton's method.

    ``guess`` is a nodal (U, V) pair (default: the steady solver's state);
    ``source`` a pair (S_U, S_z) of time-independent forcings. Returns the state
    vector ``[U, ln V]`` on :func:`chebyshev_grid` ``(points)``.
    """
    if points is None:
        points = default_points(problem)
    disc = Discretisation(problem, points)
    m = disc.m
    if guess is None:
        from .solution import solve_steady

        ev = solve_steady(problem).evaluate(disc.grid.y)
        guess = (ev["flow_velocity"], ev["thermal_velocity"])
    y = np.r_[np.asarray(guess[0], float), np.log(np.asarray(guess[1], float))]
    prev = math.inf
    for _ in range(max_iter):
        (fu, gz, _), (fu_u, fu_w, gz_u, gz_w), _ = disc.jacobians(y)
        if source is not None:
            fu, gz = fu + source[0], gz + source[1]
        res = np.r_[fu, gz]
        jac = np.block([[fu_u, fu_w], [gz_u, gz_w]])
        bidx, brows = disc.boundary_jacobian(y)
        jac[bidx] = brows
        res[bidx] = disc.boundary_residual(y)
        dy = np.linalg.solve(jac, -res)
        big = np.max(np.abs(dy[m:]))
        if big > 2.0:
            dy *= 2.0 / big
        y = y + dy
        size = max(np.max(np.abs(dy[:m])) / (1.0 + np.max(np.abs(y[:m]))), np.max(np.abs(dy[m:])))
        # converged, or at the round-off floor (the updates stopped shrinking below 1e-9)
        if size < tol or (size < 1e-9 and size > 0.5 * prev):
            return y
        prev = size
    raise SolverError(f"Newton on the discrete steady state did not converge in {max_iter} iterations")


@dataclass(frozen=True)
class StabilityResult:
    """Spectrum of the transient equations linearised about the steady state.

    Perturbations evolve as e^{λτ} (τ in units √(h/g)).

    Attributes
    ----------
    eigenvalues : ndarray (complex)
        Finite eigenvalues, the least stable first.
    slowest_decay_rate : float
        −Re λ₁ (> 0 when the steady state is linearly stable; units √(g/h)).
    growth_rate : float
        max(0, Re λ₁).
    stable : bool
        Re λ₁ < 0.
    y : ndarray
        Chebyshev points.
    mode_flow_velocity, mode_thermal_velocity : ndarray (complex)
        The least stable mode: δU and δV = V·δ(ln V), scaled to max |δU| + max |δV| = 1.
    parity : ndarray of int
        Per eigenvalue: +1 for a mode symmetric about Y = 1/2, −1 antisymmetric (with
        equal walls every mode is one or the other: each gets the parity of its larger
        part), 0 for every mode with unequal walls. A symmetric start (such as rest)
        excites only +1 modes.
    points : int
    """

    eigenvalues: np.ndarray = field(repr=False)
    slowest_decay_rate: float
    growth_rate: float
    stable: bool
    y: np.ndarray = field(repr=False)
    mode_flow_velocity: np.ndarray = field(repr=False)
    mode_thermal_velocity: np.ndarray = field(repr=False)
    parity: np.ndarray = field(repr=False)
    points: int

    @property
    def slowest_symmetric_decay_rate(self) -> float:
        """−Re λ of the least stable mode symmetric about Y = 1/2 (what a symmetric start shows)."""
        sym = self.eigenvalues[self.parity == 1]
        return float(-sym[0].real) if len(sym) else math.nan


def linear_stability(problem: ChannelProblem, points: int | None = None) -> StabilityResult:
    r"""Eigenvalues of M δẏ = J δy about the discrete steady state.

    J is the Jacobian of the collocated right-hand sides (∂τU, ∂τz) with respect to
    (U, ln V), with the wall conditions (linearised, with slip heating) as its boundary rows; M is the
    Jacobian of (U, z) with respect to (U, ln V) (identity for U, the rank-one
    corrected (1+6t)I − 3t·1·(2wV²/Q)ᵀ for z) with zero boundary rows, so the
    wall rows give infinite eigenvalues, which are dropped. The generalised problem
    is solved by QZ (:func:`scipy.linalg.eig`).
    """
    if points is None:
        points = default_points(problem)
    disc = Discretisation(problem, points)
    m = disc.m
    y = discrete_steady_state(problem, points)
    (_, _, _), (fu_u, fu_w, gz_u, gz_w), z_w = disc.jacobians(y)
    bidx, brows = disc.boundary_jacobian(y)
    jac = np.block([[fu_u, fu_w], [gz_u, gz_w]])
    mass = np.block([[np.eye(m), np.zeros((m, m))], [np.zeros((m, m)), z_w]])
    jac[bidx] = brows
    mass[bidx] = 0.0
    lam, vec = scipy.linalg.eig(jac, mass)
    finite = np.isfinite(lam) & (np.abs(lam) < 1e14)
    lam, vec = lam[finite], vec[:, finite]
    order = np.argsort(-lam.real)
    lam, vec = lam[order], vec[:, order]
    if problem.symmetric:
        # equal walls: the operator commutes with the reflection Y -> 1 - Y, so every mode is symmetric
        # or antisymmetric, and each is labelled by whichever part of it is larger. A threshold on the
        # other part would mislabel modes whose round-off (in a cold plug, 1e-6 of the mode) depends on
        # the BLAS's summation order.
        flip = np.r_[np.arange(m)[::-1], m + np.arange(m)[::-1]]
        odd = np.linalg.norm(vec - vec[flip], axis=0)
        even = np.linalg.norm(vec + vec[flip], axis=0)
        parity = np.where(odd <= even, 1, -1)
    else:
        parity = np.zeros(len(lam), dtype=int)  # unequal walls: no reflection symmetry
    v0 = np.exp(y[m:])
    du, dv = vec[:m, 0], v0 * vec[m:, 0]
    scale = np.max(np.abs(du)) + np.max(np.abs(dv))
    k = np.argmax(np.abs(du) + np.abs(dv))
    phase = (du + dv)[k] / abs((du + dv)[k]) if abs((du + dv)[k]) > 0 else 1.0
    lead = float(lam[0].real)
    return StabilityResult(eigenvalues=lam, slowest_decay_rate=-lead, growth_rate=max(0.0, lead), stable=lead < 0,
                           y=disc.grid.y.copy(), mode_flow_velocity=du / scale / phase,
                           mode_thermal_velocity=dv / scale / phase, parity=parity, points=points)
