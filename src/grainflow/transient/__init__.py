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

Modules
-------
==================  ==========================================================================
``chebyshev``       Chebyshev–Gauss–Lobatto points, differentiation matrices, Clenshaw–Curtis
                    weights (:func:`chebyshev_grid`)
``discretisation``  the collocated equations, their Jacobians, wall rows and energy budget
                    (:class:`Discretisation`), the default grid (:func:`default_points`)
``sdirk``           one SDIRK2 step: the Newton stage solves and the filtered error estimate
``stepping``        :func:`solve_transient`: arguments, start, the time loop and step control
``state``           the state of a run, its series and snapshots, and its checkpoint
``result``          :class:`TransientSolution`, :data:`OUTCOMES`, :data:`SERIES`
``stability``       :func:`discrete_steady_state` and :func:`linear_stability`
==================  ==========================================================================

The names below are re-exported here (some private ones for :mod:`grainflow.transient_output`
and the tests). A monkeypatch must target the submodule that looks a name up, e.g.
``grainflow.transient.stepping.initial_state``, not ``grainflow.transient.initial_state``.
"""

from __future__ import annotations

from .chebyshev import ChebyshevGrid, chebyshev_grid
from .discretisation import Discretisation, default_points
from .result import _CUMULATIVE as _CUMULATIVE
from .result import _RATE_KEYS as _RATE_KEYS
from .result import OUTCOMES, SERIES, TransientSolution
from .result import _development_time as _development_time
from .sdirk import SDIRK_GAMMA
from .sdirk import _NewtonFailure as _NewtonFailure
from .sdirk import _sdirk2_step as _sdirk2_step
from .sdirk import _solve_stage as _solve_stage
from .sdirk import _Stage as _Stage
from .sdirk import _stage_matrix as _stage_matrix
from .sdirk import _stage_residual as _stage_residual
from .stability import StabilityResult, discrete_steady_state, linear_stability
from .stepping import _check_numerics as _check_numerics
from .stepping import _default_output_times as _default_output_times
from .stepping import initial_state, solve_transient

__all__ = ["OUTCOMES", "SDIRK_GAMMA", "SERIES", "ChebyshevGrid", "Discretisation", "StabilityResult",
           "TransientSolution", "chebyshev_grid", "default_points", "discrete_steady_state", "initial_state",
           "linear_stability", "solve_transient"]
