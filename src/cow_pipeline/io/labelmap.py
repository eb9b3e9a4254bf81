"""Label maps in (NIfTI, NRRD, MHA, through SimpleITK), with the TopCoW label ids.

Coordinates are ITK physical coordinates: millimetres, LPS. A label map is held as a numpy array in
(z, y, x) order with the affine that maps a voxel index (i, j, k) = (x, y, z) to LPS mm:
``xyz = origin + direction @ (spacing * ijk)``.

A label map whose ids are all TopCoW ids (anatomy.TOPCOW_LABELS) is read as a TopCoW label map.
"""

from __future__ import annotations

import gzip
import warnings
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..anatomy import TOPCOW_LABELS
from ..errors import InputError
from .atomic import atomic_path

LABELMAP_SUFFIXES = (".nii", ".nii.gz", ".nrrd", ".nhdr", ".mha", ".mhd")


def is_labelmap_path(path) -> bool:
    name = str(path).lower()
    return name.endswith(LABELMAP_SUFFIXES)


@dataclass
class LabelMap:
    """Integer labels (z, y, x) with the voxel-to-LPS-mm affine."""

    labels: np.ndarray
    spacing: np.ndarray  # (3,) mm, x y z
    origin: np.ndarray  # (3,) mm
    direction: np.ndarray  # (3, 3)
    source: str = ""
    topcow: bool = False

    @property
    def affine(self) -> np.ndarray:
        """4x4 matrix from (i, j, k, 1) voxel index (x, y, z order) to LPS mm."""
        a = np.eye(4)
        a[:3, :3] = self.direction @ np.diag(self.spacing)
        a[:3, 3] = self.origin
        return a

    def index_to_mm(self, ijk) -> np.ndarray:
        ijk = np.atleast_2d(np.asarray(ijk, dtype=float))
        return ijk @ (self.direction @ np.diag(self.spacing)).T + self.origin

    def mm_to_index(self, xyz) -> np.ndarray:
        xyz = np.atleast_2d(np.asarray(xyz, dtype=float))
        m = np.linalg.inv(self.direction @ np.diag(self.spacing))
        return (xyz - self.origin) @ m.T

    def label_at(self, xyz, search_voxels: int = 2) -> np.ndarray:
        """Label at each LPS point; where the nearest voxel is background, the most common non-zero
        label within `search_voxels` (a centerline near a thin wall may fall just outside)."""
        ijk = np.rint(self.mm_to_index(xyz)).astype(int)
        nz, ny, nx = self.labels.shape
        out = np.zeros(len(ijk), dtype=int)
        for n, (i, j, k) in enumerate(ijk):
            if 0 <= i < nx and 0 <= j < ny and 0 <= k < nz and self.labels[k, j, i] != 0:
                out[n] = self.labels[k, j, i]
                continue
            s = search_voxels
            sub = self.labels[max(k - s, 0):k + s + 1, max(j - s, 0):j + s + 1, max(i - s, 0):i + s + 1]
            vals = sub[sub != 0]
            if vals.size:
                out[n] = np.bincount(vals).argmax()
        return out


def _check_complete(path: Path) -> None:
    """ITK reads a truncated .gz or .nii without complaint (the missing voxels come back as zeros)."""
    name = path.name.lower()
    if name.endswith(".gz"):
        try:
            with gzip.open(path, "rb") as fh:
                while fh.read(1 << 20):
                    pass
        except (EOFError, OSError, zlib.error) as exc:
            raise InputError(f"the compressed file is truncated or corrupt ({exc}); expected a complete "
                             "NIfTI (.nii.gz) label map", source=str(path)) from None
    elif name.endswith(".nii"):
        import SimpleITK as sitk  # deferred: ~0.5 s to import, only label-map inputs need it

        try:
            r = sitk.ImageFileReader()
            r.SetFileName(str(path))
            r.ReadImageInformation()
        except RuntimeError:
            return  # reported by the reader below
        n = int(np.prod(r.GetSize())) * r.GetNumberOfComponents()
        itemsize = {"8-bit": 1, "16-bit": 2, "32-bit": 4, "64-bit": 8}
        desc = sitk.GetPixelIDValueAsString(r.GetPixelID())
        b = next((v for k, v in itemsize.items() if k in desc), 1)
        if path.stat().st_size < 348 + n * b:
            raise InputError(f"the file is truncated: {path.stat().st_size} bytes for {n} voxels of {b} byte(s)",
                             source=str(path))


