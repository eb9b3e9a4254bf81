"""The one YAML reader of the project: every YAML file it reads (patient.yaml, openBF inputs, a case given
as YAML) goes through `read_yaml`, which rejects a key written twice in one mapping.

PyYAML's safe loader keeps the last of two equal keys without a word, so a patient.yaml with two
`solver:` blocks would run with the second alone. Here that is bad input naming the key and both lines.
Errors are InputError (exit status 2): missing file, unreadable file, invalid YAML, a duplicate key, and,
with `mapping=True`, a top level that is not a mapping.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from ..errors import InputError


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key written twice in one mapping."""


def _mapping_no_duplicates(loader, node, deep=False):
    seen: dict = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        line = key_node.start_mark.line + 1
        try:
            first = seen.get(key)
        except TypeError:  # an unhashable key: construct_mapping reports it
            continue
        if first is not None:
            raise _DuplicateKey(key, first, line)
        seen[key] = line
    return loader.construct_mapping(node, deep=deep)


class _DuplicateKey(Exception):
    def __init__(self, key, first: int, line: int):
        super().__init__(key)
        self.key, self.first, self.line = key, first, line


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping_no_duplicates)


def parse_yaml(text: str, *, source: str, mapping: bool = False):
    """The data of YAML `text` (from `source`, named in errors)."""
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (a SafeLoader subclass)
    except _DuplicateKey as e:
        raise InputError(f"key '{e.key}' appears twice in one mapping (lines {e.first} and {e.line}); "
                         "accepted: each key once", source=source, field=str(e.key)) from None
    except yaml.YAMLError as e:
        raise InputError(f"not valid YAML ({' '.join(str(e).split())})", source=source) from None
    if mapping and not isinstance(data, dict):
        raise InputError(f"expected a mapping of keys at the top level, got {type(data).__name__}; see "
                         "docs/formats.md", source=source)
    return data


def read_yaml(path, *, mapping: bool = False):
    """The data of the YAML file at `path` (module docstring)."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InputError("file not found", source=str(path)) from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"cannot read the file ({e}); accepted: a readable UTF-8 YAML file", source=str(path)) from None
    return parse_yaml(text, source=str(path), mapping=mapping)
