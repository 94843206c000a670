"""A generic BVP solver with P0 as a free parameter converges to a wrong mode; grainflow does not."""

import numpy as np
import pytest
from scipy.integrate import solve_bvp

import grainflow
from grainflow import ChannelProblem

DELTA, EW, DH = 0.01, 0.66, 0.1


def _solve_bvp_flat_guess(gamma):
    p = ChannelProblem(gamma=gamma, delta=DELTA, free_space=DH, wall_restitution=EW)
    alpha = 1.0 / p.wall_robin

    def rhs(y, s, par):  # s = (V, V', int_0^Y V^2) on the half channel 0 <= Y <= 1/2
        (p0,) = par
        k = (p.t / p.r) / p.delta**2 * ((p.t / p.q) * ((0.5 - y) / p0) ** 2 - p.gamma / p.t)
        return np.vstack([s[1], -k * s[0], s[0] ** 2])

    def bc(sa, sb, par):
        (p0,) = par
        return np.array([sa[0] - alpha * sa[1], sb[1], sa[2], sb[2] - p0 * p.free_space / (6 * p.t)])

    y = np.linspace(0, 0.5, 101)
    guess = np.vstack([np.full_like(y, 0.3), np.zeros_like(y), 0.09 * y])
    with np.errstate(all="ignore"):
        res = solve_bvp(rhs, bc, y, guess, p=[1.5], tol=1e-8, max_nodes=100000)
    return res


@pytest.mark.parametrize("gamma", [0.0, 0.01])
def test_solve_bvp_converges_to_wrong_mode(gamma):
    res = _solve_bvp_flat_guess(gamma)
    right = grainflow.solve(gamma=gamma, delta=DELTA, free_space=DH, wall_restitution=EW)
    assert res.status == 0 and res.success  # it says it converged ...
    p0_bvp = res.p[0]
    assert abs(p0_bvp / right.pressure - 1) > 0.3  # ... to a different eigenvalue
    v = res.sol(np.linspace(0, 0.5, 2001))[0]
    assert np.any(v[1:] * v[:-1] < 0) or v[0] < 0  # sign-changing: a higher, unphysical mode
    assert np.all(right.thermal_velocity > 0)
    if gamma == 0.0:
        assert right.pressure == pytest.approx(7.1253584126, rel=1e-10)
    print(f"gamma={gamma}: solve_bvp P0={p0_bvp:.4f} V(wall)={v[0]:.4f}; grainflow P0={right.pressure:.6f}")
