"""Agent spec strings: how a player is named on the command line and in result files.

Grammar::

    spec       := name [ "(" parameters ")" ] [ "@" checkpoint ]
    parameters := key "=" value { "," key "=" value }

``name`` and ``key`` are identifiers; ``value`` is an int, a float, ``true``/``false`` or a string
(quote it with ``'`` or ``"`` if it holds ``,`` or ``)``). ``checkpoint`` is a file path, or ``fresh``
(:data:`FRESH`): the player untrained, even one whose bare name plays a checkpoint shipped with the
package (a file named ``fresh`` is ``@./fresh``).
Examples: ``tracker``, ``mprl(h_y=6,r_agree=0.3,r_disagree=-0.1)``, ``dqn@runs/dqn/model.pt``,
``ql(alpha=0.5)@runs/ql/qtable.npz``. A list of specs (``--agents``) is split on top-level commas.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

from arena.core.errors import UserError, overflowed, shortened

_SPEC = re.compile(r"^\s*(?P<name>[A-Za-z_][\w-]*)\s*(?:\((?P<params>.*)\))?\s*(?:@(?P<checkpoint>.+))?$", re.S)
_KEY = re.compile(r"^[A-Za-z_]\w*$")
Value = int | float | bool | str
FRESH = "fresh"  # ``NAME@fresh``: the untrained player


class SpecError(UserError, ValueError):
    """A spec string that does not follow the grammar."""


@dataclass(frozen=True)
class AgentSpec:
    """A parsed spec: agent name, keyword parameters and an optional checkpoint path."""

    name: str
    params: dict[str, Value] = field(default_factory=dict)
    checkpoint: str | None = None

    def __str__(self) -> str:
        text = self.name
        if self.params:
            text += "(" + ",".join(f"{k}={_format(v)}" for k, v in sorted(self.params.items())) + ")"
        if self.checkpoint:
            text += "@" + self.checkpoint
        return text


def _format(value: Value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str) and (not _KEY.match(value) or value in ("true", "false")):
        return repr(value)
    return str(value)


def _split_top_level(text: str, separator: str = ",") -> list[str]:
    parts, depth, quote, current = [], 0, "", []
    for char in text:
        if quote:
            quote = "" if char == quote else quote
        elif char in "'\"":
            quote = char
        elif char == "(":
            depth += 1
        elif char == ")":
            depth -= 1
        elif char == separator and depth == 0:
            parts.append("".join(current))
            current = []
            continue
        current.append(char)
    if quote or depth:
        raise SpecError(f"unbalanced quotes or parentheses in {text!r}")
    parts.append("".join(current))
    return parts


def _parse_value(text: str) -> Value:
    text = text.strip()
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "'\"":
        return text[1:-1]
    if text in ("true", "false"):
        return text == "true"
    for kind in (int, float):
        try:
            number = kind(text)
        except ValueError:
            continue
        if overflowed(text, number):
            raise SpecError(f"the number {shortened(text)} is too large for a parameter")
        return number
    if not text:
        raise SpecError("empty parameter value")
    return text


def parse_spec(text: str) -> AgentSpec:
    """Parse one spec string; raises :class:`SpecError` with the reason."""
    match, shown = _SPEC.match(text), shortened(repr(text))
    if not match:
        raise SpecError(f"malformed agent spec {shown} (expected name(key=value,...)@checkpoint)")
    params: dict[str, Value] = {}
    if match["params"] is not None and match["params"].strip():
        for item in _split_top_level(match["params"]):
            key, sep, value = item.partition("=")
            key = key.strip()
            if not sep or not _KEY.match(key):
                raise SpecError(f"malformed parameter {shortened(repr(item.strip()))} in {shown} (expected key=value)")
            if key in params:
                raise SpecError(f"parameter {key!r} given twice in {shown}")
            params[key] = _parse_value(value)
    checkpoint = match["checkpoint"].strip() if match["checkpoint"] else None
    if match["checkpoint"] is not None and not checkpoint:
        raise SpecError(f"empty checkpoint path in {shown}")
    return AgentSpec(match["name"], params, checkpoint)


def split_specs(text: str) -> list[str]:
    """Split a comma-separated list of specs, keeping commas inside parentheses."""
    return [part.strip() for part in _split_top_level(text) if part.strip()]


def _with_checkpoint(spec: str, path: str) -> str:
    return str(replace(parse_spec(spec), checkpoint=path))


def checkpoint_relative_to(spec: str, folder: Path) -> str:
    """``spec`` with its checkpoint path, named from the working folder, written relative to ``folder``
    (the folder of the results file that stores it), so that the file means the same players whichever
    folder a command runs in; a spec without a checkpoint file (none, or ``@fresh``) is kept as it is."""
    checkpoint = parse_spec(spec).checkpoint
    if checkpoint is None or checkpoint == FRESH:
        return spec
    return _with_checkpoint(spec, os.path.relpath(checkpoint, folder))


def checkpoint_from(spec: str, folder: Path) -> str:
    """``spec`` of :func:`checkpoint_relative_to` with its checkpoint path named from the working folder
    again, to build the player."""
    checkpoint = parse_spec(spec).checkpoint
    if checkpoint is None or checkpoint == FRESH:
        return spec
    return _with_checkpoint(spec, str(folder / checkpoint))


def learner_spec(spec: str) -> AgentSpec:
    """The learner as it starts learning: the spec's checkpoint, or else the untrained player
    (``NAME@fresh``, even for a player whose bare name plays a shipped checkpoint)."""
    parsed = parse_spec(spec)
    return parsed if parsed.checkpoint else AgentSpec(parsed.name, parsed.params, FRESH)
