r"""Radial distribution functions at contact, g0(φ), and their derivatives g0′(φ).

Every model is a frozen dataclass with ``phi_max``, the solid fraction where it diverges
(or, for Carnahan–Starling and Henderson, the cap of the admitted range: their poles are
at φ = 1), settable for every model, and ``dimension``, the grains it is for (3 for the
sphere laws, 2 for Henderson's disks; a :class:`~.bundle.Closure` refuses a g0 of the
other dimension). ``g0(phi)`` and ``dg0_dphi(phi)`` refuse φ outside [0, φ_max). The private
``_g0``/``_dg0`` accept complex φ (for the complex-step derivatives of the transport
coefficients) and skip the checks.

Sources: OpenFOAM v1912 ``kineticTheoryModels/radialModel/{CarnahanStarling,LunSavage,
SinclairJackson}/*Radial.C`` (the same in its ``applications/solvers/multiphase/
twoPhaseEulerFoam`` and ``src/phaseSystemModels/reactingEulerFoam/reactingTwoPhaseEulerFoam``
trees); MFIX 21.3.2 ``model/rdf_mod.f`` (``G_0``, ``G_0AVG``, ``DG_0DNU``: Carnahan–Starling,
Ma–Ahmadi); SedFoam ``solver/kineticTheoryModels/radialModel/Torquato/TorquatoRadial.C``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..validate import Interval, choice, real
from ._common import plain, solid_fraction

_PACKING = Interval(0.0, 1.0, lo_open=True)


class _Radial:
    phi_max: float = 1.0
    name: str = ""
    #: the grains' dimension this g0 is for (spheres; Henderson's is for disks)
    dimension = 3

    def __post_init__(self):
        object.__setattr__(self, "phi_max", real("phi_max", self.phi_max, _PACKING))

    def g0(self, phi):
        """g0 at contact [-], φ in [0, φ_max)."""
        return plain(self._g0(solid_fraction(phi, self.phi_max)))

    def dg0_dphi(self, phi):
        """dg0/dφ [-] (analytic)."""
        return plain(self._dg0(solid_fraction(phi, self.phi_max)))


@dataclass(frozen=True)
class CarnahanStarling(_Radial):
    r"""Carnahan & Starling (1969): g0 = (1 − φ/2)/(1 − φ)³, g0′ = (5/2 − φ)/(1 − φ)⁴.

    MFIX 21.3.2 ``rdf_mod.f`` (``G_0`` case ``CARNAHAN_STARLING``, ``DG_0DNU``); OpenFOAM
    v1912 ``CarnahanStarlingRadial.C`` (which writes g0 = 1/(1 − φ) + 3φ/(2(1 − φ)²) +
    φ²/(2(1 − φ)³) and g0′ = 2.5/(1 − φ)² + 4φ/(1 − φ)³ + 1.5φ²/(1 − φ)⁴, the same functions).
    It has no packing limit: ``phi_max`` (default 1, its pole) only caps the admitted φ.
    """

    phi_max: float = 1.0
    name = "carnahan-starling"

    def _g0(self, phi):
        return (1.0 - 0.5 * phi) / (1.0 - phi) ** 3

    def _dg0(self, phi):
        return (2.5 - phi) / (1.0 - phi) ** 4


@dataclass(frozen=True)
class LunSavage(_Radial):
    r"""Lun & Savage (1986): g0 = (1 − φ/φ_max)^(−2.5 φ_max), g0′ = 2.5 (1 − φ/φ_max)^(−2.5 φ_max − 1).

    OpenFOAM v1912 ``LunSavageRadial.C`` (``pow(1 - alpha/alphaMax, -2.5*alphaMax)``,
    ``g0prime``). Default φ_max = 0.64 (OpenFOAM reads ``alphaMax`` from the case).
    """

    phi_max: float = 0.64
    name = "lun-savage"

    def _g0(self, phi):
        return (1.0 - phi / self.phi_max) ** (-2.5 * self.phi_max)

    def _dg0(self, phi):
        return 2.5 * (1.0 - phi / self.phi_max) ** (-2.5 * self.phi_max - 1.0)


@dataclass(frozen=True)
class SinclairJackson(_Radial):
    r"""Sinclair & Jackson (1989): g0 = 1/(1 − (φ/φ_max)^(1/3)).

    g0′ = 1/(3 φ_max (x − x²)²) with x = (φ/φ_max)^(1/3), as OpenFOAM v1912
    ``SinclairJacksonRadial.C`` ``g0prime`` writes it. OpenFOAM evaluates g0 at
    min(φ, alphaMinFriction) and g0′ at min(max(φ, 10⁻³), alphaMinFriction); this class
    does neither (the frictional model is separate). Note g0(0) = 1 but g0′ → ∞ as φ → 0
    (the cube root).
    """

    phi_max: float = 0.64
    name = "sinclair-jackson"

    def _g0(self, phi):
        return 1.0 / (1.0 - (phi / self.phi_max) ** (1.0 / 3.0))

    def _dg0(self, phi):
        x = (phi / self.phi_max) ** (1.0 / 3.0)
        with np.errstate(divide="ignore"):
            return (1.0 / (3.0 * self.phi_max)) / (x - x * x) ** 2


#: Ma & Ahmadi's constants (C1, C2, C3, power): MFIX 21.3.2 rdf_mod.f, and the paper's
_MA_AHMADI = {"mfix": (2.5, 4.5094, 4.515439, 0.678021), "paper": (2.5, 4.5904, 4.515439, 0.67802)}


@dataclass(frozen=True)
class MaAhmadi(_Radial):
    r"""Ma & Ahmadi (1986): g0 = (1 + C1φ + C2φ² + C3φ³)/(1 − (φ/φ_max)³)^k [-].

    MFIX 21.3.2 ``model/rdf_mod.f`` (``G_0``/``G_0AVG`` case ``MA_AHMADI`` and its
    derivative ``DG_0DNU``): C1 = 2.5, C2 = 4.5094, C3 = 4.515439, k = 0.678021,
    φ_max = ``EPSmx`` = 0.64356 (``constants="mfix"``, the default). Ma & Ahmadi's
    published fit (J. Chem. Phys. 84, 3449) has C2 = 4.5904 and k = 0.67802
    (``constants="paper"``): with it p/(ρ_pφΘ) = 1 + 4φg0 reproduces the hard-sphere virial
    coefficients B2–B4 (4, 10, 18.36), so MFIX's 4.5094 reads as a transposition of 4.5904
    (0.08φ², 1 % of g0 at φ = 0.4). MFIX evaluates g0 at min(φ, 0.643) (a cap, so g0 stays
    finite); no cap is applied here (φ ≥ φ_max is refused). φ_max is settable.
    g0′ is the analytic derivative (MFIX's ``DG_0DNU`` is the same expression with its constants).
    (The DSMC/FHD codes that write "1 + 4φ(…)/(…)" return the compressibility factor
    p/(nkT) − 1 + 1, not g0.)
    """

    phi_max: float = 0.64356
    constants: str = "mfix"
    name = "ma-ahmadi"

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, "constants", choice("constants", self.constants, tuple(_MA_AHMADI)))

    def _parts(self, phi):
        c1, c2, c3, k = _MA_AHMADI[self.constants]
        poly = 1.0 + c1 * phi + c2 * phi**2 + c3 * phi**3
        dpoly = c1 + 2.0 * c2 * phi + 3.0 * c3 * phi**2
        base = 1.0 - (phi / self.phi_max) ** 3
        dbase = -3.0 * phi**2 / self.phi_max**3
        return poly, dpoly, base, dbase, k

    def _g0(self, phi):
        poly, _, base, _, k = self._parts(phi)
        return poly / base**k

    def _dg0(self, phi):
        poly, dpoly, base, dbase, k = self._parts(phi)
        return dpoly / base**k - k * poly * dbase / base ** (k + 1.0)


@dataclass(frozen=True)
class Torquato(_Radial):
    r"""Torquato (1995): Carnahan–Starling below the freezing point φ_f = 0.49, then
    g0 = g_CS(φ_f) (φ_max − φ_f)/(φ_max − φ).

    SedFoam ``TorquatoRadial.C`` ``g0`` (with g_CS(0.49) = (2 − 0.49)/(2(1 − 0.49)³)).
    SedFoam's ``g0prime`` is the Carnahan–Starling one ("need to be updated"); here
    g0′ is the derivative of the function above on each branch. Default φ_max = 0.635.
    """

    phi_max: float = 0.635
    phi_freeze: float = 0.49
    name = "torquato"

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(
            self, "phi_freeze", real("phi_freeze", self.phi_freeze, Interval(0.0, self.phi_max, True, True))
        )

    def _g0(self, phi):
        f = self.phi_freeze
        g_f = (1.0 - 0.5 * f) / (1.0 - f) ** 3
        return np.where(np.real(phi) < f, (1.0 - 0.5 * phi) / (1.0 - phi) ** 3, g_f * (self.phi_max - f) / (self.phi_max - phi))

    def _dg0(self, phi):
        f = self.phi_freeze
        g_f = (1.0 - 0.5 * f) / (1.0 - f) ** 3
        return np.where(np.real(phi) < f, (2.5 - phi) / (1.0 - phi) ** 4, g_f * (self.phi_max - f) / (self.phi_max - phi) ** 2)


@dataclass(frozen=True)
class Henderson(_Radial):
    r"""Henderson (1975) for hard disks: g0 = (1 − 7φ/16)/(1 − φ)², g0′ = (25/16 − 7φ/16)/(1 − φ)³.

    The usual disk g0 (used with the 2-D kinetic theory of Jenkins & Richman 1985 and in
    2-D Garzó–Dufty studies); neither MFIX nor OpenFOAM has a 2-D closure. ``phi_max``
    (default 1, its pole) caps the admitted φ; set it to the disks' packing (0.82–0.91).
    """

    phi_max: float = 1.0
    name = "henderson"
    dimension = 2

    def _g0(self, phi):
        return (1.0 - 7.0 * phi / 16.0) / (1.0 - phi) ** 2

    def _dg0(self, phi):
        return (25.0 / 16.0 - 7.0 * phi / 16.0) / (1.0 - phi) ** 3


#: the radial distributions by name
RADIAL_MODELS = {
    cls.name: cls for cls in (CarnahanStarling, LunSavage, SinclairJackson, MaAhmadi, Torquato, Henderson)
}
