"""Exception types of grainflow."""

from __future__ import annotations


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
        msg = f"{parameter} must be {allowed}; got {value!r}"
        if reason:
            msg += f" ({reason})"
        super().__init__(msg)


    def renamed(self, parameter: str) -> "InputError":
        """The same error under another name (e.g. the case key behind an API parameter)."""
        return InputError(parameter, self.allowed, self.value, self.reason)


class SolverError(RuntimeError):
    """A solver could not produce a solution it can vouch for."""
