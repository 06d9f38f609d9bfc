"""Rendered images: numpy (H, W, 4) arrays that show themselves in Jupyter and save as PNG."""

from __future__ import annotations

import os
from typing import Any, Union

import numpy as np

from . import _voxcast


class Image(np.ndarray):
    """A rendered frame: an (H, W, 4) RGBA numpy array (row 0 at the top), uint8 by
    default (``round(clamp(x, 0, 1)·255)``, the CLI's PNG values) or float32 (straight,
    not premultiplied, alpha). ``np.asarray(image)`` is the plain array.

    ``transparent`` is true for a transparent background: the PNG then keeps the alpha
    channel; otherwise it is RGB, as ``voxcast render`` writes it. In Jupyter an Image
    shows itself (``_repr_png_``).
    """

    transparent: bool

    def __new__(cls, array: Any, transparent: bool = False) -> "Image":
        obj = np.asarray(array).view(cls)
        obj.transparent = bool(transparent)
        return obj

    def __array_finalize__(self, obj: Any) -> None:
        self.transparent = getattr(obj, "transparent", False)

    def _pixels(self) -> np.ndarray:
        a = np.ascontiguousarray(self.view(np.ndarray))
        if a.ndim != 3 or a.shape[2] != 4 or a.dtype not in (np.uint8, np.float32):
            raise ValueError(
                f"an image is an (H, W, 4) uint8 or float32 array, not {a.shape} {a.dtype}"
            )
        return a

    def to_png(self, depth: int = 8) -> bytes:
        """The PNG bytes (``depth`` 16 needs a float32 image)."""
        return bytes(_voxcast.encode_image(self._pixels(), self.transparent, depth))

    def save(self, path: Union[str, os.PathLike], depth: int = 8) -> None:
        """Writes the image as a PNG, whole or not at all (the bytes ``voxcast render -o``
        writes for the same frame)."""
        _voxcast.save_image(os.fspath(path), self._pixels(), self.transparent, depth)

    def _repr_png_(self) -> Any:
        try:
            return self.to_png()
        except ValueError:
            return None  # a slice of an image is shown as an array
