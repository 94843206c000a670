r"""Fitting model constants to measured profiles by weighted least squares.

Observables
-----------
Profiles across the channel at :math:`Y = y/h \in [0, 1]`, in the model's variables
(docs/model.md) or in SI units, converted with the channel width h and gravity g:

========================  ==========================================  =========================
name                      model variable                              SI column (divided by)
========================  ==========================================  =========================
``flow_velocity``         :math:`U = u/\sqrt{gh}`                     m/s (:math:`\sqrt{gh}`)
``thermal_velocity``      :math:`V = \bar v/\sqrt{gh}`                m/s (:math:`\sqrt{gh}`)
``granular_temperature``  :math:`T = V^2/D = \bar v^2/(Dgh)`          m²/s² (gh)
``gap``                   :math:`S = s/h = t\delta V^2/P_0`           m (h)
``gap_over_diameter``     :math:`s/d = tV^2/P_0`                      dimensionless
``solid_fraction``        :math:`\nu = \nu_{cell}(1 + s/d)^{-D}`      dimensionless
========================  ==========================================  =========================

and ``y`` itself (m, divided by h), for grains in D = 2 or 3 dimensions (``dimension``; the
density law and T of :class:`grainflow.density.DensityLaw`). The model side is :func:`_observables`.

Data files (:func:`read_profiles`)
----------------------------------
Every profile file grainflow writes is read as it is: the CSV of ``grainflow solve --csv``
(dimensionless, or SI with ``--si``: headers such as ``y [m]``), the ``profiles.csv`` of
``grainflow dem`` and the ``transient.nc`` of ``grainflow transient`` (the last snapshot,
or the one nearest to a given time), as well as an experimenter's CSV: a column ``y``,
any of the observables, optional standard errors ``<name>_err`` (in the unit of their
values unless their header gives one), units in the header (``flow_velocity [mm/s]``) or
given separately, ``#`` comment lines anywhere. The files
grainflow writes record how they were made (``# parameter <name> = <value>`` lines, or
the ``parameter_*`` attributes of the NetCDF file): they supply the start and fixed
values of a fit and, for SI data, h and g.

Several columns may hold one measurement in different forms: V and T = V²/3; ν, s/d and
S = δ s/d. Fitting two forms of one measurement would count it twice, so by default the
fit takes the flow velocity, one thermal column (granular_temperature, else
thermal_velocity) and one density column (solid_fraction, else gap_over_diameter, else
gap), preferring within a group a column that has error bars; the others are listed as
ignored (:attr:`ProfileData.ignored`). ``observables=`` picks the columns instead.

The fit (:func:`fit_constants`)
-------------------------------
The chosen constants among :data:`FITTABLE` (positive constants in log space, e_w by a
logistic map onto (0, 1)) minimise :math:`\chi^2 = \sum_k\sum_i ((m_k(Y_i) - x_{k,i})/\sigma_{k,i})^2`
with scipy's trust-region ``least_squares``, within 1e-3..1e3 for the constants; the rest
stay at the values of the given problem (γ = b(1 − ε²) with ε fixed through γ₀/b₀).
``wall_restitution``, ``a`` and ``slip_length`` are those of the wall at Y = 0 and of both
walls while the wall at Y = 1 follows it (its ``*_right`` value unset); the ``*_right``
names fit the wall at Y = 1 alone. σ are the error bars; without them every observable is
weighted by :math:`1/\max_i|x_{k,i}|` (equal relative weight) and the standard errors are
scaled by the reduced χ² (errors from the scatter). Error bars must then be given for
every fitted observable or for none: weights with and without them cannot be compared.

Reported (:class:`FitResult`): values, standard errors from the Jacobian at the optimum
(:math:`C = (J^TJ)^{-1}` in the fit variables, carried to the constants by the delta
method), the correlation matrix, χ², the degrees of freedom and the reduced χ². A constant
that ends on a bound of the fit has no standard error: it is reported as a limit.

What the data cannot determine is refused, not reported
--------------------------------------------------------
The scale of the constants
--------------------------
U, V and the wall pressure are unchanged when q, r, b, a, t and the free space ΔH are all
multiplied by one factor (the exponents below with V, U ∝ √ΔH): only the density profiles,
s/d ∝ ΔH, fix it. ΔH itself comes from the mean solid fraction and the reference cell
packing ν_cell of the density law, a choice. So a fit of velocity and temperature profiles
determines these constants only relative to ΔH: with ``free_space`` fixed (the default),
:attr:`FitResult.scale_note` says that the fitted values are proportional to it, and fitting
``free_space`` together with all of them from U and T is refused with this combination
named; with solid-fraction (or gap) data ``free_space`` can be fitted, which fixes ν_cell.

The profiles depend on the constants only through (docs/model.md)
:math:`\beta = \gamma/(r\delta^2)` with :math:`\gamma = b(1-\epsilon^2)`, the wall
coefficients :math:`\kappa_w = a(1-e_w^2)/(2r\delta)` ([14]) and the slip lengths (which
shift U and, through the slip heating of [14'], change the wall condition of V) through the
shapes, and through the amplitudes
:math:`V \propto (qr)^{-1/4}`, :math:`U \propto r^{1/4}q^{-3/4}`; s/d = ΔH V²/(3∫V²), S and ν
depend on the shape of V only, and t cancels everywhere (P0 ∝ t in [16]: only the wall
pressure measures it). :func:`fit_constants` therefore raises :class:`InputError` naming
``fit`` — before any solving — when these exponents already make the requested constants
inseparable for the given observables (t; a with e_w of one wall, which enter only as
a(1 − e_w²); q from density profiles alone; r, b and a from density alone; ...), when there are no more data than constants (zero degrees of
freedom: no residual to judge the fit by, and no scatter to take errors from), and after
the fit when the weighted Jacobian at the optimum has a singular value below ``rank_tol``
of the largest (the data at hand do not constrain that combination, e.g. e_w of a nearly
adiabatic wall). The message names the combination that leaves the profiles unchanged.
Why refuse instead of reporting "undetermined": a value without a finite standard error
is not a measurement, a flagged one still ends up in tables, and so every
:class:`FitResult` holds only constants the data determine, each with its error.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import re
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from .errors import InputError, SolverError, one_line
from .problem import ChannelProblem
from .solution import solve_steady

FITTABLE = ("t", "q", "r", "a", "b", "wall_restitution", "slip_length", "a_right", "wall_restitution_right",
            "slip_length_right", "free_space")
#: the constants that scale with the free space: U, V and P are unchanged when (q, r, b, a, t, ΔH) are all
#: multiplied by one factor (β ~ b/r, κ_w ~ a/r, V ~ (q r)^(-1/4) ΔH^(1/2), U ~ r^(1/4) q^(-3/4) ΔH^(1/2),
#: P ~ t (q r)^(-1/2)); only the density profiles (s/d ~ ΔH) fix the factor
SCALE_CONSTANTS = ("q", "r", "b", "a", "t", "a_right")
OBSERVABLES = ("flow_velocity", "thermal_velocity", "granular_temperature", "gap", "gap_over_diameter",
               "solid_fraction")

#: axis label (mathtext, with the unit the variable is measured in) of every observable
OBSERVABLE_LABELS = {
    "flow_velocity": r"$U = u/\sqrt{gh}$",
    "thermal_velocity": r"$V = \bar{v}/\sqrt{gh}$",
    "granular_temperature": r"$T = V^2/D = \bar{v}^2/(Dgh)$",
    "gap": r"$S = s/h$",
    "gap_over_diameter": r"$s/d$",
    "solid_fraction": r"$\nu = \nu_{cell}(1 + s/d)^{-D}$",
}

#: one measurement in different forms: the fit takes one column per group (the first present, one with errors first)
OBSERVABLE_GROUPS = (("flow_velocity",), ("granular_temperature", "thermal_velocity"),
                     ("solid_fraction", "gap_over_diameter", "gap"))

#: column -> (SI dimension, power of h, power of g): the model variable is x_SI / (h^ph g^pg)
_SCALING = {
    "y": ("[length]", 1.0, 0.0),
    "flow_velocity": ("[length] / [time]", 0.5, 0.5),
    "thermal_velocity": ("[length] / [time]", 0.5, 0.5),
    "granular_temperature": ("[length] ** 2 / [time] ** 2", 1.0, 1.0),
    "gap": ("[length]", 1.0, 0.0),
    "gap_over_diameter": ("[]", 0.0, 0.0),
    "solid_fraction": ("[]", 0.0, 0.0),
}
#: units attributes of grainflow NetCDF variables that mean "already in the model's variables"
_MODEL_UNITS = {"", "1", "h", "sqrt(g h)", "sqrt(gh)", "g h"}
#: plot formats (matplotlib writes these without extra packages)
PLOT_FORMATS = (".png", ".pdf", ".svg")
#: bounds of the fitted constants (the constants of the model are of order one)
CONSTANT_BOUNDS = (1e-3, 1e3)

_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_HEADER = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[([^\[\]]*)\])?")
_RECORD = re.compile(r"#\s*(parameter|model)\s+([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(.*?)\s*")
#: the inputs a CSV of grainflow records that a fit can start from (ChannelProblem and PhysicalChannel names)
_PROBLEM_NAMES = ("gamma", "delta", "free_space", "wall_restitution", "t", "q", "r", "a", "slip_length",
                  "wall_restitution_right", "a_right", "slip_length_right")
_SI_NAMES = ("grain_diameter", "channel_width", "grain_density", "restitution", "solid_fraction", "free_space",
             "max_packing", "gravity", "b")


def _registry():
    from .units import registry

    return registry()


# ---------------------------------------------------------------------------------------------
# The scale of SI data
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ChannelScale:
    """Channel width h (m) and gravity g (m/s²) that make SI profiles dimensionless, and where they came from."""

    width: float
    gravity: float
    source: str = ""

    def __post_init__(self):
        for name in ("width", "gravity"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise InputError(name, "a positive finite number (SI)", v)

    @classmethod
    def from_channel(cls, channel, source="the SI channel") -> "ChannelScale":
        """h and g of a :class:`~grainflow.units.PhysicalChannel`."""
        return cls(width=float(channel.channel_width.to("m").magnitude),
                   gravity=float(channel.gravity.to("m/s^2").magnitude), source=source)

    def describe(self) -> str:
        return f"h = {self.width:.6g} m, g = {self.gravity:.6g} m/s^2 ({self.source})"


# ---------------------------------------------------------------------------------------------
# Profile data
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ProfileData:
    r"""Measured profiles in the model's variables at positions ``y`` = Y = y/h in [0, 1].

    Parameters
    ----------
    y : ndarray
        Positions Y = y/h.
    values : dict
        Observable name (:data:`OBSERVABLES`) -> array on ``y``, dimensionless as in the model.
    errors : dict
        Observable name -> standard errors (same units), for some, all or none of ``values``.
    source : str
        The file the data came from ('' for data built in code).
    columns : dict
        Observable (and ``y``) -> the file's column it came from, with its unit.
    ignored : dict
        Column of the file -> why it was not fitted.
    notes : tuple of str
        How the file was read (e.g. the snapshot of a transient file, the SI scale).
    """

    y: np.ndarray
    values: dict
    errors: dict
    source: str = ""
    columns: dict = field(default_factory=dict)
    ignored: dict = field(default_factory=dict)
    notes: tuple = ()

    @classmethod
    def from_file(cls, path, *, scale=None, time=None, units=None, observables=None) -> "ProfileData":
        """Read a profile file (:func:`read_profiles`) and convert it (:meth:`ProfileFile.data`)."""
        return read_profiles(path, time=time, units=units).data(scale=scale, observables=observables)

    @classmethod
    def from_csv(cls, path, **kw) -> "ProfileData":
        """The same as :meth:`from_file` (kept for callers of the first version)."""
        return cls.from_file(path, **kw)

    def describe(self) -> str:
        """A line saying which file, which columns were fitted and which ignored; then how they were read."""
        n = len(np.asarray(self.y))
        used = [self.columns.get(k, k) for k in ("y", *[k for k in OBSERVABLES if k in self.values])]
        errs = [self.columns.get(k + "_err", k + "_err") for k in OBSERVABLES if k in self.values and k in self.errors]
        text = f"data: {self.source or 'in memory'} ({n} points): fitted {', '.join(used)}"
        text += f"; error bars {', '.join(errs)}" if errs else "; no error bars (errors from the scatter)"
        if self.ignored:
            text += "; ignored " + ", ".join(f"{c} ({why})" for c, why in self.ignored.items())
        return "\n".join([text] + [f"  {note}" for note in self.notes])


@dataclass(frozen=True)
class _Column:
    name: str  # column name without its unit (y, an observable or <observable>_err)
    header: str  # as in the file
    unit: str | None  # unit text; None: not given (the model's variables)
    values: np.ndarray


@dataclass(frozen=True)
class ProfileFile:
    """A profile file as read, before conversion: columns with their units, and the inputs the file records.

    ``recorded`` maps each ``# parameter <name> = <value>`` line (NetCDF: ``parameter_<name>``
    attribute) to (value text, line number); ``recorded_model`` the ``# model`` lines (the
    dimensionless problem of an SI file).
    """

    path: str
    kind: str  # "CSV" or "NetCDF"
    columns: dict
    recorded: dict
    recorded_model: dict
    lines: tuple = ()  # CSV: the file line of each data row
    y_locations: tuple = ()  # NetCDF: the y of each point (for messages)
    snapshot: str = ""  # NetCDF: which snapshot was read
    unused: dict = field(default_factory=dict)  # other profiles in the file -> why they are not data

    # ---- locations for messages ------------------------------------------------------------
    def where(self, i, column: str) -> str:
        """'<file>, row i (line L), column C' (CSV) or '<file>, variable C at y = Y, <snapshot>' (NetCDF)."""
        if self.kind == "CSV":
            return f"{self.path}, row {i + 1} (line {self.lines[i]}), column {column}"
        return f"{self.path}, variable {column} at y = {self.y_locations[i]:.6g} ({self.snapshot})"

    def recorded_where(self, name) -> str:
        """'<file>, line L, recorded parameter <name>': where a recorded value is, for messages about it."""
        line = (self.recorded if name in self.recorded and self.recorded[name][0].strip().lower() != "none"
                else self.recorded_model).get(name, ("", None))[1]
        return f"{self.path}, " + (f"line {line}, " if line else "") + f"recorded parameter {name}"

    # ---- recorded inputs ---------------------------------------------------------------------
    @property
    def records_si_channel(self) -> bool:
        """Whether the file records an SI channel (grain diameter, channel width, ...)."""
        return "channel_width" in self.recorded

    def recorded_inputs(self, si: bool | None = None) -> dict:
        """Recorded problem inputs as name -> value text, ready to be given as the CLI flags of the same names.

        ``si``: the inputs of a :class:`~grainflow.units.PhysicalChannel` (grain diameter, ...)
        or those of a :class:`~grainflow.problem.ChannelProblem` (γ, δ, ΔH, falling back to the
        ``# model`` lines of an SI file); default: what the file records. Values recorded as
        ``none`` are left out, and so is a wall at Y = 1 recorded equal to the wall at Y = 0:
        it follows that wall, so that fitting ``wall_restitution`` fits both.
        """
        si = self.records_si_channel if si is None else si
        names = _SI_NAMES + ("wall_restitution", "t", "q", "r", "a", "slip_length", "wall_restitution_right",
                             "a_right", "slip_length_right") if si else _PROBLEM_NAMES
        # the dimensionless problem of an SI file is in its "# model" lines
        src = self.recorded_model if (not si and self.records_si_channel) else self.recorded
        out = {}
        for n in names:
            if n in src and src[n][0].strip().lower() not in ("none", ""):
                out[n] = src[n][0].strip()
        for left in ("wall_restitution", "a", "slip_length"):
            right = left + "_right"
            if right in out:
                try:
                    same = float(out[right]) == float(out.get(left, {"a": "1", "slip_length": "0"}.get(left, "nan")))
                except ValueError:
                    same = False
                if same:
                    del out[right]
        return out

    def recorded_scale(self):
        """:class:`ChannelScale` of the SI channel the file records, or None if it records none."""
        if not self.records_si_channel:
            return None
        ureg = _registry()
        vals = {}
        for name, dim, default in (("channel_width", "[length]", None), ("gravity", "[length] / [time] ** 2",
                                                                          "9.81 m/s^2")):
            text = self.recorded[name][0] if name in self.recorded else default
            try:
                q = ureg.Quantity(text)
                ok = q.check(dim) and math.isfinite(float(q.to_base_units().magnitude)) \
                    and float(q.to_base_units().magnitude) > 0
            except Exception:  # noqa: BLE001 (pint raises many types on text it cannot parse)
                ok = False
            if not ok:
                raise InputError(self.recorded_where(name), f"a positive quantity with units of {dim}", text)
            vals[name] = float(q.to_base_units().magnitude)
        return ChannelScale(width=vals["channel_width"], gravity=vals["gravity"],
                            source=f"recorded in {self.path}")

    def recorded_problem(self):
        """The problem the file records (a ChannelProblem, or a PhysicalChannel for an SI channel), or None.

        Raises :class:`InputError` naming the file and the recorded parameter if a value is invalid.
        """
        from .case import _KEY_OF, _KEY_OF_SI, Case

        rec = self.recorded_inputs()
        if not rec:
            return None
        si = self.records_si_channel
        overrides = ["si.enabled=true"] if si else []
        key_of = {n: (_KEY_OF_SI[n] if si and n in _SI_NAMES else _KEY_OF[n]) for n in rec}
        for n, text in rec.items():
            overrides.append(f"{key_of[n]}={text}")
        try:
            return Case.from_mapping({}, overrides, source=self.path).problem()
        except InputError as exc:
            name = next((n for n in rec if exc.parameter in (n, key_of[n])), None)
            if name is None:
                raise InputError(f"{self.path}: the recorded parameters", exc.allowed, exc.value,
                                 f"{exc.parameter}: {exc.reason}" if exc.reason else exc.parameter) from None
            raise InputError(self.recorded_where(name), exc.allowed, exc.value, exc.reason) from None

    # ---- conversion ----------------------------------------------------------------------------
    def data(self, *, scale: ChannelScale | None = None, observables=None) -> ProfileData:
        """The profiles in the model's variables.

        Parameters
        ----------
        scale : ChannelScale, optional
            h and g for columns in SI units; default: the channel the file records. Data in
            SI units without either are an error saying what is missing.
        observables : sequence of str, optional
            The observables to fit; default: one per :data:`OBSERVABLE_GROUPS` (module docstring).
        """
        cols = self.columns
        present = [k for k in OBSERVABLES if k in cols]
        if not present:
            raise InputError(f"{self.path}: columns", "at least one of " + ", ".join(OBSERVABLES),
                             [c.header for c in cols.values()])
        ignored = dict(self.unused)
        if observables is not None:
            if isinstance(observables, str):
                observables = [s.strip() for s in observables.split(",") if s.strip()]
            chosen = []
            for k in observables:
                if k not in present:
                    raise InputError("observables", f"columns of {self.path} among " + ", ".join(present), k)
                if k in chosen:
                    raise InputError("observables", "each observable once", k)
                chosen.append(k)
            if not chosen:
                raise InputError("observables", "at least one of " + ", ".join(present), observables)
            for k in present:
                if k not in chosen:
                    ignored[cols[k].header] = "not among the observables asked for"
        else:
            chosen = []
            for group in OBSERVABLE_GROUPS:
                have = [k for k in group if k in present]
                if not have:
                    continue
                pick = next((k for k in have if k + "_err" in cols), have[0])
                chosen.append(pick)
                for k in have:
                    if k != pick:
                        ignored[cols[k].header] = f"the same measurement as {pick}"
        for k in present:
            if k not in chosen and k + "_err" in cols:
                ignored[cols[k + "_err"].header] = f"the error bars of {k}, not fitted"
        chosen = [k for k in OBSERVABLES if k in chosen]
        with_e = [k for k in chosen if k + "_err" in cols]
        if with_e and len(with_e) < len(chosen):
            raise InputError(f"{self.path}: error bars", "given for every fitted observable or for none",
                             f"error bars for {', '.join(with_e)} only", "weights with and without error bars cannot "
                             "be compared; choose the observables")

        need = [cols[n] for n in ("y", *chosen, *[k + "_err" for k in chosen]) if n in cols]
        for c in need:  # every unit checked (known, of the right dimension) before the scale is asked for
            if c.unit is not None:
                _unit_factor(c.unit, _SCALING[c.name.removesuffix("_err")][0], f"{self.path}, column {c.header}")
        physical = [c for c in need if c.unit is not None and not _is_dimensionless(c.unit)]
        notes = [self.snapshot] if self.snapshot else []
        if physical and scale is None:
            scale = self.recorded_scale()
            if scale is None:
                raise InputError("channel", "given to convert SI data to the model's variables (the --si flags, a "
                                 "--case file with [si] enabled = true, or a data file that records its channel)",
                                 "none", f"{self.path}: column {physical[0].header!r} is in physical units; "
                                 "Y = y/h, U = u/sqrt(gh), T = v^2/(3gh) need the channel width h and gravity g")
        if physical:
            notes.append("converted to the model's variables with " + scale.describe())
        y = self._convert(cols["y"], "y", scale)
        lo, hi = -1e-9, 1 + 1e-9
        bad = np.nonzero((y < lo) | (y > hi))[0]
        if bad.size:
            i = int(bad[0])
            c = cols["y"]
            inside = "in [0, 1] (y/h)" if c.unit is None or _is_dimensionless(c.unit) else \
                f"inside the channel, [0, {scale.width:.6g}] m (h = {scale.width:.6g} m, {scale.source})"
            raise InputError(self.where(i, c.header), inside, float(c.values[i]))
        y = np.clip(y, 0.0, 1.0)
        values, errors, columns = {}, {}, {"y": cols["y"].header}
        for k in chosen:
            values[k] = self._convert(cols[k], k, scale)
            if k == "solid_fraction":  # a volume fraction: outside [0, 1] the unit is wrong (percent?)
                bad = np.nonzero((values[k] < 0) | (values[k] > 1))[0]
                if bad.size:
                    raise InputError(self.where(int(bad[0]), cols[k].header), "in [0, 1] (a volume fraction; "
                                     "give [%] in the header for percent)", float(cols[k].values[bad[0]]))
            columns[k] = cols[k].header
            if k + "_err" in cols:
                errors[k] = self._convert(cols[k + "_err"], k, scale)
                columns[k + "_err"] = cols[k + "_err"].header
        return ProfileData(y=y, values=values, errors=errors, source=self.path, columns=columns, ignored=ignored,
                           notes=tuple(notes))

    def _convert(self, col: _Column, kind: str, scale):
        dim, ph, pg = _SCALING[kind]
        if col.unit is None:
            return col.values.astype(float)
        factor, dimensionless = _unit_factor(col.unit, dim, f"{self.path}, column {col.header}")
        if dimensionless:
            return col.values * factor
        return col.values * (factor / (scale.width ** ph * scale.gravity ** pg))


def _is_dimensionless(unit: str) -> bool:
    try:
        return bool(_registry().Quantity(1.0, unit).dimensionless)
    except Exception:  # noqa: BLE001 (checked again, with a message, by _unit_factor)
        return False


def _unit_factor(unit: str, dimension: str, where: str):
    """(factor to SI base units, dimensionless?) of ``unit`` for a column of SI ``dimension``."""
    ureg = _registry()
    allowed = "dimensionless" if dimension == "[]" else f"a unit of {dimension} (or dimensionless: the model's variable)"
    try:
        q = ureg.Quantity(1.0, unit)
        dimensionless = bool(q.dimensionless)
        ok = dimensionless or q.check(dimension)
    except Exception:  # noqa: BLE001 (pint raises many types on text it cannot parse)
        raise InputError(where, f"in {allowed}", unit, "not a unit pint knows") from None
    if not ok:
        raise InputError(where, f"in {allowed}", unit, f"it has units of {q.dimensionality}")
    try:
        factor = float(q.to_base_units().magnitude)
    except Exception:  # noqa: BLE001 (offset units such as degC)
        raise InputError(where, f"in {allowed}", unit, "not a multiplicative unit") from None
    if not (math.isfinite(factor) and factor > 0):
        raise InputError(where, f"in {allowed}", unit, "its scale factor is not a positive number")
    return factor, dimensionless


# ---------------------------------------------------------------------------------------------
# Reading files
# ---------------------------------------------------------------------------------------------
def _known_column(name: str) -> bool:
    return name == "y" or name in OBSERVABLES or name.removesuffix("_err") in OBSERVABLES and name.endswith("_err")


def read_profiles(path, *, time=None, units=None) -> ProfileFile:
    """Read a profile file: a CSV (text) or the NetCDF file of ``grainflow transient``.

    Parameters
    ----------
    path : str or Path
    time : float, optional
        NetCDF only: read the snapshot nearest to this time (units √(h/g)); default the last.
    units : dict, optional
        Column name -> unit text for columns whose header gives no unit (e.g. ``{"y": "mm"}``).

    Returns
    -------
    ProfileFile

    Raises
    ------
    InputError
        One line naming the file and, where it applies, the row and the column.
    """
    name = str(path)
    units = dict(units or {})
    for k, u in units.items():
        if not _known_column(k):
            raise InputError("units", "NAME=UNIT with NAME among y, " + ", ".join(OBSERVABLES) + " (or <name>_err)", k)
        if not isinstance(u, str) or not u.strip():
            raise InputError("units", "NAME=UNIT with a unit such as mm or m/s", f"{k}={u}")
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise InputError(name, "an existing file", name, "no such file") from None
    except IsADirectoryError:
        raise InputError(name, "a file", name, "it is a folder") from None
    except OSError as exc:
        raise InputError(name, "a readable file", name, one_line(exc.strerror or str(exc))) from None
    if raw[:4] in (b"CDF\x01", b"CDF\x02", b"CDF\x05") or raw[:8] == b"\x89HDF\r\n\x1a\n":
        return _read_netcdf(name, time, units)
    if time is not None:
        raise InputError("time", "given only for a NetCDF file (transient snapshots)", time, f"{name} is not one")
    return _read_csv(name, raw, units)


def _text_of(name, raw: bytes) -> str:
    if not raw.strip():
        raise InputError(name, "a CSV file with a header line and data rows", "an empty file")
    nul = raw.find(b"\x00")
    if nul >= 0:
        raise InputError(name, "a text (CSV) file or the NetCDF file of grainflow transient",
                         f"binary data (a NUL byte at offset {nul})")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(name, "a text (CSV) file in UTF-8 or the NetCDF file of grainflow transient",
                         f"bytes that are not UTF-8 text (offset {exc.start})") from None


def _read_csv(name, raw: bytes, units) -> ProfileFile:
    text = _text_of(name, raw)
    recorded, model = {}, {}
    header, rows, lines = None, [], []
    for lineno, line in enumerate(text.replace("\r\n", "\n").replace("\r", "\n").split("\n"), 1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            m = _RECORD.fullmatch(s)
            if m:
                store = recorded if m[1] == "parameter" else model
                if m[2] in store:
                    raise InputError(f"{name}, line {lineno}", f"a parameter recorded once ({m[2]})", s,
                                     f"also on line {store[m[2]][1]}")
                store[m[2]] = (m[3], lineno)
            continue
        try:
            cells = next(csv.reader([line], strict=True))
        except csv.Error as exc:
            raise InputError(f"{name}, line {lineno}", "a line of comma-separated values", one_line(line, 60),
                             one_line(str(exc))) from None
        if header is None:
            header = (cells, lineno)
        else:
            rows.append(cells)
            lines.append(lineno)
    if header is None:
        raise InputError(name, "a CSV file with a header line and data rows", "only comments and blank lines")
    cells, hline = header
    names, parsed = [], []
    for j, cell in enumerate(cells):
        m = _HEADER.fullmatch(cell.strip())
        if not m:
            raise InputError(f"{name}, line {hline} (header), column {j + 1}",
                             "a column name such as y or flow_velocity, optionally with a unit: 'y [mm]'", cell,
                             "columns are separated by commas" if any(c in cell for c in ";\t") else "")
        col, unit = m[1], (m[2].strip() if m[2] is not None else None)
        if not _known_column(col):
            raise InputError(f"{name}, line {hline} (header), column {j + 1}",
                             "one of y, " + ", ".join(OBSERVABLES) + " (and <name>_err), optionally with a unit",
                             cell, "unknown column")
        if col in names:
            raise InputError(f"{name}, line {hline} (header)", "a header with each column once", cell,
                             f"{col} is column {names.index(col) + 1} and column {j + 1}")
        if unit == "":
            unit = None
        if col in units:
            if unit is not None and unit != units[col]:
                raise InputError("units", f"no second unit for {col} (the header of {name} gives [{unit}])",
                                 f"{col}={units[col]}")
            unit = units[col]
        names.append(col)
        parsed.append((col, cell.strip(), unit))
    if "y" not in names:
        raise InputError(f"{name}, line {hline} (header)", "a header with a column y (y/h, or y with a unit)",
                         ",".join(cells))
    for col in names:
        if col.endswith("_err") and col.removesuffix("_err") not in names:
            raise InputError(f"{name}, line {hline} (header)", f"a column {col.removesuffix('_err')} beside {col}",
                             ",".join(cells), "error bars without their values")
    for k in units:
        if k not in names:
            raise InputError("units", f"names of columns of {name}: " + ", ".join(names), k)
    # error bars without a unit of their own are in the unit of their values
    unit_of = {col: unit for col, _, unit in parsed}
    parsed = [(col, head, unit_of.get(col.removesuffix("_err")) if unit is None and col.endswith("_err") else unit)
              for col, head, unit in parsed]
    if not rows:
        raise InputError(name, "a CSV file with data rows below the header", "a header only")
    pf = ProfileFile(path=name, kind="CSV", columns={}, recorded=recorded, recorded_model=model, lines=tuple(lines))
    data = np.empty((len(rows), len(names)))
    for i, row in enumerate(rows):
        if len(row) != len(names):
            raise InputError(f"{name}, row {i + 1} (line {lines[i]})", f"{len(names)} values like the header",
                             one_line(",".join(row), 60), f"it has {len(row)}")
        for j, cell in enumerate(row):
            c = cell.strip()
            v = float(c) if _NUMBER.fullmatch(c) else math.nan
            if not math.isfinite(v):
                raise InputError(pf.where(i, parsed[j][1]), "a finite number", c)
            data[i, j] = v
    columns = {}
    for j, (col, head, unit) in enumerate(parsed):
        columns[col] = _Column(col, head, unit, data[:, j])
        _check_values(pf, columns[col])
    return dataclasses.replace(pf, columns=columns)


def _check_values(pf: ProfileFile, col: _Column):
    """Error bars must be positive (standard errors; zero would give a point infinite weight).

    The observables themselves need only be finite: a noisy estimate of a small T or s/d
    may well come out negative, and the fit should see it as measured.
    """
    v = col.values
    if col.name.endswith("_err"):
        bad = np.nonzero(~(v > 0))[0]
        if bad.size:
            raise InputError(pf.where(int(bad[0]), col.header), "a positive number (a standard error)",
                             float(v[bad[0]]))


def _read_netcdf(name, time, units) -> ProfileFile:
    import xarray as xr

    if units:
        raise InputError("units", "given only for a CSV file (a NetCDF variable carries its units attribute)",
                         ",".join(f"{k}={u}" for k, u in units.items()))
    try:
        ds = xr.open_dataset(name, engine="scipy")
        ds.load()
    except Exception as exc:  # noqa: BLE001 (the NetCDF reader raises many types on a damaged file)
        raise InputError(name, "a NetCDF-3 file of grainflow transient", "a file that cannot be read",
                         one_line(f"{type(exc).__name__}: {exc}", 160)) from None
    with ds:
        obs = [k for k in OBSERVABLES if k in ds.variables]
        if "y" not in ds.coords or not obs:
            raise InputError(name, "a NetCDF file with a coordinate y and any of " + ", ".join(OBSERVABLES),
                             sorted(map(str, ds.variables)))
        y = np.asarray(ds["y"].values, dtype=float)
        if y.ndim != 1 or y.size == 0:
            raise InputError(f"{name}, coordinate y", "one-dimensional and not empty", y.shape)
        snapshot, idx = "", None
        if time is not None and "time" not in ds.dims:
            raise InputError("time", "given only for a file of snapshots (a dimension time)", time,
                             f"{name} has none")
        if "time" in ds.dims:
            times = np.asarray(ds["time"].values, dtype=float)
            if times.size == 0 or not np.all(np.isfinite(times)):
                raise InputError(f"{name}, coordinate time", "finite snapshot times", times)
            span = max(abs(float(times[-1])), 1.0)
            if time is None:
                idx = times.size - 1
            else:
                try:
                    t = float(time)
                except (TypeError, ValueError):
                    raise InputError("time", "a number (a snapshot time, units sqrt(h/g))", time) from None
                if not math.isfinite(t) or t < times.min() - 1e-9 * span or t > times.max() + 1e-9 * span:
                    raise InputError("time", f"within the snapshots of {name}, [{times.min():.6g}, {times.max():.6g}]",
                                     time)
                idx = int(np.argmin(np.abs(times - t)))
            outcome = str(ds.attrs.get("outcome", ""))
            t_out = ds.attrs.get("outcome_time")
            snapshot = f"snapshot {idx + 1} of {times.size}, time {times[idx]:.6g} sqrt(h/g)"
            if time is not None:
                snapshot += f" (the nearest to {float(time):.6g})"
            if outcome == "steady" and t_out is not None and times[idx] >= float(t_out) - 1e-9 * span:
                snapshot += ": the steady state"
            elif outcome:
                snapshot += f": not the steady state (the run's outcome: {outcome}" + \
                    (f" at time {float(t_out):.6g})" if t_out is not None else ")")
        pf = ProfileFile(path=name, kind="NetCDF", columns={}, recorded={}, recorded_model={},
                         y_locations=tuple(float(v) for v in y), snapshot=snapshot)
        columns = {"y": _Column("y", "y", _nc_unit(ds["y"]), y)}
        bad = np.nonzero(~np.isfinite(y))[0]
        if bad.size:
            raise InputError(f"{name}, coordinate y", "finite positions", float(y[bad[0]]))
        for k in obs:
            var = ds[k]
            if var.dims == ("time", "y") and idx is not None:
                v = np.asarray(var.values[idx], dtype=float)
            elif var.dims == ("y",):
                v = np.asarray(var.values, dtype=float)
            else:
                raise InputError(f"{name}, variable {k}", "on the dimensions (time, y) or (y)", var.dims)
            col = _Column(k, k, _nc_unit(var), v)
            bad = np.nonzero(~np.isfinite(v))[0]
            if bad.size:
                raise InputError(pf.where(int(bad[0]), k), "a finite number", float(v[bad[0]]))
            _check_values(pf, col)
            columns[k] = col
        recorded = {}
        for key, val in ds.attrs.items():
            if key.startswith("parameter_"):
                val = val.item() if hasattr(val, "item") else val
                recorded[key.removeprefix("parameter_")] = (repr(float(val)) if isinstance(val, (int, float))
                                                            and not isinstance(val, bool) else str(val), None)
        unused = {str(k): "the steady solver's profile, not a snapshot" if str(k).startswith("steady_") else
                  "not an observable of the fit" for k, var in ds.data_vars.items()
                  if "y" in var.dims and str(k) not in obs}
    return dataclasses.replace(pf, columns=columns, recorded=recorded, unused=unused)


def _nc_unit(var):
    u = str(var.attrs.get("units", "")).strip()
    return None if u in _MODEL_UNITS else u


# ---------------------------------------------------------------------------------------------
# The model
# ---------------------------------------------------------------------------------------------
def _observables(problem, y, law):
    r"""Every observable of the model at the points ``y``: U, V, T = V²/D, S, s/d and ν = ν_cell (1 + s/d)^−D.

    ``law`` is the :class:`~grainflow.density.DensityLaw` of the grains (D and ν_cell).
    """
    e = solve_steady(problem, n_points=3).evaluate(y)
    v, gap = e["thermal_velocity"], e["gap"]
    sd = gap / problem.delta
    return {"flow_velocity": e["flow_velocity"], "thermal_velocity": v, "granular_temperature": law.granular_temperature(v),
            "gap": gap, "gap_over_diameter": sd, "solid_fraction": law.solid_fraction(sd)}


def _logistic(v):
    return 1.0 / (1.0 + math.exp(-v))


def _model(problem: ChannelProblem, b0: float, names, theta, y, law):
    kw = {}
    for n, v in zip(names, theta):
        if n in _UNIT_INTERVAL:
            kw[n] = _logistic(v)  # (0, 1)
        elif n == "b":
            kw["gamma"] = problem.gamma * math.exp(v) / b0  # gamma = b (1 - eps^2), eps fixed
        else:
            kw[n] = math.exp(v)
    p = dataclasses.replace(problem, **kw)
    return _observables(p, y, law), p


#: fitted through a logistic map onto (0, 1) instead of in log space
_UNIT_INTERVAL = ("wall_restitution", "wall_restitution_right", "free_space")


def _start_value(problem: ChannelProblem, n: str, b: float) -> float:
    """The fit variable of ``n`` at the start (log of a constant, logit of e_w)."""
    if n in _UNIT_INTERVAL:
        e = {"wall_restitution": problem.wall_restitution, "wall_restitution_right": problem.restitution_right,
             "free_space": problem.free_space}[n]
        e = min(max(e, 1e-6), 1 - 1e-6)
        return math.log(e / (1 - e))
    if n == "b":
        return math.log(b)
    if n in ("slip_length", "slip_length_right"):  # no slip (0) starts from one diameter
        c = problem.slip_length if n == "slip_length" else problem.slip_right
        return math.log(c if c > 0 else 1.0)
    v = {"a_right": problem.a_right_wall}.get(n, None)
    return math.log(v if v is not None else getattr(problem, n))


# ---------------------------------------------------------------------------------------------
# Identifiability before any solving: the exponents through which the constants enter
# ---------------------------------------------------------------------------------------------
def _wall_names(problem: ChannelProblem, names):
    """The fitted names acting on each wall: (wall 0, wall 1) dicts a / e / c -> name."""
    w0 = {"a": "a", "e": "wall_restitution", "c": "slip_length"}
    w1 = {}
    for key, base, attr in (("a", "a", "a_right"), ("e", "wall_restitution", "wall_restitution_right"),
                            ("c", "slip_length", "slip_length_right")):
        # the wall at Y = 1 follows the wall at Y = 0 while its value is unset and not fitted itself
        w1[key] = base if getattr(problem, attr) is None and attr not in names else attr
    return w0, w1


def _structural_rows(problem: ChannelProblem, names, observables):
    """Rows (dict name -> exponent) of the log-combinations of constants that the observables depend on."""
    groups = {"velocity": "flow_velocity" in observables,
              "thermal": any(k in observables for k in ("thermal_velocity", "granular_temperature"))}
    w0, w1 = _wall_names(problem, names)
    symmetric = problem.symmetric and all(w0[k] == w1[k] for k in w0 if w0[k] in names or w1[k] in names)
    rows = [{"b": 1.0 if problem.gamma > 0 else 0.0, "r": -1.0}]  # beta = b (1 - eps^2)/(r delta^2)
    for w, e_w in ((w0, problem.wall_restitution), (w1, problem.restitution_right)):
        # kappa_w = a (1 - e_w^2)/(2 r delta): a has no effect on an adiabatic wall (e_w = 1)
        row = {w["e"]: 1.0, "r": -1.0}
        row[w["a"]] = 1.0 if e_w < 1 else 0.0
        rows.append(row)
    # the slip moves U itself and, through the slip heating C Sigma0^2 mu of [14'], the wall condition of V
    # (and so every observable, density included); for unequal walls also Sigma0
    rows += [{w0["c"]: 1.0}, {w1["c"]: 1.0}]
    if groups["thermal"]:
        rows.append({"q": -0.25, "r": -0.25, "free_space": 0.5})  # V ~ (q r)^(-1/4) Delta H^(1/2)
    if groups["velocity"]:
        rows.append({"q": -0.75, "r": 0.25, "free_space": 0.5})  # U ~ r^(1/4) q^(-3/4) Delta H^(1/2)
    if any(k in observables for k in ("gap", "gap_over_diameter", "solid_fraction")):
        rows.append({"free_space": 1.0})  # s/d = Delta H V^2/(3 int V^2): the shape of V times Delta H
    return rows, symmetric


def _power(x: float) -> str:
    f = Fraction(x).limit_denominator(12)
    if abs(float(f) - x) > 1e-6:
        return f"^{x:.3g}"
    return "" if f == 1 else f"^{f.numerator}" if f.denominator == 1 else f"^({f})"


def _combination(vec, names) -> str:
    """'a*s, (1 - e_w^2)*s^-1' for a direction in the log constants that leaves the profiles unchanged."""
    vec = np.asarray(vec, float)
    big = np.max(np.abs(vec))
    first = next(c for c in vec if abs(c) > 1e-6 * big)
    vec = vec / big * math.copysign(1.0, first)  # largest exponent 1 in size, the first one positive
    terms = []
    for c, n in zip(vec, names):
        if abs(c) < 1e-3:
            continue
        label = {"wall_restitution": "(1 - e_w^2)", "wall_restitution_right": "(1 - e_w,right^2)"}.get(n, n)
        terms.append(f"{label}*s{_power(c)}")
    return ", ".join(terms)


def _why(names_in, observables, symmetric, problem) -> str:
    """The physics behind an inseparable combination, for the message."""
    s = set(names_in)
    if "free_space" in s and s - {"free_space"} <= set(SCALE_CONSTANTS) | {"wall_restitution", "slip_length"}:
        return ("U, V and P are unchanged when q, r, b, a, t and Delta H are scaled together; only density data "
                "(solid_fraction, gap_over_diameter or gap: s/d ~ Delta H) fix the scale")
    if s == {"t"}:
        return ("t does not enter U, V, T, s/h, s/d or nu: it cancels between P0 ~ t and the normalisation [16]; "
                "only the wall pressure measures it")
    if s in ({"a", "wall_restitution"}, {"a_right", "wall_restitution_right"}):
        return "a and e_w enter the model only as a (1 - e_w^2), in the wall condition [14]"
    if s == {"b"} and problem.gamma == 0:
        return "gamma = b (1 - eps^2) = 0: elastic grains, so b does not enter"
    if s == {"q"} and "flow_velocity" not in observables and not {"thermal_velocity", "granular_temperature"} & set(
            observables):
        return "the density profiles depend on the shape of V only (s/d = Delta H V^2/(3 int V^2)), not on q"
    if s <= {"a", "a_right"}:
        return "a has no effect on an adiabatic wall (e_w = 1)"
    return "the profiles depend on them only through beta ~ b/r, kappa_w ~ a (1 - e_w^2)/r, the slip, " \
           "V ~ (q r)^(-1/4) and U ~ r^(1/4) q^(-3/4)"


def _refuse_structural(problem: ChannelProblem, names, observables):
    rows, symmetric = _structural_rows(problem, names, observables)
    m = np.array([[row.get(n, 0.0) for n in names] for row in rows])
    for j, n in enumerate(names):  # a constant that enters no observed combination at all
        if not np.any(m[:, j]):
            raise InputError("fit", "constants that the fitted observables depend on", ",".join(names),
                             f"{n} is not determined: {_why([n], observables, symmetric, problem)}")
    _, sv, vt = np.linalg.svd(m)
    null = [vt[k] for k in range(len(names)) if k >= sv.size or sv[k] < 1e-9 * sv[0]]
    if null:
        v = null[0]
        inv = [n for n, c in zip(names, v) if abs(c) > 1e-6]
        raise InputError("fit", "constants these observables can separate", ",".join(names),
                         f"the profiles stay the same under {_combination(v, names)} for any s > 0: "
                         f"{_why(inv, observables, symmetric, problem)}; fix one of {', '.join(inv)}")


# ---------------------------------------------------------------------------------------------
# The fit
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FitResult:
    r"""Fitted constants with standard errors, correlations and the residual.

    Attributes
    ----------
    names : tuple of str
        The fitted constants, in the order of ``correlation``.
    values, standard_errors : dict
        name -> value and its standard error (NaN only for a constant on a bound of the
        fit, listed in ``at_bounds``: a limit, not a measurement).
    correlation : ndarray
        Correlation matrix of the constants (rows of constants on a bound are NaN).
    chi2, reduced_chi2 : float
        χ² and χ²/dof, dof = ``n_data`` − number of fitted constants (≥ 1).
    unidentifiable : list
        Always empty: fits of combinations the data cannot separate are refused (module docstring).
    problem : ChannelProblem
        The problem with the fitted constants.
    success : bool
        least_squares' convergence flag; message its reason.
    n_data, dof : int
    observables : tuple of str
    error_bars : bool
        True: the data's error bars; False: errors from the scatter (reduced χ² = 1 by construction).
    at_bounds : dict
        name -> "lower" or "upper" for constants stopped at a bound of the fit (1e-3 or 1e3).
    fixed : dict
        The parameters of the problem that were not fitted.
    density : DensityLaw
        The density law of the data (D, ν_cell) that the observables used.
    """

    names: tuple
    values: dict
    standard_errors: dict
    correlation: np.ndarray
    chi2: float
    reduced_chi2: float
    unidentifiable: list
    problem: ChannelProblem
    success: bool
    message: str
    n_data: int = 0
    dof: int = 0
    observables: tuple = ()
    error_bars: bool = True
    at_bounds: dict = field(default_factory=dict)
    fixed: dict = field(default_factory=dict)
    density: object = None

    @property
    def scale_note(self) -> str:
        """What sets the scale of the fitted constants ('' if no fitted constant scales with ΔH).

        U, V and P are unchanged when q, r, b, a, t and ΔH are multiplied together; with
        ΔH fixed the fitted values of these constants are proportional to it, and so to
        the choice of ν_cell behind it (ΔH = (3/D)(1 − ν̄/ν_cell)).
        """
        scaled = [n for n in self.names if n in SCALE_CONSTANTS]
        if not scaled or "free_space" in self.names:
            return ""
        dh = self.problem.free_space
        law = self.density
        ref = f", from nu_cell = {law.cell_packing:.4g} ({law.dimension}-D)" if law is not None else ""
        return (f"scale: {', '.join(scaled)} are proportional to the fixed free space Delta H = {dh:.6g}{ref}: "
                "U, V and P stay the same when q, r, b, a, t and Delta H are scaled together, and only density "
                "data fix the factor (fit free_space with them)")

    def summary(self) -> str:
        """The fitted constants as an aligned table, the fixed parameters, χ² and the correlation matrix."""
        w = max([len(n) for n in self.names] + [16])
        lines = [f"  {'fitted constant':{w}s} {'value':>16s} {'standard error':>15s}"]
        for n in self.names:
            v, se = self.values[n], self.standard_errors.get(n, math.nan)
            if n in self.at_bounds:
                side = self.at_bounds[n]
                lim = ("<= " if side == "lower" else ">= ") + f"{v:.6g}"
                lines.append(f"  {n:{w}s} {lim:>16s}   (at the {side} bound of the fit: the data push it further; "
                             "no standard error)")
            else:
                lines.append(f"  {n:{w}s} {v:16.10g} {(f'{se:.3g}' if math.isfinite(se) else 'n/a'):>15s}")
        if self.fixed:
            lines.append("  fixed: " + ", ".join(f"{k} = {v:g}" for k, v in self.fixed.items()))
        how = "from the error bars" if self.error_bars else "from the scatter (no error bars)"
        lines.append(f"  chi2 = {self.chi2:.6g} for {self.n_data} data and {len(self.names)} "
                     f"constant{'s' if len(self.names) > 1 else ''}: reduced chi2 "
                     f"= {self.reduced_chi2:.6g} ({self.dof} degrees of freedom; standard errors {how})")
        k = self.correlation.shape[0] if np.ndim(self.correlation) == 2 else 0
        idx = [i for i in range(k) if self.names[i] not in self.at_bounds]  # a constant on a bound has none
        if idx:
            cn = [self.names[i] for i in idx]
            cw = max([len(n) for n in cn] + [7])
            lines.append("  correlation:")
            lines.append(f"  {'':{w}s} " + " ".join(f"{n:>{cw}s}" for n in cn))
            for i in idx:
                cells = [f"{self.correlation[i, j]:{cw}.3f}" if math.isfinite(self.correlation[i, j])
                         else f"{'-':>{cw}s}" for j in idx]
                lines.append(f"  {self.names[i]:{w}s} " + " ".join(cells))
        if self.scale_note:
            lines.append("  " + self.scale_note)
        if not self.success:
            lines.append(f"  least_squares: {self.message}")
        return "\n".join(lines)


def _check_data(data: ProfileData):
    y = np.asarray(data.y, dtype=float)
    if y.ndim != 1 or y.size == 0 or not np.all(np.isfinite(y)) or np.any((y < 0) | (y > 1)):
        raise InputError("y", "finite positions in [0, 1] (y/h)", data.y)
    obs = [k for k in OBSERVABLES if k in data.values]
    unknown = [k for k in list(data.values) + list(data.errors) if k not in OBSERVABLES]
    if unknown:
        raise InputError("data", "observables among " + ", ".join(OBSERVABLES), unknown[0])
    if not obs:
        raise InputError("data", "at least one of " + ", ".join(OBSERVABLES), list(data.values))
    vals, errs = {}, {}
    for k in obs:
        v = np.asarray(data.values[k], dtype=float)
        if v.shape != y.shape or not np.all(np.isfinite(v)):
            raise InputError(f"data.values[{k!r}]", f"{y.size} finite numbers (one per y)", data.values[k])
        vals[k] = v
        if k in data.errors:
            e = np.asarray(data.errors[k], dtype=float)
            if e.shape != y.shape or not np.all(np.isfinite(e)) or np.any(e <= 0):
                raise InputError(f"data.errors[{k!r}]", f"{y.size} positive finite standard errors",
                                 data.errors[k])
            errs[k] = e
    with_e = [k for k in obs if k in errs]
    if with_e and len(with_e) < len(obs):
        raise InputError(f"{data.source or 'data'}: error bars", "given for every fitted observable or for none",
                         f"error bars for {', '.join(with_e)} only",
                         "weights with and without error bars cannot be compared; choose the observables")
    return y, obs, vals, errs


def fit_constants(problem: ChannelProblem, data: ProfileData, names, *, b=1.0, max_packing=None, dimension=3,
                  rank_tol=1e-6) -> FitResult:
    r"""Fit the constants ``names`` to ``data`` by weighted least squares, starting from ``problem``.

    Parameters
    ----------
    problem : ChannelProblem
        The start values of the fitted constants and the values of all the others.
    data : ProfileData
        Profiles in the model's variables (dimensionless).
    names : sequence of str or str
        Constants among :data:`FITTABLE` (a comma-separated string is split).
    b : float
        The value of b in ``problem`` (γ = b(1 − ε²)); fitting b keeps ε fixed.
    max_packing : float, optional
        ν_cell of the density law ν = ν_cell (1 + s/d)^−D (the SI channel's ν_max; default
        the model's cell of the dimension, π/4 or π/6).
    dimension : int
        D = 2 (disks) or 3 (spheres): the density law and T = V²/D of the data
        (:class:`grainflow.density.DensityLaw`).
    rank_tol : float
        Relative singular value of the weighted Jacobian below which a direction counts as
        not determined by the data.

    Returns
    -------
    FitResult

    Raises
    ------
    InputError
        Names outside FITTABLE, bad data, no more data than constants, or constants the
        data cannot determine (parameter ``fit``; see the module docstring).
    SolverError
        No steady solution at the start values, or least_squares did not converge.
    """
    if isinstance(names, str):
        names = [s.strip() for s in names.split(",") if s.strip()]
    names = tuple(names)
    if not names:
        raise InputError("fit", "at least one constant among " + ", ".join(FITTABLE), "")
    for n in names:
        if n not in FITTABLE:
            raise InputError("fit", "names among " + ", ".join(FITTABLE), n)
    if len(set(names)) < len(names):
        raise InputError("fit", "each constant once", ",".join(names))
    if not isinstance(problem, ChannelProblem):
        raise InputError("problem", "a ChannelProblem (for an SI channel: its .problem)", type(problem).__name__)
    if isinstance(b, bool) or not isinstance(b, (int, float)) or not (math.isfinite(b) and b > 0):
        raise InputError("b", "a positive finite number", b)
    from .density import DensityLaw

    try:
        law = DensityLaw(dimension, max_packing)
    except InputError as exc:
        raise exc.renamed("max_packing" if exc.parameter == "cell_packing" else exc.parameter) from None
    y, obs, vals, errs = _check_data(data)
    n_data = len(obs) * y.size
    if n_data <= len(names):
        raise InputError("fit", f"fewer constants than data ({n_data}: {y.size} points x {len(obs)} observables)",
                         ",".join(names), "with no degree of freedom left the residual cannot judge the fit "
                         "nor give error bars")
    for n, c in (("slip_length", problem.slip_length), ("slip_length_right", problem.slip_right)):
        if math.isinf(c):
            raise InputError(n, "finite for a fit (the steady model has no steady state with a frictionless wall)", c)
    _refuse_structural(problem, names, obs)
    try:
        _observables(problem, np.array([0.5]), law)
    except SolverError as exc:
        raise SolverError(f"no steady solution at the start values of the fit: {exc}") from None

    have_errors = bool(errs)
    # without error bars every observable gets equal relative weight: sigma = its largest magnitude
    sig = {k: errs[k] if have_errors else np.full(y.size, float(np.max(np.abs(vals[k]))) or 1.0) for k in obs}
    # The model's variables are of order one (T and s/d reach 1e-20 in a plug, U 1e4 for the thinnest grains):
    # values beyond 1e30 or error bars below 1e-30 are the wrong units, and would make the squares and cubes of
    # the weighted Jacobian inside least_squares overflow.
    for k in obs:
        if np.max(np.abs(vals[k])) > 1e30 or np.min(sig[k]) < 1e-30:
            raise InputError(f"{data.source or 'data'}: {k}", "values and error bars within 1e-30..1e30 (the "
                             "model's variables; are the units right?)", f"values up to {np.max(np.abs(vals[k])):.3g}"
                             f", errors down to {np.min(sig[k]):.3g}")
    target = np.concatenate([vals[k] / sig[k] for k in obs])
    weight = np.concatenate([1.0 / sig[k] for k in obs])
    big = 1e40  # residuals are clipped here (a failed fit): squares and cubes inside least_squares stay finite

    def resid(theta):
        try:
            pred, _ = _model(problem, b, names, theta, y, law)
        except (InputError, SolverError, ArithmeticError):
            return np.full(n_data, big)  # a failed model point: a large residual steers the trust region away
        with np.errstate(over="ignore", invalid="ignore"):
            r = np.concatenate([pred[k] for k in obs]) * weight - target
        return np.clip(np.nan_to_num(r, nan=big, posinf=big, neginf=-big), -big, big)

    lo = np.array([-30.0 if n in _UNIT_INTERVAL else math.log(CONSTANT_BOUNDS[0]) for n in names])
    hi = np.array([30.0 if n in _UNIT_INTERVAL else math.log(CONSTANT_BOUNDS[1]) for n in names])
    start = np.clip([_start_value(problem, n, b) for n in names], lo, hi)
    res = least_squares(resid, start, bounds=(lo, hi), method="trf", x_scale="jac", xtol=1e-14, ftol=1e-14,
                        gtol=1e-14, max_nfev=200 * (len(names) + 1))
    if res.status == 0:
        raise SolverError(f"the fit did not converge in {res.nfev} model evaluations ({res.message})")
    try:
        _, p_fit = _model(problem, b, names, res.x, y, law)
        r_fit = resid(res.x)
    except (InputError, SolverError) as exc:
        raise SolverError(f"no steady solution at the fitted constants: {exc}") from None
    if np.any(np.abs(r_fit) >= big):
        raise SolverError("the fit ended where the model has no steady solution (or the data are far beyond its scale)")
    chi2 = float(np.sum(r_fit**2))
    dof = n_data - len(names)

    # a central-difference Jacobian at the optimum (more accurate than the one of the iteration)
    step = 1e-4
    jac = np.empty((n_data, len(names)))
    for j in range(len(names)):
        e = np.zeros(len(names))
        e[j] = step
        jac[:, j] = (resid(res.x + e) - resid(res.x - e)) / (2 * step)
    # on a bound: least_squares' active set, or within 1e-9 (in the log) of a bound, where trf stops when the
    # optimum lies beyond it (its own test is relative to xtol = 1e-14, tighter than its last steps)
    near = 1e-9
    at_bounds = {n: ("lower" if res.active_mask[i] < 0 or res.x[i] - lo[i] < near else "upper")
                 for i, n in enumerate(names)
                 if (res.active_mask[i] != 0 or min(res.x[i] - lo[i], hi[i] - res.x[i]) < near)
                 and n not in _UNIT_INTERVAL}
    free = [i for i, n in enumerate(names) if n not in at_bounds]
    jf = jac[:, free]
    cov_theta = np.full((len(names), len(names)), math.nan)
    if free:
        if not np.all(np.isfinite(jf)):
            raise SolverError("the model has no steady solution next to the fitted constants (Jacobian)")
        _, sv, vt = np.linalg.svd(jf, full_matrices=False)
        weak = [k for k in range(len(free)) if sv[0] == 0 or sv[k] < rank_tol * sv[0]]
        if weak:
            k = weak[-1]
            fnames = [names[i] for i in free]
            ratio = sv[k] / sv[0] if sv[0] > 0 else 0.0
            inv = [n for n, c in zip(fnames, vt[k]) if abs(c) > 1e-3]
            raise InputError("fit", "constants these data determine", ",".join(names),
                             f"at the optimum the data do not constrain {_combination(vt[k], fnames)} "
                             f"(relative singular value {ratio:.1e} < {rank_tol:g}); fix one of {', '.join(inv)}")
        c = (vt.T / sv**2) @ vt
        # correlations do not depend on the scale of the errors (and the maps to the constants are increasing)
        cd = np.sqrt(np.diag(c))
        corr_free = c / np.outer(cd, cd)
        if not have_errors:
            c = c * (chi2 / dof)  # error bars from the scatter
        cov_theta[np.ix_(free, free)] = c
    vals_out, deriv = {}, []
    for n, th in zip(names, res.x):
        if n in _UNIT_INTERVAL:
            v = _logistic(th)
            deriv.append(v * (1 - v))
        else:
            v = math.exp(th)
            deriv.append(v)
        vals_out[n] = v
    cov = cov_theta * np.outer(deriv, deriv)  # elementwise: NaN rows of constants on a bound stay theirs
    se = {n: (float(math.sqrt(max(cov[i, i], 0.0))) if i in free else math.nan) for i, n in enumerate(names)}
    corr = np.full_like(cov, math.nan)
    if free:
        corr[np.ix_(free, free)] = corr_free
    # the parameters not fitted; a wall at Y = 1 that follows the wall at Y = 0 is not listed apart
    fixed = {f.name: getattr(p_fit, f.name) for f in dataclasses.fields(p_fit)
             if f.name not in names and getattr(problem, f.name) is not None}
    if "b" in names:
        fixed.pop("gamma", None)
    return FitResult(names=names, values=vals_out, standard_errors=se, correlation=corr, chi2=chi2,
                     reduced_chi2=chi2 / dof, unidentifiable=[], problem=p_fit, success=bool(res.success),
                     message=str(res.message), n_data=n_data, dof=dof, observables=tuple(obs),
                     error_bars=have_errors, at_bounds=at_bounds, fixed=fixed, density=law)


def check_plot_path(path) -> Path:
    """``path`` for :func:`plot_fit`, checked before any work: a .png, .pdf or .svg file in an existing folder."""
    p = Path(path)
    if p.suffix.lower() not in PLOT_FORMATS:
        raise InputError("plot", "a file name ending in " + ", ".join(PLOT_FORMATS), str(path))
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise InputError("plot", "a file in an existing folder", str(path), f"no folder {folder}")
    if p.is_dir():
        raise InputError("plot", "a file name, not a folder", str(path))
    return p


def plot_fit(fit: FitResult, data: ProfileData, path):
    """Data (with error bars) against the fitted model, one panel per observable in ``data.values``.

    Each panel's y label is the observable's entry of ``OBSERVABLE_LABELS`` (else the
    shared label of :mod:`grainflow.style`); the figure is in the shared style.

    Parameters
    ----------
    fit : FitResult
    data : ProfileData
        Every observable it holds gets a panel (in the order of ``OBSERVABLES``, then any other).
    path : path
        The figure; PNG, PDF or SVG by the suffix (written under a temporary name and renamed).

    The model's solid fraction and temperature follow the fit's density law (``fit.density``).

    Returns
    -------
    Path
    """
    from .style import COLUMN, LABELS, OBSERVABLE_LABELS as STYLE_LABELS, PAGE, figure_style, new_figure, save_figure

    known = globals().get("OBSERVABLES", ())
    obs = [k for k in known if k in data.values] + [k for k in data.values if k not in known]
    labels = {**STYLE_LABELS, **globals().get("OBSERVABLE_LABELS", {})}
    yy = np.linspace(0, 1, 401)
    from .density import DensityLaw

    model = _observables(fit.problem, yy, fit.density if fit.density is not None else DensityLaw())

    symbols = {"t": "t", "q": "q", "r": "r", "a": "a", "b": "b", "wall_restitution": "e_w", "slip_length": "c/d",
               "free_space": "\\Delta H",
               "a_right": "a_{Y=1}", "wall_restitution_right": "e_{w,Y=1}", "slip_length_right": "c_{Y=1}/d"}

    def constant(n):
        v, se = fit.values[n], fit.standard_errors.get(n, math.nan)
        text = f"{symbols[n]} = {v:.4g}" + (f" \\pm {se:.2g}" if math.isfinite(se) else "")
        return (f"${text}$" if n in symbols else text.replace("\\pm", "±")) + ("" if math.isfinite(se) else
                                                                               " (at a bound)")

    with figure_style():
        n = max(1, len(obs))
        fig, axes = new_figure(1, n, width=min(PAGE, COLUMN * max(1.0, 0.62 * n + 0.38)), height=2.6,
                               squeeze=False)
        for ax, k in zip(axes[0], obs):
            ax.errorbar(data.y, data.values[k], yerr=data.errors.get(k), fmt="o", ms=3, elinewidth=0.8,
                        label="data")
            if k in model:
                ax.plot(yy, model[k], "k-", lw=1.2, label="fitted model")
            ax.set_xlabel(LABELS["Y"])
            ax.set_ylabel(labels.get(k, f"$\\mathrm{{{k}}}$".replace("_", r"\_")))
            ax.set_xlim(0, 1)
        handles, entries = axes[0, 0].get_legend_handles_labels()
        order = sorted(range(len(entries)), key=lambda i: entries[i] != "data")  # the data first
        fig.legend([handles[i] for i in order], [entries[i] for i in order], loc="outside lower center", ncols=2)
        fig.suptitle("fitted: " + ", ".join(constant(n) for n in fit.names))
        return save_figure(fig, path)
