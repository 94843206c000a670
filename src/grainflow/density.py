r"""The model's density law, one per dimension: disks (D = 2) and spheres (D = 3).

Grains of diameter d a mean gap s apart fill a cell of side s + d, so the solid fraction is

.. math::

    \nu = \nu_\mathrm{cell}\,(1 + s/d)^{-D},

with ν_cell the solid fraction at s = 0: π/4 for the square cell of disks and π/6 for the
cubic cell of spheres (the cell of Haff's ρ = m/(s + d)³). To first order in s/d the
volumetric free space is ΔH_D = 1 − ν̄/ν_cell = D ∫₀¹ (s/d) dY, and the normalisation [16]
reads P0 = (D t/ΔH_D) ∫V² dY.

grainflow's parameter ΔH (``free_space``) is the paper's, 3 ∫(s/d) dY, in every dimension,
so that one problem means one set of profiles. For D-dimensional grains

.. math::

    \Delta H = \frac{3}{D}\,\Delta H_D = \frac{3}{D}\left(1 - \frac{\bar\nu}{\nu_\mathrm{cell}}\right),
    \qquad \bar\nu = \nu_\mathrm{cell}\left(1 - \frac{D}{3}\,\Delta H\right),

(disks: ν̄ = ν_cell(1 − 2ΔH/3)). The granular temperature per degree of freedom is
T = V²/D, since V² = Σ_i T_ii sums the D components.

Every place that turns a solid fraction into ΔH, a gap into a solid fraction or V into T
(the DEM's case mapping and comparison, the fit's observables) goes through
:class:`DensityLaw`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError

#: the solid fraction at s = 0 of the model's cell, by dimension: square cell of disks, cubic cell of spheres
CELL_PACKING = {2: math.pi / 4, 3: math.pi / 6}
#: the densest regular packings, for a reference other than the model's cell: hexagonal disks, fcc spheres
CLOSE_PACKING = {2: math.pi / (2 * math.sqrt(3)), 3: math.pi / (3 * math.sqrt(2))}


@dataclass(frozen=True)
class DensityLaw:
    r"""ν = ν_cell (1 + s/d)^−D and its first-order mean, for grains in D dimensions (immutable, validated).

    Parameters
    ----------
    dimension : int
        D = 2 (disks) or 3 (spheres).
    cell_packing : float, optional
        ν_cell in (0, 1), the solid fraction at s = 0 (default :data:`CELL_PACKING` of the
        dimension: π/4 or π/6). The model's constants scale with the ΔH it implies, so the
        choice sets their absolute values (see :mod:`grainflow.fitting`).
    """

    dimension: int = 3
    cell_packing: float | None = None

    def __post_init__(self):
        if isinstance(self.dimension, bool) or self.dimension not in (2, 3):
            raise InputError("dimension", "2 (disks) or 3 (spheres)", self.dimension)
        cell = CELL_PACKING[self.dimension] if self.cell_packing is None else self.cell_packing
        if isinstance(cell, bool) or not isinstance(cell, (int, float, np.floating)) or not 0 < cell < 1:
            raise InputError("cell_packing", "a solid fraction in (0, 1)", cell)
        object.__setattr__(self, "cell_packing", float(cell))

    def solid_fraction(self, gap_over_diameter):
        """ν = ν_cell (1 + s/d)^−D at each gap (dimensionless)."""
        return self.cell_packing * (1.0 + np.asarray(gap_over_diameter, dtype=float)) ** (-self.dimension)

    def mean_solid_fraction(self, free_space: float) -> float:
        """The model's mean solid fraction ν̄ = ν_cell (1 − D ΔH/3) at the paper's free space ΔH (first order).

        Raises
        ------
        InputError
            Naming ``free_space``, for a value that is not a number in (0, 1).
        """
        x = free_space
        if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)) or not 0 < x < 1:
            raise InputError("free_space", "a number in (0, 1)", x)
        return self.cell_packing * (1.0 - self.dimension * float(x) / 3.0)

    def free_space(self, mean_solid_fraction: float) -> float:
        """The paper's ΔH = (3/D)(1 − ν̄/ν_cell) of a mean solid fraction (first order).

        Raises
        ------
        InputError
            Naming ``solid_fraction``, when ν̄ is not in (ν_cell (1 − D/3), ν_cell): ΔH
            must be in (0, 1).
        """
        x = mean_solid_fraction
        number = not isinstance(x, bool) and isinstance(x, (int, float, np.integer, np.floating))
        dh = 3.0 / self.dimension * (1.0 - float(x) / self.cell_packing) if number else math.nan
        if not (math.isfinite(dh) and 0.0 < dh < 1.0):
            lo = self.cell_packing * (1.0 - self.dimension / 3.0)
            raise InputError("solid_fraction", f"in ({lo:.6g}, {self.cell_packing:.6g}) for the model's free space "
                             f"Delta H = (3/{self.dimension})(1 - nu/{self.cell_packing:.6g}) in (0, 1)",
                             mean_solid_fraction)
        return dh

    def granular_temperature(self, thermal_velocity):
        """T = V²/D, the temperature per degree of freedom of V² = Σ_i T_ii."""
        return np.asarray(thermal_velocity, dtype=float) ** 2 / self.dimension
