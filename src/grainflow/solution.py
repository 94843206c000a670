r"""Steady channel solution: profiles, derived quantities and validity diagnostics.

From the principal mode φ(ξ) of a solver (ξ = 1/2 − Y) the channel solution is

.. math::

    P_0 = \frac{t}{\delta\sqrt{qr\mu_1}},\qquad
    V = A\phi,\quad A^2 = \frac{P_0\,\Delta H}{6t\int_0^{1/2}\phi^2 d\xi}\ \ \text{([16])},\qquad
    U(Y) = \frac{t}{q\delta P_0}\int_0^Y (\tfrac12 - Y')V\,dY'\ \ \text{([17])},

gap :math:`S = s/h = t\delta V^2/P_0` and :math:`s/d = tV^2/P_0`.

Integrals use the quintic Hermite interpolant of φ built from φ, φ' and
φ'' = (β − μξ²)φ at the solver's nodes, sixth-order accurate like the default
integrator; they are computed by the compiled
:func:`grainflow.steady.fast.derived_scalars`, the same routine the sweeps use.

The mean flow velocity (dimensionless discharge per unit width, the work of gravity)
equals the shear heating plus the wall stresses' work against the slip:
:math:`\int_0^1 U\,dY = \int_0^1\Sigma\,U'\,dY + \Sigma_0 U(0) + (1 - \Sigma_0)U(1)`. The slip
work heats the grains at the walls (slip heating), so the energy budget is

.. math::

    \underbrace{\int_0^1 \frac{t}{q\delta P_0}\Sigma^2 V\,dY}_{\text{shear heating}}
    + \underbrace{\Sigma_0 U(0) + (1 - \Sigma_0) U(1)}_{\text{slip heating}}
    = \underbrace{\int_0^1 \frac{\gamma P_0}{t\delta}V\,dY}_{\text{collisional dissipation}}
    + \underbrace{\frac{r\delta P_0}{t}\,(\kappa_0 V_0 + \kappa_1 V_1)}_{\text{wall losses}}

(units of :math:`\rho (gh)^{3/2}` per unit wall area; every term is reported with every
solution), and the discharge equals dissipation plus wall losses.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np
from scipy.interpolate import BPoly

from . import validate
from .errors import InputError, SolverError
from .problem import PARAMETERS, RIGHT_WALL, ChannelProblem
from .steady import DEFAULT_METHOD, METHODS
from .steady import fast
from .steady.mode import PrincipalMode
from .validate import Interval

#: Scalar outputs: name -> (description, units)
SCALARS = {
    "pressure": ("wall pressure P0 = p/(rho g h)", "1"),
    "eigenvalue": ("principal eigenvalue mu1 of -V'' + beta V = mu xi^2 V", "1"),
    "wall_thermal_velocity": ("V at the wall Y = 0 (both walls when they are equal), vbar/sqrt(g h)", "1"),
    "center_thermal_velocity": ("V on the centreline", "1"),
    "max_thermal_velocity": ("maximum of V", "1"),
    "max_thermal_velocity_position": ("distance from the wall of the maximum of V (units of h)", "1"),
    "center_flow_velocity": ("U on the centreline, u/sqrt(g h)", "1"),
    "mean_flow_velocity": ("mean of U over the channel (discharge / (rho h sqrt(g h))) = shear heating + wall slip work", "1"),
    "wall_gap": ("S = s/h at the wall Y = 0", "1"),
    "center_gap": ("S = s/h on the centreline", "1"),
    "max_gap_over_diameter": ("maximum of s/d (model needs s << d)", "1"),
    "shear_band_thickness": ("distance from the wall Y = 0 where U - U(0) first reaches 99% of max U - U(0) (units of h)", "1"),
    "shear_band_thickness_grains": ("shear-band thickness at the wall Y = 0 in grain diameters", "1"),
    "plug_fraction": ("fraction of the width where V < plug_threshold * max V", "1"),
    "damping_length": ("damping length Lambda = delta sqrt(r/gamma) (units of h; null if gamma = 0)", "1"),
    "wall_stress_ratio": ("wall shear stress over wall pressure at Y = 0, Sigma0/P0", "1"),
    "gradient_length_grains": ("shortest length over which V or U change by their maximum, in grain diameters (sampled at the nodes: a diagnostic)", "1"),
    "shear_heating": ("integrated shear heating, units rho (g h)^(3/2)", "1"),
    "collisional_dissipation": ("integrated collisional dissipation, units rho (g h)^(3/2)", "1"),
    "wall_loss": ("energy absorbed by both walls, units rho (g h)^(3/2)", "1"),
    "eigenvalue_error": ("estimated relative error of the eigenvalue (null if the method gives none)", "1"),
    "zero_stress_position": ("Sigma0: where the shear stress vanishes and U is largest, from the wall Y = 0 (units of h)", "1"),
    "wall_thermal_velocity_right": ("V at the wall Y = 1 (the other wall_* quantities are at Y = 0)", "1"),
    "wall_gap_right": ("S = s/h at the wall Y = 1", "1"),
    "shear_band_thickness_right": ("shear-band thickness at the wall Y = 1 (units of h)", "1"),
    "shear_band_thickness_grains_right": ("shear-band thickness at the wall Y = 1 in grain diameters", "1"),
    "wall_stress_ratio_right": ("wall shear stress over wall pressure at Y = 1, (1 - Sigma0)/P0", "1"),
    "max_flow_velocity": ("largest U (at the zero-stress position; the centreline value when the walls are equal)", "1"),
    "wall_slip_velocity": ("U at the wall Y = 0 (0 without slip)", "1"),
    "wall_slip_velocity_right": ("U at the wall Y = 1 (0 without slip)", "1"),
    "wall_slip_work": ("work of the wall stress against the slip, Sigma0 U(0) + (1 - Sigma0) U(1): the slip heating of the grains at the walls, units rho (g h)^(3/2)", "1"),
}
if tuple(SCALARS) != fast.SCALAR_ORDER:  # the compiled routine returns them in this order
    raise ImportError("grainflow.SCALARS and grainflow.steady.fast.SCALAR_ORDER disagree")
PROFILES = {
    "y": "position across the channel, y/h",
    "thermal_velocity": "V = vbar/sqrt(g h)",
    "flow_velocity": "U = u/sqrt(g h)",
    "gap": "S = s/h",
    "gap_over_diameter": "s/d",
}


@dataclass(frozen=True, eq=False)
class ChannelSolution:
    r"""Steady solution of a :class:`~grainflow.problem.ChannelProblem` on the full channel.

    Profiles are on the output grid ``y`` (0 ≤ Y ≤ 1); scalars are listed in
    :data:`SCALARS`; ``warnings`` lists violated model assumptions (empty if none).
    Use :meth:`evaluate` for profiles at other points.
    """

    problem: ChannelProblem
    mode: PrincipalMode
    y: np.ndarray
    thermal_velocity: np.ndarray
    flow_velocity: np.ndarray
    gap: np.ndarray
    gap_over_diameter: np.ndarray
    scalars: dict
    warnings: tuple
    plug_threshold: float
    # (halves, A, cu, Sigma0): each half (x, phi, dphi/dx, G) runs from the zero-stress point towards
    # the wall Y = 0 (first) or Y = 1 (second; the same object when the walls are equal);
    # V = A phi, U = cu A (G_first(end) - G)
    _running: tuple = field(repr=False)

    def __getattr__(self, name):
        scalars = self.__dict__.get("scalars", {})
        if name in scalars:
            return scalars[name]
        raise AttributeError(name)

    @property
    def method(self) -> str:
        return self.mode.method

    @property
    def solid_fraction(self) -> np.ndarray:
        """φ = ν_cell (1 + s/d)^−3 on ``y``: spheres in Haff's cubic cell, ρ = m/(s + d)³ (ν_cell = π/6).

        The name is the kinetic solver's (:class:`~grainflow.steady.kinetic.KineticSolution`);
        for disks or another reference packing use
        ``grainflow.density.DensityLaw(D, cell_packing).solid_fraction(sol.gap_over_diameter)``.
        """
        from .density import DensityLaw

        return DensityLaw(3).solid_fraction(self.gap_over_diameter)

    @property
    def granular_temperature(self) -> np.ndarray:
        """Θ/(gh) = V²/3 on ``y``: the temperature per degree of freedom of spheres (v̄² = 3Θ), the kinetic solver's name."""
        return self.thermal_velocity**2 / 3.0

    @property
    def plug_interval(self):
        """(Y_start, Y_end) of the central plug, or None."""
        return self.__dict__.get("_plug")

    def evaluate(self, y):
        """Profiles V, U, S at arbitrary points ``y`` in [0, 1] (see :func:`grainflow.steady.fast.interpolate_mode`)."""
        y = validate.real_array("y", y, Interval(0.0, 1.0))
        yy = np.atleast_1d(y).ravel()
        v, u = _profiles(self._running, self.mode.eigenvalue, self.problem.beta, yy)
        v, u = v.reshape(y.shape), u.reshape(y.shape)
        p = self.scalars["pressure"]
        return {"y": y, "thermal_velocity": v, "flow_velocity": u, "gap": self.problem.t * self.problem.delta * v * v / p}

    @cached_property
    def _interp(self):
        """Independent scipy interpolants (BPoly) of the mode: phi and G, for tests and plots."""
        m = self.mode
        d2 = (self.problem.beta - m.eigenvalue * m.xi**2) * m.phi
        phi_i = BPoly.from_derivatives(m.xi, np.column_stack([m.phi, m.dphi, d2]))
        g_i = BPoly.from_derivatives(m.xi, np.column_stack([m.xi * m.phi, m.phi + m.xi * m.dphi, 2 * m.dphi + m.xi * d2]))
        g_i = g_i.antiderivative()
        return {"phi": phi_i, "g": g_i, "amp": self._running[1], "cu": self._running[2]}


    def to_dict(self) -> dict:
        """Parameters, scalars, warnings and profiles as plain JSON-ready Python objects."""

        def clean(x):
            x = float(x)
            return x if math.isfinite(x) else None

        out = {"parameters": self.problem.to_dict(), "method": self.method}
        out.update({k: clean(v) for k, v in self.scalars.items()})
        out["plug_interval"] = self.plug_interval
        out["warnings"] = list(self.warnings)
        for name in PROFILES:
            out[name] = [float(v) for v in getattr(self, name)]
        return out

    def to_json(self, **kw) -> str:
        return json.dumps(self.to_dict(), allow_nan=False, **kw)

    def to_csv(self, path) -> None:
        r"""Profiles as CSV columns (y = Y, V, U, S = s/h, s/d), after leading comment lines.

        The comment lines say how the file was made: ``# parameter <name> = <value>`` for
        every parameter of the problem (both walls, resolved: a wall at Y = 1 that follows
        the wall at Y = 0 is written with its values) and for the method and plug
        threshold, then the scalars as ``# <name> = <value>``. ``grainflow fit`` takes the
        recorded parameters as its start and fixed values; ``pandas.read_csv(path,
        comment="#")`` and the csv module (after skipping ``#`` lines) read the profiles.
        """
        import dataclasses

        p = self.problem
        params = {f.name: getattr(p, f.name) for f in dataclasses.fields(p)}
        params.update(wall_restitution_right=p.restitution_right, a_right=p.a_right_wall,
                      slip_length_right=p.slip_right)
        with open(path, "w", newline="") as fh:
            fh.write("# grainflow steady channel: y = Y = y/h, thermal_velocity V and flow_velocity U in sqrt(g h), "
                     "gap S = s/h, gap_over_diameter s/d\n")
            for k, v in params.items():
                fh.write(f"# parameter {k} = {float(v)!r}\n")
            fh.write(f"# parameter method = {self.method}\n# parameter plug_threshold = {float(self.plug_threshold)!r}\n")
            for k, v in self.scalars.items():
                fh.write(f"# {k} = {v!r}\n")
            w = csv.writer(fh)
            w.writerow(list(PROFILES))
            for row in zip(*(getattr(self, n) for n in PROFILES)):
                w.writerow([repr(float(v)) for v in row])

    def summary(self) -> str:
        """Readable multi-line summary."""
        p = self.problem
        walls = f"wall_restitution={p.wall_restitution:g}" + ("" if p.symmetric else
                                                              f" (wall at Y = 1: {p.restitution_right:g})")
        if p.slip_length or p.slip_right:
            walls += f" slip_length={p.slip_length:g}" + ("" if p.slip_right == p.slip_length else f"/{p.slip_right:g}")
        lines = [
            f"grainflow steady channel: gamma={p.gamma:g} delta={p.delta:g} free_space={p.free_space:g} "
            f"{walls} (t={p.t:g} q={p.q:g} r={p.r:g} a={p.a:g}"
            + ("" if p.a_right_wall == p.a else f"/{p.a_right_wall:g}") + f"); method {self.method}",
        ]
        width = max(len(k) for k in SCALARS)
        for k in SCALARS:
            v = self.scalars[k]
            lines.append(f"  {k:{width}s}  {v:>17.10g}   {SCALARS[k][0]}")
        lines += [f"  WARNING: {w}" for w in self.warnings] or ["  all model assumptions hold (s << d, binary collisions, continuum)"]
        return "\n".join(lines)