def read_labelmap(path) -> LabelMap:
    """Read a label map or binary mask; InputError for an unreadable, empty or non-integer file."""
    import SimpleITK as sitk  # deferred: ~0.5 s to import, only label-map inputs need it

    path = Path(path)
    if not path.exists():
        raise InputError("file not found", source=str(path))
    if path.stat().st_size == 0:
        raise InputError("the file is empty (0 bytes); expected a NIfTI, NRRD or MHA label map", source=str(path))
    _check_complete(path)
    try:
        img = sitk.ReadImage(str(path))
        arr = sitk.GetArrayFromImage(img)
    except Exception as exc:  # SimpleITK raises RuntimeError with an ITK message
        first = str(exc).strip().splitlines()
        detail = next((ln for ln in first if "Description" in ln or "ERROR" in ln.upper()), first[0] if first else "")
        raise InputError(
            f"cannot read the label map (truncated or not an image?): {detail.strip()[:200]}; "
            "accepted: NIfTI (.nii, .nii.gz), NRRD (.nrrd), MetaImage (.mha, .mhd)", source=str(path)) from None
    if img.GetDimension() != 3 or arr.ndim != 3:
        raise InputError(f"expected a 3-D label map, got {img.GetDimension()}-D with "
                         f"{img.GetNumberOfComponentsPerPixel()} component(s)", source=str(path))
    if np.issubdtype(arr.dtype, np.floating):
        if not np.all(np.isfinite(arr)) or not np.allclose(arr, np.rint(arr)):
            raise InputError("label map holds non-integer values; expected integer labels or a 0/1 mask",
                             source=str(path))
    arr = np.rint(arr).astype(np.int32)
    if (arr < 0).any():
        raise InputError("label map holds negative labels", source=str(path))
    if not (arr > 0).any():
        raise InputError("the label map is empty (no non-zero voxel): nothing to build a network from",
                         source=str(path))
    present = set(np.unique(arr[arr > 0]).tolist())
    topcow = len(present) > 1 and present <= set(TOPCOW_LABELS)
    if len(present) > 1 and not topcow:
        unknown = sorted(present - set(TOPCOW_LABELS))
        warnings.warn(f"{path}: labels {unknown} are not TopCoW ids; the label map is used as a binary mask "
                      "and vessels get stable generated names", stacklevel=2)
    direction = np.array(img.GetDirection(), dtype=float).reshape(3, 3)
    return LabelMap(labels=arr, spacing=np.array(img.GetSpacing(), float), origin=np.array(img.GetOrigin(), float),
                    direction=direction, source=str(path), topcow=topcow)


def write_labelmap(lm: LabelMap, path) -> None:
    """Write (used by tests and to bundle synthetic cases); atomic."""
    import SimpleITK as sitk  # deferred: ~0.5 s to import, only label-map inputs need it


    img = sitk.GetImageFromArray(lm.labels.astype(np.uint16))
    img.SetSpacing(tuple(float(s) for s in lm.spacing))
    img.SetOrigin(tuple(float(o) for o in lm.origin))
    img.SetDirection(tuple(float(d) for d in lm.direction.ravel()))
    path = Path(path)
    suffix = "".join(path.suffixes[-2:]) if path.name.endswith(".nii.gz") else path.suffix
    with atomic_path(path, suffix=suffix) as tmp:
        sitk.WriteImage(img, str(tmp), True)
