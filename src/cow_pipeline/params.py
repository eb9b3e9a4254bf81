"""Declared parameters: every key has one home with its unit and default; unknown keys are errors.

A block (a vessel, a boundary condition, the solver settings) declares its parameters as a tuple of
`Param`. `parse_block` checks a user's mapping against that declaration: unknown or misspelt keys
are rejected with the block's name and the accepted keys (and the closest match), missing required
keys are named, and values are checked for type and range.

A numeric parameter may declare its physical range, `range=(lo, hi)` in its own unit (inclusive), with
`why`, the reason for the bounds: every number read for it must be finite and within it, and the message
of one that is not states the range, the reason and the value ("must be within [0.9, 1.2] g/cm^3
(plasma 1.025 ... whole blood 1.04-1.07 ...), got 1.06e-06"). A list parameter with a range (a Fourier
series, a table column) has it checked element by element. `check_number` applies a declaration to a
number read elsewhere (a CSV cell), so that file readers use the same bounds and words.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, replace
from typing import Any, Mapping

from .errors import InputError

REQUIRED = object()


@dataclass(frozen=True, kw_only=True)
class Param:
    name: str
    unit: str
    doc: str
    default: Any = REQUIRED
    kind: type = float
    check: str | None = None  # "positive", "nonnegative", "fraction" (0 <= x < 1), or None
    choices: tuple | None = None
    range: tuple[float, float] | None = None  # physical range [lo, hi] in `unit`, bounds included
    why: str = ""  # the reason for `range`, stated in its messages and in docs/parameters.md

    def __post_init__(self):
        if self.range is not None:
            lo, hi = self.range
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi) or not self.why:
                raise ValueError(f"Param {self.name}: a range needs finite lo < hi and a reason (why)")

    def describe(self) -> str:
        d = "required" if self.default is REQUIRED else f"default {self.default!r}"
        return f"{self.name} [{self.unit}] ({d}): {self.doc}"

    def accepted(self) -> str:
        """The declared range and its reason, for messages and docs ('' without a range)."""
        if self.range is None:
            return ""
        unit = "" if self.unit in ("-", "") else f" {self.unit}"
        return f"[{self.range[0]:g}, {self.range[1]:g}]{unit} ({self.why})"

    def in_unit(self, name: str, unit: str, factor: float) -> "Param":
        """The same declaration for a column in another unit: value_there = factor * value_here (a vessel
        table's mm for the cm of VESSEL_SPEC), its range converted, its reason kept."""
        rng = None if self.range is None else (self.range[0] * factor, self.range[1] * factor)
        return replace(self, name=name, unit=unit, range=rng)


def _range_error(p: Param, value) -> str | None:
    """The message for a number outside p's range, or None."""
    if p.range is not None and not (p.range[0] <= value <= p.range[1]):
        return f"must be within {p.accepted()}, got {value!r}"
    return None


def check_number(p: Param, value, *, source: str | None, field: str, where: str = "") -> float:
    """A number read for declaration `p` outside a mapping (a CSV cell): finite, `p.check`, `p.range`.
    `where` (e.g. "row 7: ") prefixes the message. Returns the value as float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{where}expected a number in {p.unit}, got {value!r}", source=source, field=field)
    value = float(value)
    if not math.isfinite(value):
        raise InputError(f"{where}expected a finite number in {p.unit}, got {value!r}", source=source, field=field)
    msg = _check_message(p, value) or _range_error(p, value)
    if msg:
        raise InputError(where + msg, source=source, field=field)
    return value


def _check_message(p: Param, value) -> str | None:
    if p.check == "positive" and not value > 0:
        return f"must be positive ({p.unit}), got {value!r}"
    if p.check == "nonnegative" and not value >= 0:
        return f"must be zero or positive ({p.unit}), got {value!r}"
    if p.check == "fraction" and not (0.0 <= value < 1.0):
        return f"must satisfy 0 <= value < 1, got {value!r}"
    if p.check == "unit_interval" and not (0.0 < value <= 1.0):
        return f"must satisfy 0 < value <= 1, got {value!r}"
    return None


def _convert(p: Param, value: Any, *, block: str, source: str | None):
    field = f"{block}.{p.name}"
    if value is None and p.default is None:
        return None
    if p.kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"expected a number in {p.unit}, got {value!r}", source=source, field=field)
        value = float(value)
        if not math.isfinite(value):
            raise InputError(f"expected a finite number, got {value!r}", source=source, field=field)
    elif p.kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(f"expected a whole number, got {value!r}", source=source, field=field)
    elif p.kind is str:
        if not isinstance(value, str):
            raise InputError(f"expected text, got {value!r}", source=source, field=field)
    elif p.kind is bool:
        if not isinstance(value, bool):
            raise InputError(f"expected true or false, got {value!r}", source=source, field=field)
    elif p.kind is list:
        if not isinstance(value, (list, tuple)):
            raise InputError(f"expected a list, got {value!r}", source=source, field=field)
        if p.range is not None:  # a list of numbers (a table column, Fourier coefficients): each one checked
            value = [check_number(p, x, source=source, field=f"{field}[{k}]") for k, x in enumerate(value)]
    elif p.kind is dict:
        if not isinstance(value, Mapping):
            raise InputError(f"expected a mapping, got {value!r}", source=source, field=field)
    if p.choices is not None and value not in p.choices:
        raise InputError(f"got {value!r}; accepted: {', '.join(map(str, p.choices))}", source=source, field=field)
    if p.kind in (float, int):
        msg = _check_message(p, value) or _range_error(p, value)
        if msg:
            raise InputError(msg, source=source, field=field)
    return value


def parse_block(block: str, spec: tuple[Param, ...], data: Any, *, source: str | None = None) -> dict:
    """Check `data` against `spec`; return a dict with every declared key (defaults filled in)."""
    if not isinstance(data, Mapping):
        raise InputError(f"expected a mapping of parameters, got {type(data).__name__}", source=source, field=block)
    names = [p.name for p in spec]
    unknown = [k for k in data if k not in names]
    if unknown:
        k = unknown[0]
        close = difflib.get_close_matches(str(k), names, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise InputError(
            f"unknown key '{k}'{hint}; accepted keys: {', '.join(names)}", source=source, field=f"{block}.{k}"
        )
    out = {}
    for p in spec:
        if p.name in data:
            out[p.name] = _convert(p, data[p.name], block=block, source=source)
        elif p.default is REQUIRED:
            raise InputError(f"missing required key ({p.describe()})", source=source, field=f"{block}.{p.name}")
        else:
            out[p.name] = p.default
    return out


def spec_table(spec: tuple[Param, ...]) -> str:
    """Markdown table of a declaration, for docs."""
    rows = ["| key | unit | default | accepted | meaning |", "|---|---|---|---|---|"]
    for p in spec:
        d = "required" if p.default is REQUIRED else repr(p.default)
        acc = p.accepted() or (", ".join(map(str, p.choices)) if p.choices else "")
        rows.append(f"| `{p.name}` | {p.unit} | {d} | {acc.replace('|', '\\|')} | {p.doc.replace('|', '\\|')} |")
    return "\n".join(rows)

