"""Volumes: a numpy array read in place (or converted by a stated rule), or a file read as
``voxcast render`` reads it, with its grid."""

from __future__ import annotations

import json
import os
from typing import Any, Optional, Sequence, Tuple, Union

import numpy as np

from . import _voxcast

#: The dtypes read in place, without a copy.
NATIVE_DTYPES = ("uint8", "uint16", "int16", "float32")
#: The dtypes converted by the readers' scalar rule (a copy in the smallest native type that
#: holds every value exactly; float64 becomes float32).
CONVERTED_DTYPES = ("int8", "int32", "uint32", "int64", "uint64", "float64")

Triple = Union[float, Sequence[float]]

_AXES = ("zyx", "xyz")


def _triple(value: Optional[Triple], default: float, name: str) -> Tuple[float, float, float]:
    if value is None:
        return (default,) * 3
    if np.isscalar(value):
        return (float(value),) * 3
    values = tuple(float(v) for v in value)
    if len(values) != 3:
        raise ValueError(f"{name} must be one number or three (one per array axis), not {len(values)}")
    return values


def _matrix(value: Any) -> Tuple[Tuple[float, ...], ...]:
    if value is None:
        return ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    m = np.asarray(value, dtype=float)
    if m.shape != (3, 3):
        raise ValueError(f"direction must be a 3x3 matrix, not shape {m.shape}")
    return tuple(tuple(float(v) for v in row) for row in m)


def _check_copy(array: np.ndarray, copy: Optional[bool], why: str) -> None:
    """Refuses a copy that ``copy=False`` rules out, or one too large to make."""
    if copy is False:
        raise ValueError(f"the array would have to be copied ({why}), and copy=False was given")
    if array.size > _voxcast.MAX_COPY_VOXELS or array.nbytes > _voxcast.MAX_COPY_BYTES:
        raise ValueError(
            f"the array would have to be copied ({why}), and at {array.size} voxels "
            f"({array.nbytes} bytes) it is over the limit of {_voxcast.MAX_COPY_VOXELS} voxels "
            f"or {_voxcast.MAX_COPY_BYTES} bytes a copy may take: pass a C-contiguous array "
            f"of {', '.join(NATIVE_DTYPES)}"
        )


