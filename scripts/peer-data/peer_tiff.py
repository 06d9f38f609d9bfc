"""TIFF stacks (scikit-image's) against tifffile: every page one slice, x = columns, y = rows,
spacing 1 and origin 0 (voxcast does not read the resolution tags). voxcast reads grey pages,
and RGB pages whose channels are all equal as grey; other colour must be refused."""

import numpy as np
import tifffile

from peer_common import Refuses, Reference, affine_grid


def is_tiff(path):
    return path.suffix.lower() in (".tif", ".tiff")


def reference(path):
    with tifffile.TiffFile(str(path)) as tif:
        pages = [p.asarray() for p in tif.pages]
        photometric = tif.pages[0].photometric.name
        samples = tif.pages[0].samplesperpixel
    if len({p.shape for p in pages}) != 1:
        raise Refuses("pages of different sizes")
    stack = np.stack(pages)  # [page, row, column(, sample)]
    if samples > 1:
        if stack.ndim == 4 and stack.shape[1] == samples:  # planar: [page, sample, row, column]
            stack = np.moveaxis(stack, 1, -1)
        colour = stack[..., :3] if samples >= 3 else stack[..., :1]
        if not np.all(colour == colour[..., :1]):
            raise Refuses(f"{photometric} with colour, {samples} samples per pixel")
        stack = colour[..., 0]
    elif photometric == "PALETTE":
        raise Refuses("a palette image")
    return Reference(np.transpose(stack, (2, 1, 0)), affine_grid(np.eye(3), np.zeros(3)))
