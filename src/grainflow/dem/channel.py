r"""The particle channel: what a DEM run simulates (physics) and how (numerics).

Units are those of the simulation: grain diameter d = 1, grain mass m = 1, gravity
g = 1, so lengths are in d, times in :math:`\sqrt{d/g}`, velocities in
:math:`\sqrt{gd}`, forces in mg and stiffnesses in mg/d (LAMMPS ``units lj``).

Geometry (x along the flow, pointing down; y across; z the depth of a 3D slab)::

    y = H + 1   o o o o o o o   upper wall: frozen grains, centre line y = H + 1
                  ·  ·   ·  ·
    y = 1/2 ... H + 1/2         the channel: h = H grain diameters between the
                  ·   ·  ·      surfaces of the wall grains (model: Y = (y - 1/2)/h)
    y = 0       o o o o o o o   lower wall: frozen grains, centre line y = 0

Neighbouring wall grains are ``1 + wall_gap`` apart, centre to centre; a gap below one
diameter keeps every flowing grain inside the channel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import InputError

from ..density import CELL_PACKING  # noqa: E402,F401 (the model's cell, by dimension; re-exported)
#: model constants fitted to a DEM run by default (``dem.fit``)
DEFAULT_FIT = ("q", "r", "b", "a", "slip_length")
#: densest start the lattice writer can place without overlaps (hexagonal / fcc at 1.015 d, less the walls)
MAX_START_FRACTION = {2: 0.8, 3: 0.5}


def _number(name, value, allowed, ok, integer=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (integer and not isinstance(value, int)):
        raise InputError(name, allowed, value)
    if not (math.isfinite(value) and ok(value)):
        raise InputError(name, allowed, value)
    return int(value) if integer else float(value)


@dataclass(frozen=True)
class DemChannel:
    r"""A vertical channel of grains between two rough walls of frozen grains (immutable, validated).

    Parameters
    ----------
    width : float
        h, the channel width in grain diameters between the wall-grain surfaces (the
        model's 1/δ), in [3, 2000].
    restitution : float
        Grain–grain normal restitution ε in (0, 1]; the model's γ = b(1 − ε²).
    wall_restitution : float
        Normal restitution of a grain against a wall grain (the model's e_w), in (0, 1].
    solid_fraction : float
        Mean solid fraction ν̄ = N v_grain/(L h [D]) of the flowing grains (area fraction
        for disks), in (0, 0.8] for disks and (0, 0.5] for spheres (the start lattice).
    dimension : int
        2 (disks, the default) or 3 (a slab of spheres, periodic in depth).
    length : float
        Periodic length along the flow, in d (rounded to whole wall grains), in [4, 1e4].
    depth : float
        Slab depth of a 3D run, in d (rounded to whole wall grains), in [2, 1e3].
    wall_gap : float
        Surface gap between neighbouring wall grains, in d, in [0, 0.9]: the roughness.
    wall_restitution_right : float, optional
        Restitution against the upper wall if it differs.
    friction : float
        Coulomb friction coefficient μ ≥ 0 (grain–grain and grain–wall); 0: frictionless.
    stiffness : float
        Hookean normal stiffness k_n in mg/d, ≥ 1e3 (plug speeds stop depending on it
        from about 2·10⁵ on).
    """

    width: float
    restitution: float
    wall_restitution: float
    solid_fraction: float
    dimension: int = 2
    length: float = 40.0
    depth: float = 6.0
    wall_gap: float = 0.6
    wall_restitution_right: float | None = None
    friction: float = 0.0
    stiffness: float = 2.0e5

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        dim = self.dimension
        if isinstance(dim, bool) or dim not in (2, 3):
            raise InputError("dimension", "2 (disks) or 3 (spheres)", dim)
        set_("width", _number("width", self.width, "a number of grain diameters in [3, 2000]", lambda v: 3 <= v <= 2000))
        for name in ("restitution", "wall_restitution"):
            set_(name, _number(name, getattr(self, name), "in (0, 1]", lambda v: 0 < v <= 1))
        if self.wall_restitution_right is not None:
            set_("wall_restitution_right", _number("wall_restitution_right", self.wall_restitution_right, "in (0, 1]",
                                                   lambda v: 0 < v <= 1))
        top = MAX_START_FRACTION[dim]
        set_("solid_fraction", _number("solid_fraction", self.solid_fraction,
                                       f"in (0, {top}] for dimension {dim}", lambda v: 0 < v <= top))
        set_("length", _number("length", self.length, "a number of grain diameters in [4, 1e4]", lambda v: 4 <= v <= 1e4))
        set_("depth", _number("depth", self.depth, "a number of grain diameters in [2, 1e3]", lambda v: 2 <= v <= 1e3))
        set_("wall_gap", _number("wall_gap", self.wall_gap, "in [0, 0.9] grain diameters (grains leak through wider gaps)",
                                 lambda v: 0 <= v <= 0.9))
        set_("friction", _number("friction", self.friction, "a number >= 0", lambda v: v >= 0))
        set_("stiffness", _number("stiffness", self.stiffness, "a number >= 1e3 (mg/d)", lambda v: v >= 1e3))

    # ---- derived geometry ---------------------------------------------------------------
    @property
    def wall_pitch(self) -> float:
        """Centre-to-centre distance of neighbouring wall grains, 1 + wall_gap (d)."""
        return 1.0 + self.wall_gap

    @property
    def wall_grains_along(self) -> int:
        """Wall grains per row along the flow."""
        return max(4, round(self.length / self.wall_pitch))

    @property
    def wall_grains_across(self) -> int:
        """Wall grains per row in depth (1 for disks)."""
        return 1 if self.dimension == 2 else max(2, round(self.depth / self.wall_pitch))

    @property
    def box_length(self) -> float:
        """The periodic length actually simulated: whole wall grains (d)."""
        return self.wall_grains_along * self.wall_pitch

    @property
    def box_depth(self) -> float:
        """The periodic depth of a slab (d); 1 for disks (per unit depth)."""
        return self.wall_grains_across * self.wall_pitch if self.dimension == 3 else 1.0

    @property
    def grain_volume(self) -> float:
        """Area of a disk or volume of a sphere of unit diameter."""
        return math.pi / 4 if self.dimension == 2 else math.pi / 6

    @property
    def n_grains(self) -> int:
        """Number of flowing grains: ν̄ L h [D] / v_grain, rounded."""
        return max(1, round(self.solid_fraction * self.box_length * self.width * self.box_depth / self.grain_volume))

    @property
    def n_wall_grains(self) -> int:
        """Frozen grains of both walls."""
        return 2 * self.wall_grains_along * self.wall_grains_across

    @property
    def restitution_right(self) -> float:
        """Restitution against the upper wall."""
        return self.wall_restitution if self.wall_restitution_right is None else self.wall_restitution_right

    @property
    def delta(self) -> float:
        """The model's δ = d/h."""
        return 1.0 / self.width

    @property
    def weight(self) -> float:
        """Weight of the flowing grains, N m g (mg)."""
        return float(self.n_grains)

    def describe(self) -> str:
        kind = "disks (2D)" if self.dimension == 2 else f"spheres (3D slab, depth {self.box_depth:.4g} d)"
        return (f"{self.n_grains} {kind} between walls of {self.n_wall_grains} frozen grains; h = {self.width:g} d, "
                f"L = {self.box_length:.4g} d, wall gap {self.wall_gap:g} d, e = {self.restitution:g}, "
                f"e_w = {self.wall_restitution:g}" + (f"/{self.restitution_right:g}" if self.wall_restitution_right
                                                      is not None else "")
                + f", mu = {self.friction:g}, nu = {self.solid_fraction:g}, k_n = {self.stiffness:g}")


@dataclass(frozen=True)
class DemNumerics:
    r"""How a DEM run is carried out (solver arguments, not physics).

    Parameters
    ----------
    steps_per_contact : int
        Time steps per grain–grain contact duration (≥ 20): dt = t_c / steps_per_contact.
    initial_temperature : float
        Hot start: the initial granular temperature per component, in gd (> 0).
    seed : int
        Seed of the start lattice choice and velocities.
    t_max : float
        Longest simulated time before an unsteady run is given up (√(d/g)).
    segment : float
        Simulated time per LAMMPS run between restart files and checks (√(d/g)), a whole
        number of averaging blocks (``block_time``).
    window : float
        Steady-state window (√(d/g)): the drifts are measured over the last window.
    drift_tolerance : float
        Steady when the mean velocity drifts by less than this fraction over the window.
    balance_tolerance : float
        … and the wall shear force balances the weight within this fraction (its mean
        over the window, and its drift across it).
    average_time : float
        Simulated time of the averaging run after the steady state is found (√(d/g)).
    block_time : float
        Length of one averaging block (√(d/g)); error bars come from blocking the blocks further
        until they are longer than the correlation time
        (:func:`grainflow.dem.analysis.blocking_error`).
    sample_interval : float
        Time between samples within a block (√(d/g)).
    bin_width : float
        Width of the bins across the channel (d), rounded so whole bins span the walls' centre lines.
    mpi_ranks : int
        MPI ranks of one run (``mpirun -np``).
    """

    steps_per_contact: int = 50
    initial_temperature: float = 1.0
    seed: int = 1
    t_max: float = 2000.0
    segment: float = 20.0
    window: float = 100.0
    drift_tolerance: float = 0.03
    balance_tolerance: float = 0.05
    average_time: float = 200.0
    block_time: float = 10.0
    sample_interval: float = 0.05
    bin_width: float = 1.0
    mpi_ranks: int = 1

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("steps_per_contact", _number("steps_per_contact", self.steps_per_contact, "an integer >= 20",
                                          lambda v: v >= 20, integer=True))
        set_("seed", _number("seed", self.seed, "an integer in [1, 2**31)", lambda v: 1 <= v < 2**31, integer=True))
        set_("mpi_ranks", _number("np", self.mpi_ranks, "an integer in [1, 4096]", lambda v: 1 <= v <= 4096, integer=True))
        pos = lambda v: v > 0  # noqa: E731
        for name in ("initial_temperature", "t_max", "segment", "window", "average_time", "block_time",
                     "sample_interval", "bin_width"):
            set_(name, _number(name, getattr(self, name), "a number > 0", pos))
        for name in ("drift_tolerance", "balance_tolerance"):
            set_(name, _number(name, getattr(self, name), "in (0, 1)", lambda v: 0 < v < 1))
        if self.block_time > self.average_time:
            raise InputError("block_time", f"at most average_time = {self.average_time:g}", self.block_time)
        blocks = self.segment / self.block_time
        # a segment is run as whole blocks (an averaging block does not straddle two LAMMPS runs):
        # refuse a length that would be rounded (25 with blocks of 10 ran 20)
        if blocks < 1.0 - 1e-9 or abs(blocks - round(blocks)) > 1e-9 * blocks:
            raise InputError("segment", f"a whole multiple of block_time = {self.block_time:g} (units sqrt(d/g))",
                             self.segment)
        if self.sample_interval > self.block_time:
            raise InputError("sample_interval", f"at most block_time = {self.block_time:g}", self.sample_interval)
        if self.bin_width > 5:
            raise InputError("bin_width", "in (0, 5] grain diameters", self.bin_width)
