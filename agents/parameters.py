"""Spec parameters: the constraints declared next to each one, and the one check every spec value passes.

A player's parameters are the keyword arguments of its ``__init__`` and of its task's (see
:mod:`agents.registry`); an argument typed with a dataclass (:class:`agents.dqn.config.DQNConfig`)
contributes that dataclass's fields instead. Each is annotated with its type and, where the type alone
does not say what is allowed, its constraints::

    alpha: Annotated[float, Range(0, 1)] = 0.7
    horizon: Annotated[int, Range(1, 500)] = 16
    ties: Annotated[str, OneOf("stay", "random")] = "random"

:meth:`Parameter.check` converts a spec value to the parameter's type (an int is accepted for a float),
refuses NaN and ±inf for every float, and tests each constraint; a bad value raises
:class:`ParameterError`, one line naming the player, the parameter, the value and what is allowed.
Ranges have upper bounds wherever a value sizes something (a horizon, a buffer), so that a typo is
refused before it allocates.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import itertools
import math
import textwrap
import typing
from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Any

from arena.core.errors import UserError, shortened

SPEC_TYPES = (int, float, bool, str)  # what a spec value can be (agents.spec)


class ParameterError(UserError, ValueError):
    """A spec parameter value of the wrong type or outside what the parameter allows."""


@dataclass(frozen=True)
class Range:
    """low ≤ value ≤ high (``None``: unbounded on that side; ``open_low``/``open_high`` exclude the bound)."""

    low: float | None = None
    high: float | None = None
    open_low: bool = False
    open_high: bool = False

    def admits(self, value: float) -> bool:
        if self.low is not None and (value <= self.low if self.open_low else value < self.low):
            return False
        return self.high is None or (value < self.high if self.open_high else value <= self.high)

    def __str__(self) -> str:
        low, high = _number(self.low), _number(self.high)
        if self.low is None and self.high is None:
            return "any value"
        if self.high is None:
            return f"{'>' if self.open_low else '≥'} {low}"
        if self.low is None:
            return f"{'<' if self.open_high else '≤'} {high}"
        return f"{'(' if self.open_low else '['}{low}, {high}{')' if self.open_high else ']'}"


def _article(kind: str) -> str:
    return f"{'an' if kind[0] in 'aeiou' else 'a'} {kind}"


def _number(value: float | None) -> str:
    """A bound as written: ``1``, ``0.5``, ``1000000``."""
    return str(int(value)) if value is not None and float(value).is_integer() else str(value)


@dataclass(frozen=True, init=False)
class OneOf:
    """One of a fixed set of words."""

    choices: tuple[str, ...]

    def __init__(self, *choices: str) -> None:
        object.__setattr__(self, "choices", choices)

    def admits(self, value: str) -> bool:
        return value in self.choices

    def __str__(self) -> str:
        return "one of " + ", ".join(self.choices)


Constraint = Range | OneOf


@dataclass(frozen=True)
class Parameter:
    """One spec parameter: its type, default (``inspect.Parameter.empty`` if it has none), constraints
    and, for a dataclass field, the field's docstring."""

    name: str
    kind: Any
    default: Any
    constraints: tuple[Constraint, ...] = ()
    doc: str = ""

    @property
    def allowed(self) -> str:
        """What the parameter takes, in words: ``a float in [0, 1]``, ``one of stay, random``."""
        words = [str(c) for c in self.constraints if isinstance(c, OneOf)]
        if words:
            return " and ".join(words)
        kind = getattr(self.kind, "__name__", str(self.kind))
        ranges = [f"in {c}" if c.low is not None and c.high is not None else str(c) for c in self.constraints]
        if kind == "float" and not ranges:
            return "a finite float"
        return " ".join([_article(kind), *ranges])

    def check(self, player: str, value: Any) -> Any:
        """``value`` converted to the parameter's type, or :class:`ParameterError` if it is not allowed.
        Parameters of other types (a plugin's own) are passed through unchecked."""
        if self.kind not in SPEC_TYPES:
            return value
        if self.kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if type(value) is not self.kind:
            problem = f"is not {_article(self.kind.__name__)}"
        elif self.kind is float and not math.isfinite(value):
            problem = "is not a finite number"
        else:
            failed = [constraint for constraint in self.constraints if not constraint.admits(value)]
            if not failed:
                return value
            problem = "is out of range" if isinstance(failed[0], Range) else "is not a choice"
        given = f"{self.name}={shortened(repr(value))}"
        raise ParameterError(f"{player} parameter {given} {problem}; it takes {self.allowed}")


@dataclass(frozen=True)
class Argument:
    """A keyword argument of a constructor and the spec parameters it is made of: itself, or the fields of
    its dataclass type (``config``)."""

    name: str
    parameters: tuple[Parameter, ...]
    config: type | None = None

    def value(self, values: dict[str, Any]) -> Any:
        """The argument's value from checked parameter values."""
        if self.config is None:
            return values[self.name]
        return self.config(**{parameter.name: values[parameter.name] for parameter in self.parameters})


def _parameter(name: str, hint: Any, default: Any, doc: str = "") -> Parameter:
    if typing.get_origin(hint) is Annotated:
        kind, *metadata = typing.get_args(hint)
        constraints = tuple(item for item in metadata if isinstance(item, Range | OneOf))
        return Parameter(name, kind, default, constraints, doc)
    return Parameter(name, hint, default, (), doc)


def field_docs(config: type) -> dict[str, str]:
    """The docstring under each field of a dataclass (the string literal that follows the field, as in
    CleanRL's ``Args``), read from its source; fields without one are left out."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(config)))
    body = next(node for node in tree.body if isinstance(node, ast.ClassDef)).body
    docs = {}
    for node, after in itertools.pairwise(body):
        is_doc = isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant)
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and is_doc:
            docs[node.target.id] = inspect.cleandoc(str(after.value.value))
    return docs


def config_parameters(config: type) -> tuple[Parameter, ...]:
    """The fields of a dataclass as parameters, with their defaults, constraints and docstrings."""
    hints, docs = typing.get_type_hints(config, include_extras=True), field_docs(config)
    return tuple(
        _parameter(field.name, hints[field.name], field.default, docs.get(field.name, ""))
        for field in dataclasses.fields(config)
    )


def arguments(function: Callable[..., Any], skip: int = 0) -> list[Argument]:
    """The keyword arguments of ``function`` (a constructor: ``self`` and the next ``skip`` positional
    arguments left out) as spec parameters; ``*args``/``**kwargs`` are not parameters."""
    hints = typing.get_type_hints(function, include_extras=True)
    free = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    found = []
    for parameter in list(inspect.signature(function).parameters.values())[1 + skip :]:
        if parameter.kind not in free:
            continue
        hint = hints.get(parameter.name, str)
        if dataclasses.is_dataclass(hint) and isinstance(hint, type):
            found.append(Argument(parameter.name, config_parameters(hint), hint))
        else:
            found.append(Argument(parameter.name, (_parameter(parameter.name, hint, parameter.default),)))
    return found
