"""NIfTI-1/2 and ANALYZE files (nibabel's, nilearn's) against nibabel: its scaled data (the
first volume of a 4D file) and its affine."""

import nibabel
import numpy as np

from peer_common import Reference, affine_grid


def is_nifti(path):
    return path.name.endswith((".nii", ".nii.gz")) or (
        path.suffix == ".hdr" and path.with_suffix(".img").exists()
    )


def reference(path):
    img = nibabel.load(str(path))
    data = np.asanyarray(img.dataobj)
    if data.ndim > 3:
        data = data.reshape(data.shape[:3] + (-1,))[..., 0]
    while data.ndim < 3:
        data = data[..., None]
    affine = img.affine
    return Reference(data, affine_grid(affine[:3, :3].T, affine[:3, 3]))
