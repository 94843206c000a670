"""Exception types of grainflow.

Both carry a one-line message: the command line prints it as it is (exit status 2 for
:class:`InputError`, 1 for :class:`SolverError`), so no message may hold a line break
or an unbounded dump of the offending value.
"""

from __future__ import annotations

#: longest repr of an offending value inside a message (a huge array or a whole file is cut)
MAX_VALUE_CHARS = 120


def one_line(text: str, limit: int | None = None) -> str:
    """``text`` with its line breaks folded into spaces (and cut to ``limit`` characters, if given)."""
    out = " ".join(str(text).split())
    if limit is not None and len(out) > limit:
        out = out[: limit - 1] + "…"
    return out


def value_repr(value) -> str:
    """A short one-line repr of an offending value for a message."""
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 (a value whose repr fails is still reported)
        text = f"<{type(value).__name__}>"
    return one_line(text, MAX_VALUE_CHARS)


class InputError(ValueError):
    """A parameter outside its allowed range.

    The message is one line that names the parameter and its allowed range, so
    that the command line can print it as it is.

    Parameters
    ----------
    parameter : str
        Public name of the offending parameter (e.g. ``"wall_restitution"``).
    allowed : str
        The allowed range in words or interval notation (e.g. ``"[0, 1]"``).
    value : object
        The value that was given.
    reason : str, optional
        Extra explanation appended to the message.
    """

    def __init__(self, parameter: str, allowed: str, value: object, reason: str = ""):
        self.parameter = parameter
        self.allowed = allowed
        self.value = value
        self.reason = reason
        msg = f"{parameter} must be {one_line(allowed)}; got {value_repr(value)}"
        if reason:
            msg += f" ({one_line(reason)})"
        super().__init__(msg)

    def renamed(self, parameter: str) -> "InputError":
        """The same error under another name (e.g. the case key behind an API parameter)."""
        return InputError(parameter, self.allowed, self.value, self.reason)


class SolverError(RuntimeError):
    """A solver could not produce a solution it can vouch for (one-line message)."""

    def __init__(self, message: str = ""):
        super().__init__(one_line(message))