def _profiles(running, mu, beta, y):
    """V and U at points y from the halves of a solution (see ChannelSolution._running)."""
    halves, amp, cu, sigma0, u0, u1 = running
    xi = sigma0 - y
    v = np.empty(y.size)
    u = np.empty(y.size)
    g_top = halves[0][3][-1]
    for half, mask in ((halves[0], xi >= 0), (halves[1], xi < 0)):
        if mask.any():
            xs, phi, dphi, g = half
            pq, gq = fast.interpolate_mode(xs, phi, dphi, g, mu, beta, np.abs(xi[mask]))
            v[mask] = amp * pq
            u[mask] = u0 + cu * amp * (g_top - gq)
    u[y == 0] = u0  # the wall conditions hold exactly (no slip: 0)
    u[y == 1] = u1
    return v, u


@lru_cache(maxsize=16)
def _output_grid(n):
    y = np.linspace(0.0, 1.0, n)
    y.flags.writeable = False  # shared between solutions
    return y


#: numerical options of each method: name -> check (the value as the method takes it, or InputError)
_STEPS = Interval(1.0, 64.0)
SOLVER_OPTIONS = {
    "fast": {"steps_per_phase": lambda v: validate.real("steps_per_phase", v, _STEPS),
             "rtol": lambda v: validate.real("rtol", v, Interval(0.0, 1e-6))},
    "magnus": {"steps_per_phase": lambda v: validate.real("steps_per_phase", v, _STEPS),
               "xtol": lambda v: validate.real("xtol", v, Interval(0.0, 1e-6)),
               "estimate_error": lambda v: validate.switch("estimate_error", v)},
    "shooting": {"steps_per_phase": lambda v: validate.real("steps_per_phase", v, _STEPS),
                 "max_amplification": lambda v: validate.real("max_amplification", v, Interval(1.0, 300.0))},
}
#: the options of the unequal-wall solver (method fast)
TWO_WALL_OPTIONS = ("steps_per_phase",)
#: largest output grid (8 bytes a point for each of five profiles)
MAX_POINTS = 1_000_001