class Volume:
    """A volume: a 3D grid of voxels with spacing, origin and direction.

    ``Volume(array)`` reads a numpy array **in place** when it is C-contiguous, aligned, in
    native byte order and of dtype uint8, uint16, int16 or float32: numpy's (z, y, x) order
    is voxcast's x-fastest storage, so nothing is copied. ``axes="xyz"`` takes an array laid
    out the VTK/PyVista/nibabel way (x first); its transpose is the (z, y, x) view, so a
    Fortran-ordered xyz array is read in place too.

    Other arrays are copied, once: a strided or Fortran-ordered array is made contiguous,
    non-native byte order swapped, bool read as uint8 (0/1, no copy), float16 made float32,
    and int8, int32, uint32, int64, uint64 and float64 converted by the readers' rule (the
    smallest native type that holds every value exactly: an int32 CT becomes int16; float64
    becomes float32). ``copy=False`` refuses every copy with a ``ValueError``. A copy larger
    than 2³¹ voxels or 8 GiB is refused. Complex, object, string and date dtypes are refused.

    ``spacing``, ``origin`` are per-axis, in the array's axis order (as napari takes them:
    ``spacing=(dz, dy, dx)`` for a (z, y, x) array); ``direction`` is a 3x3 matrix in the
    same order, column j the world direction of array axis j. ``space`` ("RAS", "LPS",
    "LAS") names the patient space the geometry is in, where known.

    The volume keeps the array (not a copy) for as long as it lives. Its value range and its
    empty-space skipping structures are computed from the voxels once: **change the array
    after making a Volume and the volume is stale** — make a new ``Volume`` (free: no copy).
    Writing to the array while a render of it runs gives an undefined mix of old and new
    voxels in that frame (never a crash).
    """

    def __init__(
        self,
        array: Any,
        spacing: Optional[Triple] = None,
        origin: Optional[Triple] = None,
        direction: Any = None,
        axes: str = "zyx",
        *,
        space: Optional[str] = None,
        copy: Optional[bool] = None,
    ) -> None:
        if axes not in _AXES:
            raise ValueError(f"axes '{axes}' must be 'zyx' or 'xyz'")
        a = np.asarray(array)
        if a.ndim != 3:
            raise ValueError(f"a volume is a 3D array; this one has {a.ndim} dimensions (shape {a.shape})")
        if a.size == 0:
            raise ValueError(f"the array is empty (shape {a.shape})")
        # Geometry in the array's axis order, then in voxcast's x, y, z.
        spacing_a = _triple(spacing, 1.0, "spacing")
        origin_a = _triple(origin, 0.0, "origin")
        direction_a = _matrix(direction)
        perm = (2, 1, 0) if axes == "zyx" else (0, 1, 2)
        spacing_x = [spacing_a[p] for p in perm]
        origin_x = [origin_a[p] for p in perm]
        direction_x = [[direction_a[perm[r]][perm[c]] for c in range(3)] for r in range(3)]
        zyx = a if axes == "zyx" else a.T
        zyx, copied = self._storable(zyx, copy)
        kind = zyx.dtype.name
        if kind in NATIVE_DTYPES:
            native = _voxcast.NativeVolume.from_array(zyx, spacing_x, origin_x, direction_x, space)
        else:
            raw = zyx.reshape(-1).view(np.uint8)
            dims = [zyx.shape[2], zyx.shape[1], zyx.shape[0]]
            native = _voxcast.NativeVolume.from_scalars(
                raw, kind, dims, spacing_x, origin_x, direction_x, space
            )
            copied = True
        self._init(native, axes, copied)

    @staticmethod
    def _storable(a: np.ndarray, copy: Optional[bool]) -> Tuple[np.ndarray, bool]:
        """``a`` (z, y, x) as an array the native side reads: C-contiguous, aligned, native byte
        order, of a native or converted dtype; and whether that took a copy."""
        kind = a.dtype.kind
        if kind == "b":
            a = a.view(np.uint8)
        elif kind not in "uif":
            raise ValueError(
                f"dtype {a.dtype} is not a volume's: use {', '.join(NATIVE_DTYPES)} "
                f"(or {', '.join(CONVERTED_DTYPES)}, converted)"
            )
        copied = False
        if a.dtype.name == "float16":
            _check_copy(a, copy, "float16 is made float32")
            a, copied = a.astype(np.float32), True
        if a.dtype.name not in NATIVE_DTYPES + CONVERTED_DTYPES:
            raise ValueError(f"dtype {a.dtype} is not a volume's: use {', '.join(NATIVE_DTYPES)}")
        if not a.dtype.isnative:
            _check_copy(a, copy, "its byte order is not the machine's")
            a, copied = a.astype(a.dtype.newbyteorder("=")), True
        if not (a.flags.c_contiguous and a.flags.aligned):
            _check_copy(a, copy, "it is not C-contiguous in (z, y, x) order" if a.flags.aligned else "it is not aligned")
            a, copied = np.ascontiguousarray(a), True
            if not a.flags.aligned:
                a = a.copy()
        if a.dtype.name in CONVERTED_DTYPES:
            _check_copy(a, copy, f"{a.dtype} is converted to a native type")
        return a, copied

    def _init(self, native: Any, axes: str, copied: bool) -> None:
        self._native = native
        self._axes = axes
        self._copied = copied

    @classmethod
    def _from_native(cls, native: Any, axes: str = "zyx") -> "Volume":
        v = cls.__new__(cls)
        v._init(native, axes, False)
        return v

    # -- the grid, in the array's axis order -------------------------------------------
    def _order(self, xyz: Sequence[Any]) -> Tuple[Any, ...]:
        return tuple(reversed(xyz)) if self._axes == "zyx" else tuple(xyz)

    @property
    def axes(self) -> str:
        """The order of the array's axes: ``"zyx"`` (numpy's default) or ``"xyz"``."""
        return self._axes

    @property
    def array(self) -> np.ndarray:
        """The voxels as a numpy array in :attr:`axes` order, without a copy: the array the
        volume reads, or a read-only view of the voxels a file gave."""
        a = self._native.array()
        return a if self._axes == "zyx" else a.T

    @property
    def shape(self) -> Tuple[int, int, int]:
        """Voxels per axis, in :attr:`axes` order."""
        return self._order(self._native.dims)

    @property
    def dtype(self) -> np.dtype:
        """The voxels' dtype (uint8, uint16, int16 or float32)."""
        return np.dtype({"u8": "uint8", "u16": "uint16", "i16": "int16", "f32": "float32"}[self._native.voxel_type])

    @property
    def spacing(self) -> Tuple[float, float, float]:
        """Voxel spacing per axis (world units), in :attr:`axes` order."""
        return self._order(self._native.spacing)

    @property
    def origin(self) -> Tuple[float, float, float]:
        """World position of the first voxel, components in :attr:`axes` order."""
        return self._order(self._native.origin)

    @property
    def direction(self) -> np.ndarray:
        """3x3 direction cosines in :attr:`axes` order: column j is array axis j's direction."""
        d = np.asarray(self._native.direction)
        return d[::-1, ::-1].copy() if self._axes == "zyx" else d

    @property
    def orientation(self) -> Optional[str]:
        """The anatomical orientation code of voxcast's x, y, z axes (e.g. ``"LPS"``) where
        the patient space is known, else ``None``."""
        return self._native.orientation

    @property
    def space(self) -> Optional[str]:
        """The patient space of the world coordinates (RAS, LAS, LPS), where known."""
        return self._native.space

    @property
    def format(self) -> Optional[str]:
        """The file format it was read from, if any."""
        return self._native.format

    @property
    def warnings(self) -> list:
        """What the reader warned about."""
        return list(self._native.warnings)

    @property
    def value_range(self) -> Tuple[float, float]:
        """(min, max) of the values, NaN ignored."""
        lo, hi, _ = self._native.value_range
        return (lo, hi)

    @property
    def copied(self) -> bool:
        """True when making the volume copied (or converted) the array's voxels."""
        return self._copied

    def histogram(self, bins: int = 256) -> np.ndarray:
        """Counts of the values in ``bins`` equal bins over :attr:`value_range`."""
        return np.asarray(self._native.histogram(int(bins)), dtype=np.int64)

    def info(self) -> dict:
        """What ``voxcast info`` says about the volume, as a dict (voxcast's x, y, z order)."""
        lo, hi, mean = self._native.value_range
        return {
            "dims": list(self._native.dims),
            "type": self._native.voxel_type,
            "spacing": list(self._native.spacing),
            "origin": list(self._native.origin),
            "direction": [list(r) for r in self._native.direction],
            "range": {"min": lo, "max": hi, "mean": mean},
            "format": self._native.format,
            "space": self._native.space,
            "orientation": self._native.orientation,
            "shares_array": self._native.shares_array,
            "warnings": list(self._native.warnings),
        }

    def __repr__(self) -> str:
        where = f", format={self.format!r}" if self.format else ""
        return (
            f"voxcast.Volume(shape={self.shape}, dtype={self.dtype.name}, axes={self._axes!r}, "
            f"spacing={self.spacing}{where})"
        )

    # -- other projects' images --------------------------------------------------------
    @classmethod
    def from_nibabel(cls, image: Any, frame: int = 0) -> "Volume":
        """A volume from a nibabel image (NIfTI, …), its affine kept: world coordinates in
        RAS+ (NIfTI's, as ``voxcast.open`` reads a .nii). The data array is read in place
        where nibabel gives it unscaled; scaled data (``scl_slope``) comes as nibabel
        scales it. A 4D image gives ``frame``."""
        data = np.asanyarray(image.dataobj)
        if data.ndim == 4:
            if not 0 <= frame < data.shape[3]:
                raise ValueError(f"frame {frame} is not one of the image's {data.shape[3]}")
            data = data[..., frame]
        elif data.ndim != 3:
            raise ValueError(f"a volume is a 3D image; this one has shape {data.shape}")
        affine = np.asarray(image.affine, dtype=float)
        axes = affine[:3, :3]
        spacing = np.linalg.norm(axes, axis=0)
        if not np.all(spacing > 0):
            raise ValueError("the image's affine has an axis of no length")
        return cls(
            np.asarray(data),
            spacing=tuple(spacing),
            origin=tuple(affine[:3, 3]),
            direction=axes / spacing,
            axes="xyz",
            space="RAS",
        )

    @classmethod
    def from_simpleitk(cls, image: Any) -> "Volume":
        """A volume from a SimpleITK image, its spacing, origin and direction kept (world in
        LPS, ITK's). The voxels are copied out of the image (``GetArrayFromImage``)."""
        import SimpleITK as sitk  # noqa: F401  (the image is one of its objects)

        if image.GetDimension() != 3 or image.GetNumberOfComponentsPerPixel() != 1:
            raise ValueError("a volume is a 3D image of one component")
        array = sitk.GetArrayFromImage(image)  # (z, y, x)
        d = np.asarray(image.GetDirection(), dtype=float).reshape(3, 3)
        return cls(
            array,
            spacing=tuple(reversed(image.GetSpacing())),
            origin=tuple(reversed(image.GetOrigin())),
            direction=d[::-1, ::-1],
            axes="zyx",
            space="LPS",
        )


