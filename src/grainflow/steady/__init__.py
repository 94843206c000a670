"""Steady, fully developed channel flow: principal-eigenvalue solvers.

``METHODS`` maps a method name to a function ``(beta, kappa_w, *, extra_xi, **options)
-> PrincipalMode``; every method returns the same result type, and the tests run
over all of them.

=============  ==============================================================
``magnus``     default: Sturm-bracketed centre-out shooting, 6th-order Magnus
``shooting``   Haff's procedure: wall-in shooting (DOP853), fails in wide plugs
=============  ==============================================================
"""

from __future__ import annotations

from . import magnus, shooting
from .mode import PrincipalMode

METHODS = {"magnus": magnus.solve, "shooting": shooting.solve}
DEFAULT_METHOD = "magnus"

__all__ = ["METHODS", "DEFAULT_METHOD", "PrincipalMode"]
