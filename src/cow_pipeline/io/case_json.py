"""A case JSON (the cases stage's output, and `case.json` beside every result; docs/formats.md) read back
into a validated `Case`. Writing is `Case.to_dict` through the stage's atomic writers."""

from __future__ import annotations

from ..case import Case
from .jsonfile import read_json


def read_case(path) -> Case:
    """The case in the JSON file at `path` (InputError naming the file and field if it is not one)."""
    return Case.from_dict(read_json(path), source=str(path))
