"""Parameter and state declarations shared by every model.

A model declares each parameter once, with its default, its valid range, its units and a long
name. The same declaration checks a single value from config and every value of a grid axis, so a
range can never be enforced in one place and forgotten in another.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any


class ParameterError(ValueError):
    """A parameter value outside what its declaration allows (message is one line).

    The message names parameters, not config keys: ``param`` is the parameter it begins with
    (None: a combination, e.g. the gear geometry), and :meth:`at` gives it under the key the caller
    knows the parameter by.
    """

    def __init__(self, message: str, param: str | None = None):
        if param is not None and not message.startswith(param):
            raise ValueError(f"a ParameterError about {param!r} must begin with it: {message!r}")
        super().__init__(message)
        self.param = param

    def at(self, key: str) -> str:
        """The message with its parameter named ``key`` (a combination's: after ``key``)."""
        message = str(self)
        return key + message[len(self.param):] if self.param is not None else f"{key} {message}"


@dataclass(frozen=True)
class Param:
    """One scalar model parameter.

    ``lower``/``upper`` bound the value; ``lower_open``/``upper_open`` make the bound strict.
    ``optional`` parameters may be ``None`` (for example a force ratio that, when given,
    defines the mean load instead of ``f_m``).
    """

    name: str
    default: float | None
    long_name: str
    units: str = "1"
    lower: float = -math.inf
    upper: float = math.inf
    lower_open: bool = False
    upper_open: bool = False
    optional: bool = False
    symbol: str = ""  # as in the papers, for figure labels (matplotlib mathtext)

    def allowed(self) -> str:
        if self.lower == -math.inf and self.upper == math.inf:
            text = "a finite number"
        elif self.upper == math.inf:
            text = f"{self.name} {'>' if self.lower_open else '>='} {self.lower:g}"
        elif self.lower == -math.inf:
            text = f"{self.name} {'<' if self.upper_open else '<='} {self.upper:g}"
        else:
            left = "(" if self.lower_open else "["
            right = ")" if self.upper_open else "]"
            text = f"{self.name} in {left}{self.lower:g}, {self.upper:g}{right}"
        return text + (" or null" if self.optional else "")

    def check(self, value: Any, key: str) -> float | None:
        """Return ``value`` as float, or raise ParameterError naming ``key`` and the range."""
        if value is None:
            if self.optional:
                return None
            raise ParameterError(f"{key} is required: allowed {self.allowed()} ({self.long_name})", key)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(
                f"{key} = {value!r} is not a number: allowed {self.allowed()} ({self.long_name})", key
            )
        value = float(value)
        below = value < self.lower or (self.lower_open and value == self.lower)
        above = value > self.upper or (self.upper_open and value == self.upper)
        if not math.isfinite(value) or below or above:
            raise ParameterError(
                f"{key} = {value:g} is out of range: allowed {self.allowed()} ({self.long_name})", key
            )
        return value


@dataclass(frozen=True)
class Integer:
    """One integer setting or parameter (a count: steps, periods), in ``[lower, upper]``
    (``upper`` None: unbounded)."""

    name: str
    default: int
    long_name: str
    lower: int = 0
    upper: int | None = None
    units: str = "1"

    def allowed(self) -> str:
        return f">= {self.lower}" if self.upper is None else f"in [{self.lower}, {self.upper}]"

    def check(self, value: Any, key: str) -> int:
        """Return ``value`` as int, or raise ParameterError naming ``key`` and the range."""
        whole = isinstance(value, numbers.Integral) or (isinstance(value, numbers.Real) and float(value).is_integer())
        if isinstance(value, bool) or not whole:
            raise ParameterError(f"{key} = {value!r} is not an integer: allowed {self.allowed()} ({self.long_name})")
        value = int(value)
        if value < self.lower or (self.upper is not None and value > self.upper):
            raise ParameterError(f"{key} = {value} is out of range: allowed {self.allowed()} ({self.long_name})")
        return value


@dataclass(frozen=True)
class State:
    """One component of a model's first-order state vector.

    A ``memory`` state obeys no differential equation (its ``rhs`` component is 0): the model's
    ``memory`` function sets it when a switching surface is crossed, e.g. the approach velocity at
    the instant a contact begins.
    """

    name: str
    long_name: str
    units: str = "1"
    memory: bool = False


@dataclass(frozen=True)
class ParamSet:
    """An ordered collection of :class:`Param` with lookup by name."""

    params: tuple[Param | Integer | Choice | Harmonics, ...]
    by_name: dict[str, Param | Integer | Choice | Harmonics] = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "by_name", {p.name: p for p in self.params})

    def __getitem__(self, name: str) -> Param | Integer | Choice | Harmonics:
        return self.by_name[name]

    def __contains__(self, name: str) -> bool:
        return name in self.by_name

    def __iter__(self):
        return iter(self.params)

    def defaults(self) -> dict[str, Any]:
        return {p.name: p.default for p in self.params}


@dataclass(frozen=True)
class Choice:
    """A parameter that takes one of a few named values (e.g. the stiffness wave's kind)."""

    name: str
    default: str
    choices: tuple[str, ...]
    long_name: str
    units: str = ""

    def allowed(self) -> str:
        return "one of " + ", ".join(self.choices)

    def check(self, value: Any, key: str) -> str:
        if value not in self.choices:
            raise ParameterError(f"{key} = {value!r} is not allowed: {self.allowed()} ({self.long_name})", key)
        return value


@dataclass(frozen=True)
class Harmonics:
    """A list of per-harmonic values (e.g. Fourier amplitudes); each element obeys ``element``."""

    name: str
    default: tuple[float, ...]
    element: Param
    long_name: str
    units: str = "1"

    def allowed(self) -> str:
        return f"a list whose elements satisfy {self.element.allowed()}"

    def check(self, value: Any, key: str) -> tuple[float, ...]:
        if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
            raise ParameterError(f"{key} = {value!r} is not a list: allowed {self.allowed()} ({self.long_name})", key)
        return tuple(self.element.check(v, f"{key}[{i}]") for i, v in enumerate(value))