def check_numerics(problem, method, n_points, plug_threshold, options) -> dict:
    """The numerical arguments of :func:`solve_steady`, validated; returns the method's options.

    An option the method does not take is an error naming it (with the nearest
    problem parameter or option, for a misspelling), never silently ignored.
    """
    if not isinstance(problem, ChannelProblem):
        raise InputError("problem", "a grainflow.ChannelProblem", type(problem).__name__)
    validate.choice("method", method, METHODS)
    validate.integer("n_points", n_points, 3, MAX_POINTS, "an integer number of output points")
    validate.real("plug_threshold", plug_threshold, Interval(0.0, 1.0, lo_open=True, hi_open=True))
    allowed = SOLVER_OPTIONS[method] if problem.symmetric else {k: SOLVER_OPTIONS["fast"][k] for k in TWO_WALL_OPTIONS}
    out = {}
    for name, value in options.items():
        if name not in allowed:
            known = [*PARAMETERS, *RIGHT_WALL, "method", "n_points", "plug_threshold", *allowed]
            where = f"method {method!r}" if problem.symmetric else "unequal walls"
            hint = validate.suggest(name, known)
            raise InputError(name, f"a problem parameter or an option of the solver ({where} takes: "
                             f"{', '.join(allowed)})", value, hint)
        out[name] = allowed[name](value)
    return out


