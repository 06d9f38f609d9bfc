"""What every reference module shares: how a reference answers, and how values and grids
are compared.

A reference module has `reference(path)` returning a `Reference`, or raising `NotCompared`
(the reference cannot be compared here, with why) or `Refuses` (the project's own reader
refuses the file, with why: voxcast must refuse it too).
"""

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np


class NotCompared(Exception):
    """The reference cannot be compared here (not an image, colour, no decoder)."""


class Refuses(Exception):
    """The project's own reader refuses the file (voxcast must refuse it too)."""


@dataclass
class Reference:
    """A reference reading: voxels [x, y, z], a grid check, and the tolerance allowed."""

    voxels: np.ndarray
    # (axes: one row per voxel axis, origin, voxcast's NRRD space or None) -> None, or what
    # differs.
    check_grid: Callable[[np.ndarray, np.ndarray, Optional[str]], Optional[str]]
    # Largest |difference| allowed (0: exact; lossy compression: a grey level).
    tolerance: float = 0.0
    # Why a tolerance is allowed (printed with the differences).
    lossy: str = ""


def value_difference(a, b):
    """None when `a` equals `b` (floats to 1e-6 relative), else (largest |d|, fraction of
    voxels that differ, problem in words)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        return float("inf"), 1.0, f"shape {a.shape} vs {b.shape}"
    if np.array_equal(a, b, equal_nan=True):
        return None
    if np.allclose(a, b, rtol=1e-6, atol=1e-6, equal_nan=True):
        return None
    d = np.abs(a - b)
    d[np.isnan(a) & np.isnan(b)] = 0
    d = np.nan_to_num(d, nan=np.inf)
    worst = float(np.max(d))
    share = float(np.count_nonzero(d > 1e-6 * np.maximum(1, np.abs(b)))) / d.size
    return worst, share, f"values differ (max |d| {worst:.6g}, {100 * share:.3g}% of voxels)"


def affine_grid(ref_axes, ref_origin, ref_space=None, axes_tol=1e-5, origin_tol=1e-4):
    """A grid check against axes (rows per voxel axis) and an origin, in `ref_space` (an
    NRRD space name; None: whatever space voxcast writes)."""
    ref_axes = np.asarray(ref_axes, dtype=float)
    ref_origin = np.asarray(ref_origin, dtype=float)

    def check(axes, origin, space):
        if ref_space is not None and space is not None:
            axes, origin = to_space(axes, origin, space, ref_space)
        if not np.allclose(axes, ref_axes, atol=axes_tol):
            return f"axes {np.round(axes, 6).tolist()} vs {np.round(ref_axes, 6).tolist()}"
        if not np.allclose(origin, ref_origin, atol=origin_tol):
            return f"origin {np.round(origin, 6).tolist()} vs {np.round(ref_origin, 6).tolist()}"
        return None

    return check


def to_space(axes, origin, space_from, space_to):
    """Axes and origin given in `space_from` (an NRRD space name) in `space_to` (LPS and RAS
    differ by the sign of x and y)."""
    lps = ("left-posterior-superior", "LPS")
    ras = ("right-anterior-superior", "RAS")
    flip = (space_from in lps and space_to in ras) or (space_from in ras and space_to in lps)
    if not flip:
        return axes, origin
    s = np.array([-1.0, -1.0, 1.0])
    return np.asarray(axes) * s, np.asarray(origin) * s
