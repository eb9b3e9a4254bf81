"""`geometry/variant.json`: the circle of Willis's variant in TopCoW's schema (anatomy/variant.py;
docs/formats.md, "variant.json"). The geometry stage writes it beside network.json; later stages read it
back with `read_variant`.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..anatomy.variant import CircleVariant
from .atomic import atomic_write_text
from .jsonfile import read_json


def variant_json_text(variant: CircleVariant) -> str:
    """The file's text (the content of `CircleVariant.to_dict`)."""
    return json.dumps(variant.to_dict(), indent=1) + "\n"


def write_variant(variant: CircleVariant, path) -> Path:
    """Write variant.json (to a temporary name, then renamed)."""
    path = Path(path)
    atomic_write_text(path, variant_json_text(variant))
    return path


def read_variant(path) -> CircleVariant:
    """variant.json read back; InputError naming the file and the field when it is missing, not JSON or
    not a variant (`CircleVariant.from_dict`)."""
    path = Path(path)
    return CircleVariant.from_dict(read_json(path), source=str(path))