_READER_OPTIONS = {
    "dims": "dims",
    "type": "type",
    "spacing": "spacing",
    "endian": "endian",
    "header_bytes": "header-bytes",
    "frame": "frame",
    "channel": "channel",
    "level": "level",
    "series": "series",
}


def open(  # noqa: A001  (voxcast.open, as the package's reader)
    path: Union[str, os.PathLike],
    *,
    axes: str = "zyx",
    dims: Optional[Sequence[int]] = None,
    type: Optional[str] = None,  # noqa: A002  (the CLI's --type)
    spacing: Optional[Sequence[float]] = None,
    endian: Optional[str] = None,
    header_bytes: Optional[int] = None,
    frame: Optional[int] = None,
    channel: Optional[int] = None,
    level: Optional[int] = None,
    series: Optional[str] = None,
) -> Volume:
    """Reads a volume file as ``voxcast render`` reads it: NRRD, MetaImage, NIfTI, VTK,
    DICOM (a file or a folder of a series), TIFF stacks, OME-Zarr, raw; or
    ``"phantom:NAME[:N[:TYPE]]"``. The reader options are the CLI's flags, in voxcast's
    x, y, z order (raw ``dims=(nx, ny, nz)``, ``type="u16"``, ``spacing``, ``endian``,
    ``header_bytes``; ``frame`` of a 4D file, ``channel`` and ``level`` of an OME-Zarr,
    ``series`` of a DICOM folder). ``OSError`` for a file that cannot be read or decoded."""
    if level == "auto":
        raise ValueError("level='auto' picks a level for a view, which open() does not know: give a level number (0 the finest)")
    options: dict = {"input": os.fspath(path)}
    given = dict(dims=dims, type=type, spacing=spacing, endian=endian, header_bytes=header_bytes,
                 frame=frame, channel=channel, level=level, series=series)
    for key, value in given.items():
        if value is not None:
            options[_READER_OPTIONS[key]] = list(value) if isinstance(value, (tuple, list)) else value
    native = _voxcast.NativeVolume.open(json.dumps(options))
    if axes not in _AXES:
        raise ValueError(f"axes '{axes}' must be 'zyx' or 'xyz'")
    return Volume._from_native(native, axes)


def as_volume(data: Any) -> Volume:
    """``data`` as a Volume: a Volume as it is, an array read in place (axes z, y, x)."""
    if isinstance(data, Volume):
        return data
    if isinstance(data, (str, os.PathLike)):
        return open(data)
    return Volume(data)