def solve_steady(problem: ChannelProblem, *, method: str = DEFAULT_METHOD, n_points: int = 201,
                 plug_threshold: float = 0.01, **options) -> ChannelSolution:
    """Solve the steady channel (equal or unequal walls).

    Parameters
    ----------
    problem : ChannelProblem
    method : str
        A key of :data:`grainflow.steady.METHODS` (unequal walls: ``fast`` only).
    n_points : int
        Points of the uniform output grid on [0, 1], in [3, 1000001] (odd keeps the
        centreline on the grid).
    plug_threshold : float
        In (0, 1). The plug is where V < plug_threshold · max V (granular temperature
        below plug_threshold² of its maximum): there grains are in lasting contact
        and the binary-collision hypothesis fails.
    **options
        The method's own options (:data:`SOLVER_OPTIONS`: ``steps_per_phase`` in [1, 64]
        for every method, ``rtol`` of ``fast``, ...). Any other name is an error.

    Raises
    ------
    InputError
        Bad numerics arguments (a wrong type, a value out of range, an unknown option).
    SolverError
        The method could not vouch for a solution (its message says why).
    """
    options = check_numerics(problem, method, n_points, plug_threshold, options)
    n_points = int(n_points)
    plug_threshold = float(plug_threshold)
    if math.isinf(problem.slip_length) or math.isinf(problem.slip_right):
        raise SolverError("no steady state: a frictionless wall (slip_length = inf) carries no shear stress, "
                          "so nothing holds the grains up against gravity (use grainflow transient)")
    y = _output_grid(n_points)
    if not problem.symmetric:
        if method != "fast":
            raise InputError("method", "fast when the walls differ", method)
        return _build_two_walls(problem, y, plug_threshold, options.get("steps_per_phase", fast.STEPS_PER_PHASE))
    mode = METHODS[method](problem.beta, problem.wall_robin, slip_heating=problem.slip_heating,
                           extra_xi=None if method == "fast" else np.abs(0.5 - y), **options)
    if not mode.success:
        raise SolverError(f"method {method!r}: {mode.message}")
    return _build(problem, mode, y, plug_threshold)


