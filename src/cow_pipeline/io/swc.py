"""SWC files: one line per centerline point, ``id type x y z radius parent`` (whitespace separated).

SWC is the neuron-morphology format of NeuroMorpho.org (Cannon et al. 1998, J Neurosci Methods
84:49); BraVa (Wright et al. 2013, NeuroImage 82:170) publishes whole-brain arterial trees in it: x, y,
z and the radius in mm, ``parent`` the id of the point's parent (-1 at the root), ``type`` an integer
code (in BraVa a territory code, docs/geometry.md "SWC"). Lines starting with ``#`` (and the part of a
line after one) are comments; blank lines are skipped.

The reader is our own, not morphio's or navis's: it is 100 lines with no extra dependency (morphio is
a compiled package, navis pulls in pandas, trimesh and more), and both of those libraries interpret
the file as a neuron: morphio treats type 1 as the soma and refuses or rewrites the raw export's
duplicated points (a child branch that starts with a copy of its branch point's coordinates), navis
reindexes nodes. The geometry stage needs every point as written, the duplicates included, because
a duplicated point carries the radius of the child branch at its start (geometry/swc.py collapses it).

Checks (each an InputError naming the file, the line and the field): seven numeric columns; integer
id, type and parent; finite coordinates; a finite positive radius; unique ids; every parent an id of
the file; exactly one root; no cycle (every point reachable from the root).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError

COLUMNS = ("id", "type", "x", "y", "z", "radius", "parent")
_FORM = "an SWC line is `id type x y z radius parent` (7 numbers; parent -1 at the root)"


@dataclass(frozen=True)
class SwcTree:
    """The points of one SWC file, in file order. `parent[i]` is the index (into these arrays) of
    point i's parent, -1 at the root; `line[i]` is the point's line number in the file (1-based)."""

    source: str
    ids: np.ndarray  # (N,) int
    types: np.ndarray  # (N,) int
    xyz: np.ndarray  # (N, 3) float, mm
    radius: np.ndarray  # (N,) float, mm
    parent: np.ndarray  # (N,) int, index of the parent, -1 at the root
    line: np.ndarray  # (N,) int, line number in the file

    @property
    def root(self) -> int:
        return int(np.flatnonzero(self.parent < 0)[0])

    def children(self) -> list[list[int]]:
        ch: list[list[int]] = [[] for _ in range(len(self.ids))]
        for i, p in enumerate(self.parent):
            if p >= 0:
                ch[int(p)].append(i)
        return ch


def _int(text: str, col: str, src: str, ln: int) -> int:
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"not a number: {text!r}; {_FORM}", source=src, field=f"line {ln}: {col}") from None
    if not math.isfinite(v) or v != int(v):
        raise InputError(f"{text!r} is not an integer; {_FORM}", source=src, field=f"line {ln}: {col}")
    return int(v)


def _float(text: str, col: str, src: str, ln: int) -> float:
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"not a number: {text!r}; {_FORM}", source=src, field=f"line {ln}: {col}") from None
    if not math.isfinite(v):
        raise InputError(f"{text!r} is not a finite number; {_FORM}", source=src, field=f"line {ln}: {col}")
    return v


def read_swc(path) -> SwcTree:
    """Read and check an SWC file (module docstring). Raises InputError for bad input."""
    path = Path(path)
    src = str(path)
    try:
        text = path.read_text(errors="strict")
    except FileNotFoundError:
        raise InputError("file not found", source=src) from None
    except UnicodeDecodeError:
        raise InputError(f"not a text file; {_FORM}", source=src) from None
    ids, types, xyz, rad, par, lines = [], [], [], [], [], []
    for ln, raw in enumerate(text.splitlines(), 1):
        s = raw.split("#", 1)[0].strip()
        if not s:
            continue
        f = s.split()
        if len(f) != len(COLUMNS):
            what = "missing" if len(f) < len(COLUMNS) else "extra"
            col = COLUMNS[len(f)] if len(f) < len(COLUMNS) else "parent"
            raise InputError(f"{len(f)} columns ({what} columns); {_FORM}", source=src, field=f"line {ln}: {col}")
        ids.append(_int(f[0], "id", src, ln))
        types.append(_int(f[1], "type", src, ln))
        xyz.append([_float(f[k], COLUMNS[k], src, ln) for k in (2, 3, 4)])
        r = _float(f[5], "radius", src, ln)
        if not r > 0:
            raise InputError(f"radius {f[5]} mm: a radius must be positive", source=src, field=f"line {ln}: radius")
        rad.append(r)
        par.append(_int(f[6], "parent", src, ln))
        lines.append(ln)
    if not ids:
        raise InputError(f"no points (the file is empty or only comments); {_FORM}", source=src)
    index: dict[int, int] = {}
    for k, i in enumerate(ids):
        if i in index:
            raise InputError(f"id {i} is used again (first on line {lines[index[i]]}); ids must be unique",
                             source=src, field=f"line {lines[k]}: id")
        index[i] = k
    parent = np.full(len(ids), -1, dtype=int)
    roots = []
    for k, p in enumerate(par):
        if p == -1:
            roots.append(k)
            continue
        if p not in index:
            raise InputError(f"parent {p} is not the id of any point of the file (accepted: an id, or -1 at the "
                             "root)", source=src, field=f"line {lines[k]}: parent")
        parent[k] = index[p]
    if len(roots) != 1:
        if not roots:
            raise InputError("no root: no point has parent -1, so the parents form a cycle; a tree needs exactly "
                             "one root", source=src, field=f"line {lines[0]}: parent")
        raise InputError(f"{len(roots)} roots (parent -1) on lines {[lines[k] for k in roots[:10]]}; the file must "
                         "hold one tree with one root", source=src, field=f"line {lines[roots[1]]}: parent")
    # every point must reach the root by its parents; one that does not lies on (or hangs from) a cycle
    state = np.zeros(len(ids), dtype=np.int8)  # 0 unknown, 1 on the current parent walk, 2 reaches the root
    state[roots[0]] = 2
    for k0 in range(len(ids)):
        walk, k = [], k0
        while state[k] == 0:
            state[k] = 1
            walk.append(k)
            k = int(parent[k])
        if state[k] == 1:  # came back to a point of this walk
            cyc = walk[walk.index(k):]
            raise InputError(f"the parents form a cycle (ids {[ids[c] for c in cyc[:10]]}); an SWC file is a tree",
                             source=src, field=f"line {lines[k]}: parent")
        for w in walk:
            state[w] = 2
    return SwcTree(source=src, ids=np.asarray(ids, dtype=int), types=np.asarray(types, dtype=int),
                   xyz=np.asarray(xyz, dtype=float).reshape(-1, 3), radius=np.asarray(rad, dtype=float),
                   parent=parent, line=np.asarray(lines, dtype=int))
