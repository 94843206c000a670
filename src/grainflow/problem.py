r"""The steady vertical-channel problem as an immutable, validated parameter set.

Dimensionless variables (walls at :math:`Y = 0` and :math:`Y = 1`, gravity along
the channel):

==================  ==========  ===================================================
public name         paper       meaning
==================  ==========  ===================================================
``gamma``           γ           grain-grain inelasticity :math:`b(1-\epsilon^2)`
``delta``           δ           grain diameter over channel width, d/h
``free_space``      ΔH          empty width if all grains were packed, Δh/h
``wall_restitution`` e_w        grain-wall coefficient of restitution
``t, q, r, a``      t, q, r, a  order-one constants of [4]-[6], [12]
==================  ==========  ===================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from .errors import InputError
from .validate import Interval, real


@dataclass(frozen=True)
class Parameter:
    """Allowed range, units and meaning of one problem parameter."""

    interval: Interval
    units: str
    description: str

    @property
    def allowed(self) -> str:
        return str(self.interval)


_CONSTANT = Interval(1e-4, 1e4)
#: name -> Parameter: the ranges in which the solvers are vouched for (tested over the whole box)
PARAMETERS = {
    "gamma": Parameter(Interval(0.0, 1e3), "1", "grain-grain inelasticity gamma = b (1 - eps^2)"),
    "delta": Parameter(Interval(1e-6, 1.0, hi_open=True), "1", "grain diameter over channel width, d/h"),
    "free_space": Parameter(Interval(1e-12, 1.0, hi_open=True), "1",
                            "free space Delta H = Delta h / h (empty width if packed)"),
    "wall_restitution": Parameter(Interval(0.0, 1.0), "1", "grain-wall restitution e_w (1: adiabatic wall)"),
    "t": Parameter(_CONSTANT, "1", "pressure constant t of [4]"),
    "q": Parameter(_CONSTANT, "1", "viscosity constant q of [5]"),
    "r": Parameter(_CONSTANT, "1", "conductivity constant r of [6]"),
    "a": Parameter(_CONSTANT, "1", "wall-loss constant a of [12]"),
    "slip_length": Parameter(Interval(0.0, math.inf), "1",
                             "wall slip length in grain diameters, u = c du/dy at the wall (Hui et al. 1984); 0: no "
                             "slip, inf: a frictionless wall (no shear stress; transient solver only); finite values "
                             "up to 1e6"),
}
#: the wall at Y = 1, when it differs: checked by the range of the wall at Y = 0
RIGHT_WALL = {"wall_restitution_right": "wall_restitution", "a_right": "a", "slip_length_right": "slip_length"}
#: largest finite slip length (grain diameters): beyond it the wall is as good as frictionless
MAX_FINITE_SLIP = 1e6
#: smallest wall Robin coefficient a (1 - e_w^2)/(2 r delta) of elastic grains (gamma = 0): below it P0 is not
#: representable in double precision
MIN_ELASTIC_ROBIN = 1e-12
#: smallest beta = gamma/(r delta^2) that is an energy sink on its own (walls below MIN_ELASTIC_ROBIN):
#: a subnormal gamma underflows to beta = 0
MIN_BETA = 1e-290


def check_parameter(name: str, value) -> float:
    """One problem parameter as a float in its allowed range (InputError naming it otherwise).

    ``name`` may be a parameter of the wall at Y = 1 (``wall_restitution_right``, ...),
    checked by the range of its counterpart. The ranges are per parameter; the
    cross-parameter rules are :func:`cross_parameter_status`.
    """
    par = PARAMETERS[RIGHT_WALL.get(name, name)]
    v = real(name, value, par.interval)
    if name.startswith("slip_length") and MAX_FINITE_SLIP < v < math.inf:
        raise InputError(name, f"a real number in [0, {MAX_FINITE_SLIP:g}] or inf", value)
    return v


#: codes of :func:`cross_parameter_status` (0: a steady state exists and is representable)
CROSS_STATUS = {
    6: ("no_energy_sink", "gamma = 0 and e_w = 1 at both walls: elastic grains between adiabatic walls have no "
                          "steady state"),
    7: ("unrepresentable", f"gamma/(r delta^2) < {MIN_BETA:g} and a (1 - e_w^2)/(2 r delta) < {MIN_ELASTIC_ROBIN:g} "
                           "at both walls: grains and walls remove too little energy for a steady state "
                           "representable in double precision"),
}


def cross_parameter_status(gamma, delta, wall_restitution, r, a, wall_restitution_right=None, a_right=None):
    """Codes of the cross-parameter rules (0, or a key of :data:`CROSS_STATUS`), elementwise over arrays.

    The one statement of these rules: :class:`ChannelProblem` raises on them, a sweep
    records them as the status of its points.
    """
    g = np.asarray(gamma, dtype=float)
    e0 = np.asarray(wall_restitution, dtype=float)
    e1 = e0 if wall_restitution_right is None else np.asarray(wall_restitution_right, dtype=float)
    a0 = np.asarray(a, dtype=float)
    a1 = a0 if a_right is None else np.asarray(a_right, dtype=float)
    rr, dd = np.asarray(r, dtype=float), np.asarray(delta, dtype=float)
    k = np.maximum(a0 * (1.0 - e0**2), a1 * (1.0 - e1**2)) / (2.0 * rr * dd)
    beta = g / (rr * dd * dd)
    no_sink = (g == 0) & (e0 == 1) & (e1 == 1)
    out = np.where(no_sink, 6, np.where((beta < MIN_BETA) & (k < MIN_ELASTIC_ROBIN), 7, 0))
    return out.astype(np.int8)


@dataclass(frozen=True, kw_only=True)
class ChannelProblem:
    r"""Fully developed flow between two identical rough walls (paper §2).

    The thermal velocity obeys the Sturm-Liouville problem ([11], [14])

    .. math::

        V'' + \frac{t}{r\delta^2}\left[\frac{t}{q}\Big(\frac{\Sigma_0 - Y}{P_0}\Big)^2
              - \frac{\gamma}{t}\right] V = 0, \qquad
        V = \pm\frac{2r\delta}{a(1-e_w^2)}\,V' \ \text{at}\ Y = 0, 1,

    with :math:`\Sigma_0 = 1/2`, normalised by [16]
    :math:`P_0 = (3t/\Delta H)\int_0^1 V^2\,dY`. With wall slip the wall condition gains
    the slip heating, :math:`V' = \pm(\kappa_w - c\Sigma_w^2\mu)V` (docs/model.md, "Slip heating").

    Parameters
    ----------
    gamma : float
        Inelasticity γ in [0, 1e3] (0: elastic grains; b(1 − ε²) ≤ b for real grains).
    delta : float
        Grain diameter over channel width, 1e-6 ≤ δ < 1.
    free_space : float
        Free-space parameter ΔH = Δh/h, 1e-12 ≤ ΔH < 1.
    wall_restitution : float
        Grain-wall restitution e_w in [0, 1] of the wall at Y = 0 (and of both walls
        unless ``wall_restitution_right`` is given); 1 is an adiabatic wall, allowed
        only with γ > 0 or a dissipative other wall (otherwise nothing removes the heat
        and no steady state exists).
    t, q, r, a : float
        Order-one constants of the pressure, viscosity, conductivity and wall loss, in
        [1e-4, 1e4] (``a`` of the wall at Y = 0, and of both unless ``a_right`` is given).
    slip_length : float
        Partial slip of Hui, Haff, Ungar & Jackson (1984), u = c du/dy at the wall
        (y into the flow), as the slip length c/d in grain diameters (0: no slip; see
        :func:`grainflow.model.slip_length_from_diffuse_fraction`). The slip velocity
        shifts the flow velocity (for unequal walls it also moves Σ0), and the work of
        the wall stress against it heats the grains at the wall (slip heating), which
        raises V and P0. In [0, 1e6], or inf for a frictionless wall (transient solver only).
    wall_restitution_right, a_right, slip_length_right : float, optional
        The wall at Y = 1, when it differs (Σ0 is then fixed by the velocity
        conditions at both walls; docs/model.md, "Unequal walls and wall slip").

    Every value goes through :mod:`grainflow.validate` (booleans and non-ASCII digit
    strings are refused; NaN never passes); these ranges are the box over which the
    solvers are tested, corners included (tests/test_edges.py).

    Raises
    ------
    InputError
        With the parameter's name and allowed range.
    """

    gamma: float
    delta: float
    free_space: float
    wall_restitution: float
    t: float = 1.0
    q: float = 1.0
    r: float = 1.0
    a: float = 1.0
    slip_length: float = 0.0
    wall_restitution_right: float | None = None
    a_right: float | None = None
    slip_length_right: float | None = None

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        for name in PARAMETERS:
            set_(name, check_parameter(name, getattr(self, name)))
        # the wall at Y = 1: the same as the wall at Y = 0 unless given
        for name in RIGHT_WALL:
            v = getattr(self, name)
            # None stays None (the wall at Y = 1 follows the wall at Y = 0, also after dataclasses.replace)
            set_(name, None if v is None else check_parameter(name, v))
        code = int(cross_parameter_status(self.gamma, self.delta, self.wall_restitution, self.r, self.a,
                                          self.restitution_right, self.a_right_wall))
        if code == 6:
            raise InputError("wall_restitution", "in [0, 1) when gamma = 0 (at one wall at least)",
                             self.wall_restitution,
                             "elastic grains between adiabatic walls have no energy sink: no steady state")
        if code == 7 and self.gamma == 0:
            raise InputError("wall_restitution", f"such that a (1 - e_w^2)/(2 r delta) >= {MIN_ELASTIC_ROBIN:g} at "
                             "one wall when gamma = 0", self.wall_restitution,
                             "the walls remove too little energy for a steady state representable in double precision")
        if code == 7:
            raise InputError("gamma", f"such that gamma/(r delta^2) >= {MIN_BETA:g} when the walls remove almost no "
                             f"energy (a (1 - e_w^2)/(2 r delta) < {MIN_ELASTIC_ROBIN:g})", self.gamma,
                             "too little energy is removed for a steady state representable in double precision")

    # ---- derived dimensionless groups -------------------------------------------------
    @property
    def beta(self) -> float:
        r"""Dissipation coefficient :math:`\beta = \gamma/(r\delta^2)` of the eigenproblem."""
        return self.gamma / (self.r * self.delta**2)

    @property
    def wall_robin(self) -> float:
        r"""Robin coefficient :math:`1/\alpha = a(1-e_w^2)/(2r\delta)` of [14] (0: adiabatic wall)."""
        return self.a * (1.0 - self.wall_restitution**2) / (2.0 * self.r * self.delta)

    @property
    def wall_robin_right(self) -> float:
        r"""Robin coefficient of the wall at Y = 1, :math:`a_1(1-e_{w,1}^2)/(2r\delta)`."""
        return self.a_right_wall * (1.0 - self.restitution_right**2) / (2.0 * self.r * self.delta)

    @property
    def symmetric(self) -> bool:
        """Whether the two walls are the same (then Sigma0 = 1/2 and the flow is symmetric)."""
        return (self.restitution_right == self.wall_restitution and self.a_right_wall == self.a
                and self.slip_right == self.slip_length)

    @property
    def restitution_right(self) -> float:
        """e_w of the wall at Y = 1 (``wall_restitution_right``, or ``wall_restitution`` if not given)."""
        return self.wall_restitution if self.wall_restitution_right is None else self.wall_restitution_right

    @property
    def a_right_wall(self) -> float:
        """a of the wall at Y = 1."""
        return self.a if self.a_right is None else self.a_right

    @property
    def slip_right(self) -> float:
        """Slip length (grain diameters) of the wall at Y = 1."""
        return self.slip_length if self.slip_length_right is None else self.slip_length_right

    @property
    def slip_coefficient(self) -> float:
        """Slip coefficient c of the wall at Y = 0 in units of h: U = c dU/dY there (slip_length * delta)."""
        return self.slip_length * self.delta

    @property
    def slip_coefficient_right(self) -> float:
        """Slip coefficient of the wall at Y = 1 in units of h: U = -c dU/dY there."""
        return self.slip_right * self.delta

    @property
    def slip_heating(self) -> float:
        r"""λ = c Σ0² = c/4 of the wall condition with slip heating (equal walls).

        The slip heating enters [14] as :math:`\phi' + (\kappa_w - \lambda\mu)\phi = 0` at the
        wall, μ the eigenvalue (docs/model.md, "Slip heating"); 0 without slip. For unequal
        walls λ depends on Σ0: c0 Σ0² at Y = 0 and c1 (1 − Σ0)² at Y = 1.
        """
        return 0.25 * self.slip_coefficient

    @property
    def damping_length(self) -> float:
        r"""Damping length [18] :math:`\Lambda = \delta\sqrt{r/\gamma}` in units of h (inf if γ = 0)."""
        return self.delta * math.sqrt(self.r) / math.sqrt(self.gamma) if self.gamma > 0 else math.inf

    def pressure_from_eigenvalue(self, mu: float) -> float:
        r""":math:`P_0 = t/(\delta\sqrt{q r \mu})` from the eigenvalue μ of
        :math:`-V'' + \beta V = \mu\xi^2 V`."""
        return self.t / (self.delta * math.sqrt(self.q * self.r * mu))

    def eigenvalue_from_pressure(self, pressure: float) -> float:
        r"""Inverse of :meth:`pressure_from_eigenvalue`: :math:`\mu = t^2/(q r\delta^2 P_0^2)`."""
        return self.t**2 / (self.q * self.r * self.delta**2 * pressure**2)

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        if self.symmetric:  # the right wall is the left one: keep the paper's parameter set
            del d["wall_restitution_right"], d["a_right"], d["slip_length_right"]
        else:
            d.update(wall_restitution_right=self.restitution_right, a_right=self.a_right_wall,
                     slip_length_right=self.slip_right)
        return d