def _build(problem: ChannelProblem, mode: PrincipalMode, y, plug_threshold) -> ChannelSolution:
    xi, phi, dphi = mode.xi, mode.phi, mode.dphi
    g = np.empty(xi.size)
    vals = fast.derived_scalars(xi, phi, dphi, mode.eigenvalue, problem.gamma, problem.delta, problem.free_space,
                                problem.t, problem.q, problem.r, problem.wall_robin, plug_threshold,
                                mode.eigenvalue_error, g)
    scalars = dict(zip(fast.SCALAR_ORDER, vals.tolist()))
    amp, cu = float(vals[-2]), float(vals[-1])
    p0 = scalars["pressure"]
    v, u, gap, gap_d = fast.channel_profiles(xi, phi, dphi, g, mode.eigenvalue, problem.beta, y, amp, cu,
                                             problem.t, problem.delta, p0)
    if problem.slip_length > 0:  # U(0) = c U'(0) = c cu Sigma0 V0: the whole profile moves up by it
        us = problem.slip_coefficient * cu * 0.5 * scalars["wall_thermal_velocity"]
        u = u + us
        for k in ("center_flow_velocity", "max_flow_velocity", "mean_flow_velocity"):
            scalars[k] += us
        scalars.update(wall_slip_velocity=us, wall_slip_velocity_right=us, wall_slip_work=us)

    plug = scalars["plug_fraction"]
    warnings = _warnings(scalars, plug_threshold, (0.5 - plug / 2, 0.5 + plug / 2))
    return _symmetric_solution(problem, mode, y, v, u, gap, gap_d, scalars, warnings, plug_threshold, g, amp, cu)


def _warnings(scalars, plug_threshold, plug_interval):
    warnings = []
    if scalars["max_gap_over_diameter"] > 0.1:
        warnings.append(
            f"s/d reaches {scalars['max_gap_over_diameter']:.3g}: the model assumes s << d (dense, s/d < 0.1)"
        )
    if scalars["plug_fraction"] > 0:
        warnings.append(
            f"binary-collision hypothesis fails in the central plug {plug_interval[0]:.4g} < Y < {plug_interval[1]:.4g} "
            f"(V < {plug_threshold:g} of its maximum); the shear bands remain semiquantitative"
        )
    if scalars["gradient_length_grains"] < 1:
        warnings.append(
            f"continuum hypothesis: profiles change over {scalars['gradient_length_grains']:.3g} grain diameters (< 1)"
        )
    return tuple(warnings)


