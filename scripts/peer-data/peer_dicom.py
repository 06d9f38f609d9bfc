"""DICOM files against pydicom (with pylibjpeg's JPEG, JPEG-LS, JPEG 2000 and RLE
decoders): its pixel array with the modality LUT, PixelSpacing, ImagePositionPatient and an
RT Dose's Grid Frame Offset Vector. Lossy transfer syntaxes may differ by one stored grey
level (times the rescale slope): two JPEG decoders round their inverse transforms apart."""

import numpy as np
import pydicom
from pydicom.pixels import apply_modality_lut

from peer_common import NotCompared, Reference, Refuses, to_space, value_difference

# Lossy transfer syntaxes: JPEG baseline and extended, JPEG-LS near-lossless, JPEG 2000
# (part 1 and HTJ2K) that may be lossy.
LOSSY = {
    "1.2.840.10008.1.2.4.50": "JPEG baseline",
    "1.2.840.10008.1.2.4.51": "JPEG extended",
    "1.2.840.10008.1.2.4.81": "JPEG-LS near-lossless",
    "1.2.840.10008.1.2.4.91": "JPEG 2000",
    "1.2.840.10008.1.2.4.203": "HTJ2K",
}


def is_dicom(path):
    """A `.dcm` name, or the DICOM preamble's magic (pydicom's DICOMDIR test files)."""
    if path.suffix.lower() == ".dcm":
        return True
    if path.suffix:
        return False
    with open(path, "rb") as f:
        return f.read(132)[128:132] == b"DICM"


def reference(path):
    ds = pydicom.dcmread(str(path), force=True)
    if "PixelData" not in ds:
        raise NotCompared("no pixel data (not an image)")
    if int(ds.get("SamplesPerPixel", 1)) != 1:
        raise NotCompared("colour (voxcast reads grey images)")
    if ds.get("PhotometricInterpretation") == "PALETTE COLOR":
        raise Refuses("PALETTE COLOR: palette indices, not grey values")
    try:
        arr = ds.pixel_array
    except Exception as e:  # no decoder here for this transfer syntax
        raise NotCompared(f"pydicom cannot decode it here ({type(e).__name__}: {e})"[:160])
    modality = "RescaleSlope" in ds or "ModalityLUTSequence" in ds
    slope = float(ds.get("RescaleSlope", 1) or 1)
    if modality:
        arr = apply_modality_lut(arr, ds)
    else:
        # An enhanced multi-frame image's rescale lives in its functional groups (shared, or
        # the first frame's), which apply_modality_lut does not read.
        rescale = functional_rescale(ds)
        if rescale is not None:
            slope, intercept = rescale
            arr = arr * slope + intercept
            modality = True
    if arr.ndim == 2:
        arr = arr[None]
    voxels = np.transpose(arr, (2, 1, 0))
    ps = [float(v) for v in ds.get("PixelSpacing") or functional(ds, "PixelMeasuresSequence", "PixelSpacing") or [1, 1]]
    if not all(v > 0 for v in ps):
        ps = [1.0, 1.0]
    ipp = ds.get("ImagePositionPatient")
    ipp = None if ipp is None else [float(v) for v in ipp]
    gfov = ds.get("GridFrameOffsetVector")
    step = None
    if gfov is not None and arr.shape[0] > 1 and len(gfov) == arr.shape[0]:
        offsets = np.array([float(v) for v in gfov])
        if offsets[0] == 0 and np.all(np.diff(offsets) > 0):
            step = float(np.mean(np.diff(offsets)))  # RT Dose: frames from the position on
        else:
            ipp = None
    elif arr.shape[0] > 1:
        ipp = None  # frames placed by functional groups or a slice step: not compared here

    def check_grid(axes, origin, space):
        if space is not None:
            axes, origin = to_space(axes, origin, space, "left-posterior-superior")
        spacing = np.linalg.norm(axes, axis=1)
        # Axes as long as PixelSpacing says: rounded direction cosines (not quite unit
        # vectors) are made orthonormal, as ITK does.
        if not np.allclose(spacing[:2], [ps[1], ps[0]], rtol=1e-6):
            return f"spacing {spacing[:2]} vs PixelSpacing {ps}"
        if ipp is not None and not np.allclose(origin, ipp, atol=1e-4):
            return f"origin {origin} vs ImagePositionPatient {ipp}"
        if step is not None and not np.isclose(spacing[2], step):
            return f"slice step {spacing[2]} vs Grid Frame Offset Vector {step}"
        return None

    syntax = str(ds.file_meta.get("TransferSyntaxUID", ""))
    lossy = LOSSY.get(syntax, "")
    grey_level = abs(slope) if modality else 1.0
    return Reference(voxels, check_grid, tolerance=grey_level if lossy else 0.0, lossy=lossy)


def functional(ds, sequence, keyword):
    """`keyword` of `sequence` in the shared functional groups (or the first frame's), or
    None."""
    for groups in ("SharedFunctionalGroupsSequence", "PerFrameFunctionalGroupsSequence"):
        items = ds.get(groups)
        if not items:
            continue
        inner = items[0].get(sequence)
        if inner and keyword in inner[0]:
            return inner[0].get(keyword)
    return None


def functional_rescale(ds):
    """(slope, intercept) of the Pixel Value Transformation in the functional groups, or
    None."""
    slope = functional(ds, "PixelValueTransformationSequence", "RescaleSlope")
    if slope is None:
        return None
    intercept = functional(ds, "PixelValueTransformationSequence", "RescaleIntercept")
    return float(slope), float(intercept or 0)


def matches(data, ref):
    """Frames sorted by position may run the other way: the value difference of the better
    of the two orders."""
    diff = value_difference(data, ref.voxels)
    if diff is not None and data.shape == ref.voxels.shape:
        flipped = value_difference(data, ref.voxels[:, :, ::-1])
        if flipped is None or flipped[0] < diff[0]:
            return flipped
    return diff
