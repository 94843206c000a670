"""A manufactured solution of the transient equations (docs/model.md, Transient flow), written out by hand.

U*(Y, τ) = A(τ) sin(πY) (no slip),
w*(Y, τ) = ln V* = B(τ) + ρ0 Y − (ρ0 + ρ1) Y²/2 + b(τ) cos 2πY  (w' = ρ0 at Y = 0, −ρ1 at Y = 1),

so the wall conditions hold exactly; the forcings S_U = ∂τU* − [∂Y(ηU*') + 1] and
S_z = ∂τz* − G(U*, w*) are evaluated from these formulas, with Q* = ∫V*² by adaptive
quadrature (scipy.integrate.quad), independently of the collocation code.
"""

import math

import numpy as np
from scipy.integrate import quad


class Manufactured:
    def __init__(self, problem, steady=False):
        self.p = problem
        self.r0, self.r1 = problem.wall_robin, problem.wall_robin_right
        self.steady = steady

    # time factors and their derivatives
    def coeffs(self, tau):
        if self.steady:
            return (0.8, 0.0), (-1.0, 0.0), (0.3, 0.0)
        return ((0.8 + 0.3 * math.sin(tau), 0.3 * math.cos(tau)),
                (-1.0 + 0.2 * math.sin(1.3 * tau), 0.26 * math.cos(1.3 * tau)),
                (0.3 * math.cos(tau), -0.3 * math.sin(tau)))

    def w(self, y, tau):
        (_, _), (bb, _), (b, _) = self.coeffs(tau)
        return bb + self.r0 * y - (self.r0 + self.r1) * y * y / 2 + b * np.cos(2 * np.pi * y)

    def u(self, y, tau):
        (a, _), _, _ = self.coeffs(tau)
        return a * np.sin(np.pi * y)

    def exact(self, y, tau):
        return self.u(y, tau), np.exp(self.w(y, tau))

    def source(self, y, tau):
        p = self.p
        t, q, r, d, g, dh = p.t, p.q, p.r, p.delta, p.gamma, p.free_space
        (a, a_t), (bb, bb_t), (b, b_t) = self.coeffs(tau)
        w = self.w(y, tau)
        w_y = self.r0 - (self.r0 + self.r1) * y - 2 * np.pi * b * np.sin(2 * np.pi * y)
        w_yy = -(self.r0 + self.r1) - 4 * np.pi ** 2 * b * np.cos(2 * np.pi * y)
        w_t = bb_t + b_t * np.cos(2 * np.pi * y)
        u_t = a_t * np.sin(np.pi * y)
        u_y = a * np.pi * np.cos(np.pi * y)
        u_yy = -a * np.pi ** 2 * np.sin(np.pi * y)
        wf = lambda s: self.w(s, tau)  # noqa: E731
        big_q = quad(lambda s: math.exp(2 * wf(s)), 0, 1, epsabs=0, epsrel=1e-13, limit=200)[0]
        big_q_t = quad(lambda s: 2 * (bb_t + b_t * math.cos(2 * math.pi * s)) * math.exp(2 * wf(s)), 0, 1,
                       epsabs=1e-15, epsrel=1e-13, limit=200)[0]
        pp = 3 * t / dh * big_q
        v = np.exp(w)
        eta = q * d * pp / (t * v)
        momentum = -eta * w_y * u_y + eta * u_yy + 1.0
        s_u = u_t - momentum
        z_t = (1 + 6 * t) * w_t - 3 * t * big_q_t / big_q
        gz = pp / (t * v) * (r * d * (w_yy + w_y ** 2) + q * d * (u_y / v) ** 2 - g / d)
        return s_u, z_t - gz
