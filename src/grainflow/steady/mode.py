r"""The result type shared by every steady solver, and the pieces they share.

Every method solves the half-channel principal eigenproblem in the centre
coordinate :math:`\xi = 1/2 - Y \in [0, 1/2]`:

.. math::

    -\phi'' + \beta\phi = \mu\,\xi^2\phi, \qquad \phi'(0) = 0, \qquad
    \phi'(1/2) + \kappa_w\,\phi(1/2) = 0,

with :math:`\beta = \gamma/(r\delta^2)` and :math:`\kappa_w = a(1-e_w^2)/(2r\delta)`
(the wall condition [14] written at :math:`\xi = 1/2`, where :math:`d/dY = -d/d\xi`).
The principal eigenvalue :math:`\mu_1` is the only one with :math:`\phi > 0`
(Sturm oscillation theorem); :math:`P_0 = t/(\delta\sqrt{q r\mu_1})`.

Sturm bracketing. With the Prüfer angle :math:`\phi = \rho\sin\theta`,
:math:`\phi' = \rho\cos\theta`, :math:`\theta(0) = \pi/2`, the end angle
:math:`\theta(1/2;\mu)` increases strictly with μ, can only cross multiples of π
upwards, and the k-th eigenvalue is where it equals
:math:`\theta_T + (k-1)\pi`, :math:`\theta_T = \pi/2 + \arctan\kappa_w \in [\pi/2, \pi)`.
So for μ below μ1 the mismatch :math:`G = \cos(\theta - \arctan\kappa_w)` is
positive and φ has no zero; between μ1 and μ2 either G < 0 without a zero or φ
has a zero. A bracket with G(μ_lo) > 0, G(μ_hi) < 0 and no zero of φ at μ_hi
contains μ1 and nothing else: the principal mode by construction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from ..errors import SolverError


@dataclass(frozen=True)
class PrincipalMode:
    r"""Principal eigenpair of the half-channel problem, as found by one method.

    Attributes
    ----------
    eigenvalue : float
        :math:`\mu_1`.
    xi : ndarray, shape (n,)
        Nodes in :math:`\xi = 1/2 - Y`, increasing from 0 (centre) to 1/2 (wall).
    phi, dphi : ndarray, shape (n,)
        Eigenfunction and :math:`d\phi/d\xi` at the nodes, scaled to max φ = 1.
    method : str
        Registry name of the method.
    success : bool
        Whether the method vouches for the result.
    message : str
        Why not, if not; otherwise a short summary.
    eigenvalue_error : float
        Estimated relative error of μ (difference from a coarser solve); nan if unknown.
    n_shots : int
        Number of integrations of the ODE across the half channel.
    """

    eigenvalue: float
    xi: np.ndarray
    phi: np.ndarray
    dphi: np.ndarray
    method: str
    success: bool = True
    message: str = ""
    eigenvalue_error: float = float("nan")
    n_shots: int = 0
    info: dict = field(default_factory=dict)

    @property
    def n_nodes(self) -> int:
        return int(self.xi.size)


def robin_frequency(kappa_w: float) -> float:
    r"""Root ω ∈ [0, π) of :math:`\omega\tan(\omega/2) = \kappa_w`.

    :math:`\omega^2` is the principal eigenvalue of :math:`-\phi'' = \nu\phi` on
    [0, 1/2] with the problem's boundary conditions.
    """
    if kappa_w == 0:
        return 0.0
    f = lambda w: w * math.sin(w / 2) - kappa_w * math.cos(w / 2)  # noqa: E731
    return brentq(f, 0.0, math.pi, xtol=1e-15, rtol=4 * np.finfo(float).eps)


def eigenvalue_lower_bound(beta: float, kappa_w: float, slip_heating: float = 0.0) -> float:
    r"""Strict lower bound :math:`4(\beta + \omega^2) < \mu_1`.

    From the Rayleigh quotient, since :math:`\xi^2 < 1/4` on the half channel. With slip
    heating (λ = ``slip_heating`` > 0, wall condition :math:`\phi' + (\kappa_w - \lambda\mu)\phi = 0`)
    the quotient's weight gains the point mass λ at the wall, and the bound is 4ν with ν the
    principal eigenvalue of :math:`-\phi'' + \beta\phi = \nu\phi`,
    :math:`\phi' + (\kappa_w - 4\lambda\nu)\phi = 0` at the wall (:func:`slip_bound`).
    """
    if slip_heating > 0:
        return 4.0 * slip_bound(beta, kappa_w, slip_heating)
    return 4.0 * (beta + robin_frequency(kappa_w) ** 2)


def slip_bound(beta: float, kappa_w: float, slip_heating: float) -> float:
    r"""ν of :func:`eigenvalue_lower_bound` with slip heating λ > 0.

    φ = cos ωξ (ν = β + ω²) or cosh ϖξ (ν = β − ϖ²): the wall condition reads
    s(ν) = κ_w − 4λν with s = ω tan(ω/2), or −ϖ tanh(ϖ/2); s(ν) + 4λν − κ_w increases
    from below zero at ν = 0 to +∞ at β + π², so ν is its one root there.
    """
    lam = slip_heating
    if 4.0 * lam * beta - kappa_w >= 0:  # s(beta) = 0: the root is at or below beta, phi = cosh
        def g(nu):
            om = math.sqrt(beta - nu)
            return -om * math.tanh(om / 2) + 4.0 * lam * nu - kappa_w

        return brentq(g, 0.0, beta, xtol=1e-300, rtol=4 * np.finfo(float).eps) if g(beta) > 0 else beta

    def h(om):  # the sign of s + 4 lam nu - kappa_w on [0, pi], without the pole of tan
        return om * math.sin(om / 2) - (kappa_w - 4.0 * lam * (beta + om * om)) * math.cos(om / 2)

    om = brentq(h, 0.0, math.pi, xtol=1e-15, rtol=4 * np.finfo(float).eps)
    return beta + om * om


def _phase(mu, beta, n_sample=4097, plug_density=0.1):
    """Sample points on [0, 1/2] and the cumulative phase of the mesh density there (see :func:`phase_mesh`)."""
    s = np.linspace(0.0, 0.5, n_sample)
    c = beta - mu * s**2
    w = np.sqrt(np.abs(c)) * np.where(c > 0, plug_density, 1.0) + np.cbrt(2.0 * mu * s) + 16.0
    return s, np.concatenate(([0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(s))))


def mesh_size(mu, beta, steps_per_phase, n_min=24, plug_density=0.1) -> int:
    """Number of steps of :func:`phase_mesh` (without extra points)."""
    _, phase = _phase(mu, beta, plug_density=plug_density)
    return max(n_min, int(math.ceil(phase[-1] * steps_per_phase)))


def phase_mesh(mu, beta, steps_per_phase, n_min=24, extra=None, n_sample=4097, plug_density=0.1):
    r"""Nodes on [0, 1/2] equidistributing the local rate of change of the solution.

    The density is :math:`\omega(\xi) = f\sqrt{|c|} + (2\mu\xi)^{1/3} + 2`,
    :math:`c = \beta - \mu\xi^2`: the WKB growth or oscillation rate, the Airy
    scale that takes over near the turning point :math:`c = 0`, and a floor (16) for
    smooth solutions. In the plug (c > 0) f = 0.1, else 1: there the wanted
    solution is the growing exponential, whose direction errors decay as the
    integration proceeds outwards, and Magnus steps are exact for constant c,
    so a tenth of the density gives the same eigenvalue accuracy (measured).
    With slip heating the mode may live in a plug next to the wall (a wall-heated
    layer): ``plug_density`` = 1 then resolves the plug like a band.
    Points of ``extra`` (in [0, 1/2]) are added.
    """
    s, phase = _phase(mu, beta, n_sample, plug_density)
    n = max(n_min, int(math.ceil(phase[-1] * steps_per_phase)))
    xi = np.interp(np.linspace(0.0, phase[-1], n + 1), phase, s)
    xi[0], xi[-1] = 0.0, 0.5
    if extra is not None and len(extra):
        xi = np.union1d(xi, np.clip(np.asarray(extra, dtype=float), 0.0, 0.5))
        keep = np.concatenate(([True], np.diff(xi) > 1e-13))
        xi = xi[keep]
        xi[-1] = 0.5
    return xi


def count_sign_changes(values) -> int:
    """Number of interior zeros of a sampled function (sign changes between nodes)."""
    v = np.asarray(values)
    return int(np.count_nonzero(v[1:] * v[:-1] < 0) + np.count_nonzero(v[1:-1] == 0))


def bracket_principal(shot, mu_lo, max_iter=400):
    r"""Bracket :math:`\mu_1` by the Sturm criterion.

    Parameters
    ----------
    shot : callable
        ``shot(mu) -> (G, zeros)`` with G > 0 below μ1 and ``zeros`` the number
        of interior zeros of φ.
    mu_lo : float
        A value below μ1 (G > 0, no zero).

    Returns
    -------
    (mu_lo, mu_hi, n_shots) with G(mu_lo) > 0 and G(mu_hi) <= 0, no zero at either.
    """
    g, z = shot(mu_lo)
    n = 1
    if not (g > 0 and z == 0):
        raise SolverError(f"lower eigenvalue bound {mu_lo:.6g} is not below the principal mode")
    mu_hi = 2.0 * mu_lo if mu_lo > 0 else 1.0
    for _ in range(max_iter):
        g, z = shot(mu_hi)
        n += 1
        if z == 0 and g > 0:
            mu_lo, mu_hi = mu_hi, 2.0 * mu_hi
        elif z == 0:
            return mu_lo, mu_hi, n
        else:  # past a higher mode: come back towards mu_lo
            mu_hi = 0.5 * (mu_lo + mu_hi)
    raise SolverError("could not bracket the principal eigenvalue")