def _symmetric_solution(problem, mode, y, v, u, gap, gap_d, scalars, warnings, plug_threshold, g, amp, cu):
    xi, phi, dphi = mode.xi, mode.phi, mode.dphi
    plug = scalars["plug_fraction"]
    half = (xi, phi, dphi, g)
    sol = ChannelSolution(
        problem=problem, mode=mode, y=y, thermal_velocity=v, flow_velocity=u, gap=gap,
        gap_over_diameter=gap_d, scalars=scalars, warnings=warnings,
        plug_threshold=plug_threshold,
        _running=((half, half), amp, cu, 0.5, scalars["wall_slip_velocity"], scalars["wall_slip_velocity_right"]),
    )
    if plug > 0:
        object.__setattr__(sol, "_plug", (0.5 - plug / 2, 0.5 + plug / 2))
    return sol


def _two_wall_error(beta, k0, k1, c0, c1, steps_per_phase, res) -> float:
    """Relative eigenvalue error of a converged unequal-wall mode, as for equal walls: the same root on
    meshes with half the steps (from the converged state; failing that, on meshes with 1.5 times the
    steps). The estimate never discards the converged solution."""
    from .steady.asymmetric import solve_two_walls

    start = (res["eigenvalue"], res["sigma0"], res["slope"])
    for spp, st in ((steps_per_phase / 2, start), (1.5 * steps_per_phase, start)):
        try:
            other = solve_two_walls(beta, k0, k1, slip0=c0, slip1=c1, steps_per_phase=spp, start=st,
                                    match=res.get("match", 0.0))
        except SolverError:
            continue
        # the half-step mesh bounds the error (sixth order: ~60x conservative); a finer one only estimates it
        return abs(other["eigenvalue"] / res["eigenvalue"] - 1) * (1.0 if spp < steps_per_phase else 64.0)
    return math.nan


