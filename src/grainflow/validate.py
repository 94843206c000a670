r"""The one path by which an input value becomes a number grainflow computes with.

Every entry point ends here: keyword arguments of the API, command-line flags (which
become ``section.key=value`` overrides of a case), case-file keys and the values of a
sweep. Each helper returns the value as a plain Python ``float``, ``int``, ``str`` or
``bool``, or raises :class:`~grainflow.errors.InputError` naming the parameter and its
allowed range. The rules, the same everywhere:

* a number is a real number: ``int``, ``float``, numpy integers and floats (any width),
  ``fractions.Fraction``, or a string written in plain ASCII decimal notation
  (``"0.1"``, ``"1e-3"``); booleans (``True``, ``numpy.bool_``) are not numbers here, nor
  are complex numbers, full-width or other non-ASCII digits, or ``"0x10"`` in a string;
* NaN is never a value; infinity only where the range says so (``[0, inf]``);
* an integer is a number with no fractional part (``201``, ``201.0``, ``"2e2"``);
* a choice is one of a fixed set of strings; a switch is a real boolean.
"""

from __future__ import annotations

import math
import numbers
import re
from dataclasses import dataclass

import numpy as np

from .errors import InputError

# plain ASCII decimal notation: no full-width digits, no underscores, no hex
_DECIMAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_INFINITY = {"inf", "+inf", "infinity", "+infinity"}


def _fmt(x: float) -> str:
    """1e-06 -> 1e-6, 1e+06 -> 1e6, 0.5 -> 0.5."""
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    text = f"{x:g}"
    if "e" in text:
        mant, exp = text.split("e")
        text = f"{mant}e{int(exp)}"
    return text


@dataclass(frozen=True)
class Interval:
    """A range of real numbers, printed in interval notation (``[0, 1)``, ``[1e-06, 1e+06]``).

    ``hi = inf`` with ``hi_open = False`` admits infinity itself (``[0, inf]``).
    """

    lo: float
    hi: float
    lo_open: bool = False
    hi_open: bool = False

    def __str__(self) -> str:
        return f"{'(' if self.lo_open else '['}{_fmt(self.lo)}, {_fmt(self.hi)}{')' if self.hi_open else ']'}"

    @property
    def admits_infinity(self) -> bool:
        return self.hi == math.inf and not self.hi_open

    def holds(self, values) -> bool:
        """Whether every one of an array of values lies in the interval."""
        above = values > self.lo if self.lo_open else values >= self.lo
        below = values < self.hi if self.hi_open else values <= self.hi
        return bool(np.all(above & below))

    def __contains__(self, v: float) -> bool:
        above = v > self.lo if self.lo_open else v >= self.lo
        below = v < self.hi if self.hi_open else v <= self.hi
        return bool(above and below)


def to_float(name: str, value, allowed: str) -> float:
    """``value`` as a float by the rules of the module docstring (no range check; NaN and inf pass)."""
    if isinstance(value, (bool, np.bool_)):
        raise InputError(name, allowed, value, "a boolean is not a number here")
    if isinstance(value, str):
        s = value.strip()
        if _DECIMAL.fullmatch(s):
            return float(s)
        if s.lower() in _INFINITY:
            return math.inf
        raise InputError(name, allowed, value)
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        value = value[()]
    if isinstance(value, numbers.Real):
        try:
            return float(value)
        except OverflowError:  # a Python int beyond the float range
            raise InputError(name, allowed, value, "too large for a double-precision number") from None
    raise InputError(name, allowed, value)


def real(name: str, value, interval: Interval) -> float:
    """A real number in ``interval`` (InputError naming ``name`` and the interval otherwise)."""
    if type(value) in (float, int, np.float64):  # the common case, without building the message
        v = float(value)
        if v in interval and not math.isnan(v) and (not math.isinf(v) or (v > 0 and interval.admits_infinity)):
            return v
    allowed = f"a real number in {interval}"
    v = to_float(name, value, allowed)
    if math.isnan(v) or (math.isinf(v) and not (v > 0 and interval.admits_infinity)):
        raise InputError(name, allowed, value)
    if v not in interval:
        raise InputError(name, allowed, value)
    return v


def integer(name: str, value, lo: int, hi: int, what: str = "an integer") -> int:
    """An integer in [lo, hi]; integral floats and decimal strings (``"2e2"``) are taken."""
    allowed = f"{what} in [{lo}, {hi}]"
    if isinstance(value, (numbers.Integral, np.integer)) and not isinstance(value, (bool, np.bool_)):
        v = int(value)
    else:
        f = to_float(name, value, allowed)
        if not math.isfinite(f) or f != math.floor(f):
            raise InputError(name, allowed, value)
        v = int(f)
    if not lo <= v <= hi:
        raise InputError(name, allowed, value)
    return v


def choice(name: str, value, options) -> str:
    """One of ``options`` (strings), compared exactly."""
    options = tuple(options)
    if not isinstance(value, str) or value not in options:
        raise InputError(name, "one of " + ", ".join(options), value)
    return value


def switch(name: str, value) -> bool:
    """A boolean (``true``/``false`` in a case file or on the command line)."""
    if not isinstance(value, (bool, np.bool_)):
        raise InputError(name, "true or false", value)
    return bool(value)


def suggest(name: str, candidates) -> str:
    """' (did you mean X?)' for a misspelt name, or ''."""
    import difflib

    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.75)
    return f"did you mean {close[0]}?" if close else ""


def real_array(name: str, value, interval: Interval) -> np.ndarray:
    """An array of real numbers, each in ``interval`` (any shape; booleans and strings refused)."""
    if isinstance(value, np.ndarray) and value.dtype == np.float64:  # the common case, without the message
        if np.all(np.isfinite(value)) and interval.holds(value):
            return value.astype(float)
    allowed = f"real numbers in {interval}"
    if isinstance(value, (str, bytes)):
        raise InputError(name, allowed, value)
    if isinstance(value, (list, tuple)):  # a boolean or a string inside a list would be cast silently
        try:
            items = np.asarray(value, dtype=object).ravel()
        except Exception:  # noqa: BLE001
            raise InputError(name, allowed, value) from None
        if any(isinstance(x, (bool, np.bool_, str, bytes)) for x in items):
            raise InputError(name, allowed, value)
    try:
        arr = np.asarray(value)
    except Exception:  # noqa: BLE001 (ragged lists and the like)
        raise InputError(name, allowed, value) from None
    if arr.dtype.kind not in "iuf":
        raise InputError(name, allowed, value, "a boolean is not a number here" if arr.dtype.kind == "b" else "")
    arr = arr.astype(float)
    if not np.all(np.isfinite(arr)):
        raise InputError(name, allowed, value)
    if not interval.holds(arr):
        raise InputError(name, allowed, value)
    return arr
