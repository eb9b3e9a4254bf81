"""What went into a result: input files with their SHA-256, package versions, the git revision, the date."""

from __future__ import annotations

import datetime as _dt
import hashlib
import importlib.metadata
import platform
import subprocess
from pathlib import Path

PACKAGES = ("cow_pipeline", "numpy", "scipy", "numba", "pandas", "matplotlib", "networkx", "jinja2", "vtk", "vmtk",
            "SimpleITK", "pyvista", "snakemake")


def sha256_file(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def file_table(paths) -> list[dict]:
    """[{path, bytes, sha256}] for existing files, sorted by path."""
    return [{"path": str(p), "bytes": Path(p).stat().st_size, "sha256": sha256_file(p)}
            for p in sorted(Path(p) for p in paths) if Path(p).is_file()]


def package_versions() -> dict:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def git_revision() -> str:
    """The cow_pipeline source's git revision (with '-dirty' for uncommitted changes), or why there is none."""
    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=10)
        if rev.returncode != 0:
            return "unknown (not a git checkout)"
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
        return rev.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown (git not available)"


def now_utc() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")