def _build_two_walls(problem: ChannelProblem, y, plug_threshold, steps_per_phase) -> ChannelSolution:
    """Unequal walls: the mode of :func:`grainflow.steady.asymmetric.solve_two_walls` and all derived quantities."""
    from .steady.asymmetric import solve_two_walls

    beta, k0, k1 = problem.beta, problem.wall_robin, problem.wall_robin_right
    c0, c1 = problem.slip_coefficient, problem.slip_coefficient_right
    res = solve_two_walls(beta, k0, k1, slip0=c0, slip1=c1, steps_per_phase=steps_per_phase)
    mu, sigma0 = res["eigenvalue"], res["sigma0"]
    err = _two_wall_error(beta, k0, k1, c0, c1, steps_per_phase, res)
    t, q, r, dlt, g_ = problem.t, problem.q, problem.r, problem.delta, problem.gamma
    halves, ints, maxima = [], [], []
    for xs, phi, dphi in res["halves"]:
        g = np.empty(xs.size)
        ints.append(fast.half_integrals(xs, phi, dphi, mu, beta, g))
        maxima.append(fast.half_maximum(xs, phi, dphi, mu, beta))
        halves.append((xs, phi, dphi, g))
    p0 = problem.pressure_from_eigenvalue(mu)
    norm = ints[0][0] + ints[1][0]
    amp = math.sqrt(p0 * problem.free_space / (3.0 * t * norm))
    cu = t / (q * dlt * p0)
    m_top, m_bottom = halves[0][3][-1], halves[1][3][-1]
    # maximum of V (over both sides) and its distance from the wall Y = 0
    side = 0 if maxima[0][1] >= maxima[1][1] else 1
    x_max, phi_max = maxima[side]
    y_vmax = sigma0 - x_max if side == 0 else sigma0 + x_max
    # shear bands: U within 1 % of its maximum; plug: V below plug_threshold of its maximum
    xb0 = fast.half_band_edge(*halves[0][:3], mu, beta, halves[0][3], 0.01 * m_top)
    xb1 = fast.half_band_edge(*halves[1][:3], mu, beta, halves[1][3], 0.01 * m_bottom)
    level = plug_threshold * phi_max
    xp0 = fast.half_plug_edge(*halves[0][:3], mu, beta, level)
    xp1 = fast.half_plug_edge(*halves[1][:3], mu, beta, level)
    plug = xp0 + xp1
    v0, v1 = amp * halves[0][1][-1], amp * halves[1][1][-1]
    us0, us1 = c0 * cu * sigma0 * v0, c1 * cu * (1.0 - sigma0) * v1  # U = c U' at the walls
    running = (tuple(halves), amp, cu, sigma0, us0, us1)
    vc, uc = (a[0] for a in _profiles(running, mu, beta, np.array([0.5])))
    vmax = amp * phi_max
    umax = us0 + cu * amp * m_top
    dv = amp * max(ints[0][3], ints[1][3])
    du = cu * amp * max(ints[0][4], ints[1][4])
    grad = min(vmax / dv if dv > 0 else math.inf, umax / du)
    shear = cu * amp * (ints[0][2] + ints[1][2])
    slip_work = sigma0 * us0 + (1.0 - sigma0) * us1
    band0, band1 = sigma0 - xb0, (1.0 - sigma0) - xb1
    scalars = {
        "pressure": p0, "eigenvalue": mu, "wall_thermal_velocity": v0, "center_thermal_velocity": vc,
        "max_thermal_velocity": vmax, "max_thermal_velocity_position": y_vmax, "center_flow_velocity": uc,
        "mean_flow_velocity": shear + slip_work, "wall_gap": t * dlt * v0**2 / p0, "center_gap": t * dlt * vc**2 / p0,
        "max_gap_over_diameter": t * vmax**2 / p0, "shear_band_thickness": band0,
        "shear_band_thickness_grains": band0 / dlt, "plug_fraction": plug, "damping_length": problem.damping_length,
        "wall_stress_ratio": sigma0 / p0, "gradient_length_grains": grad / dlt, "shear_heating": shear,
        "collisional_dissipation": g_ * p0 / (t * dlt) * amp * (ints[0][1] + ints[1][1]),
        "wall_loss": (r * dlt * p0 / t) * (k0 * v0 + k1 * v1), "eigenvalue_error": err,
        "zero_stress_position": sigma0, "wall_thermal_velocity_right": v1, "wall_gap_right": t * dlt * v1**2 / p0,
        "shear_band_thickness_right": band1, "shear_band_thickness_grains_right": band1 / dlt,
        "wall_stress_ratio_right": (1.0 - sigma0) / p0, "max_flow_velocity": umax,
        "wall_slip_velocity": us0, "wall_slip_velocity_right": us1, "wall_slip_work": slip_work,
    }
    assert tuple(scalars) == tuple(SCALARS)
    v, u = _profiles(running, mu, beta, y)
    gap = t * dlt * v * v / p0
    x0, p_0, d0, _ = halves[0]
    x1, p_1, d1, _ = halves[1]
    mode = PrincipalMode(
        eigenvalue=mu, xi=np.concatenate((-x1[::-1], x0[1:])), phi=np.concatenate((p_1[::-1], p_0[1:])),
        dphi=np.concatenate((-d1[::-1], d0[1:])), method="fast", success=True,
        message="principal mode with unequal walls (no zero on either side)", n_shots=0,
        info={"sigma0": sigma0, "slope": res["slope"], "residual": res["residual"],
              "n_continuation": res["n_continuation"], "truncated": res["truncated"], "match": res["match"]})
    interval = (sigma0 - xp0, sigma0 + xp1)
    sol = ChannelSolution(problem=problem, mode=mode, y=y, thermal_velocity=v, flow_velocity=u, gap=gap,
                          gap_over_diameter=gap / dlt, scalars=scalars,
                          warnings=_warnings(scalars, plug_threshold, interval), plug_threshold=plug_threshold,
                          _running=running)
    if plug > 0:
        object.__setattr__(sol, "_plug", interval)
    return sol


def solve(*, gamma, delta, free_space, wall_restitution, t=1.0, q=1.0, r=1.0, a=1.0, slip_length=0.0,
          wall_restitution_right=None, a_right=None, slip_length_right=None, **numerics) -> ChannelSolution:
    """Solve the steady symmetric channel from the physical parameters.

    Shorthand for ``solve_steady(ChannelProblem(...), **numerics)``; see
    :class:`~grainflow.problem.ChannelProblem` for the parameters and
    :func:`solve_steady` for the numerics (``method``, ``n_points``, ...).

    Examples
    --------
    >>> import grainflow
    >>> sol = grainflow.solve(gamma=0.01, delta=0.01, free_space=0.1, wall_restitution=0.66)
    >>> round(sol.pressure, 6)
    2.886614
    """
    problem = ChannelProblem(gamma=gamma, delta=delta, free_space=free_space, wall_restitution=wall_restitution,
                             t=t, q=q, r=r, a=a, slip_length=slip_length, wall_restitution_right=wall_restitution_right,
                             a_right=a_right, slip_length_right=slip_length_right)
    return solve_steady(problem, **numerics)


__all__ = ["ChannelSolution", "solve", "solve_steady", "SCALARS", "PROFILES", "SolverError"]
