"""Loud, specific errors.

Every bad input names the parameter, its value, its unit and the valid range, so a user can fix a case file
without reading the source.
"""

from __future__ import annotations

import math


class EhlError(Exception):
    """Base class of all ehl-jax errors."""


class ParameterError(EhlError, ValueError):
    """A parameter is outside its valid range (or missing: ``value`` None reads "(not given)")."""

    def __init__(self, name: str, value, unit: str, valid: str, hint: str = ""):
        self.name, self.value, self.unit, self.valid = name, value, unit, valid
        u = f" {unit}" if unit and unit != "-" else ""
        shown = "(not given)" if value is None else f"{value!r}{u}"
        msg = f"invalid parameter {name} = {shown}; valid range: {valid}"
        if hint:
            msg += f" ({hint})"
        super().__init__(msg)


class InputFileError(EhlError, ValueError):
    """A case, PSD or data file is malformed; the message gives file, line and column where known."""


class ConvergenceError(EhlError, RuntimeError):
    """A Newton solve failed even after retries; the message says where (speed, time) and why (residuals)."""

    def __init__(self, message: str, **info):
        self.info = info
        super().__init__(message)


class ValidityWarning(UserWarning):
    """Valid input for which the model's assumptions are stretched (e.g. a contact of a few asperities)."""


class ConvergenceWarning(UserWarning):
    """A solve finished only through a fallback that changes the numerical method (e.g. a Crank–Nicolson transient
    that went on with BDF2 where a step would not converge); the message says where and what was used."""


def check_positive(name: str, value, unit: str, allow_zero: bool = False) -> None:
    """Raise ParameterError unless value is a finite number > 0 (or >= 0)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, value, unit, ">= 0" if allow_zero else "> 0", "not a number") from None
    ok = math.isfinite(v) and (v >= 0 if allow_zero else v > 0)
    if not ok:
        raise ParameterError(name, value, unit, "finite and >= 0" if allow_zero else "finite and > 0")


def check_range(name: str, value, unit: str, lo: float, hi: float, lo_open: bool, hi_open: bool) -> None:
    """Raise ParameterError unless lo <(=) value <(=) hi."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = float("nan")
    ok = math.isfinite(v)
    ok = ok and ((v > lo) if lo_open else (v >= lo)) and ((v < hi) if hi_open else (v <= hi))
    if not ok:
        valid = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        raise ParameterError(name, value, unit, valid)
