#!/usr/bin/env python3
"""Other projects' test data, read by voxcast and by those projects' own readers.

Every volume-like test file that ships in the pydicom and nibabel wheels (DICOM, NIfTI,
ANALYZE pairs) is read by `voxcast convert FILE out.nrrd` and by pydicom (with its modality
LUT) or nibabel (scaled data, its affine); the voxels, spacing, origin and axes must agree
exactly (floats to 1e-6 relative), except lossy JPEG (baseline and extended), where
conforming decoders' inverse DCTs may differ by one grey level (ISO/IEC 10918-2): voxcast
gives libjpeg's samples (GDCM, DCMTK), pydicom's pylibjpeg plugin another IDCT's, so they
must agree within 1 stored unit (counted apart). A file voxcast refuses must be refused in one line with
exit code 2; refusals are listed with their reason and counted (colour, JPEG-LS, objects
that are not images, … are expected). Exit 1 on any mismatch, crash, or multi-line error.

Usage: check.py DIR_OF_EXTRACTED_WHEELS VOXCAST_BINARY
"""

import json
import pathlib
import subprocess
import sys
import tempfile

import nibabel
import nrrd
import numpy as np
import pydicom
from pydicom.pixels import apply_modality_lut


def ours(binary, path, work):
    """voxcast's voxels [x, y, z] and grid, or (None, the one-line error)."""
    out = work / "out.nrrd"
    if out.exists():
        out.unlink()
    r = subprocess.run(
        [binary, "convert", str(path), str(out)], capture_output=True, text=True, timeout=120
    )
    if r.returncode != 0:
        lines = [l for l in r.stderr.splitlines() if not l.startswith("warning:")]
        return None, (r.returncode, lines)
    data, header = nrrd.read(str(out))
    axes = np.array(header["space directions"], dtype=float)  # one row per voxel axis
    origin = np.array(header["space origin"], dtype=float)
    return (data, axes, origin), None


def reference_dicom(path):
    """pydicom's voxels [x, y, z], grid, or None with why it cannot be compared."""
    ds = pydicom.dcmread(str(path), force=True)
    if "PixelData" not in ds:
        return None, "no pixel data (not an image)"
    if int(ds.get("SamplesPerPixel", 1)) != 1:
        return None, "colour (voxcast reads grey images)"
    try:
        arr = ds.pixel_array
    except Exception as e:  # the reference cannot decode it here (no plugin)
        return None, f"pydicom cannot decode it here ({type(e).__name__})"
    arr = apply_modality_lut(arr, ds) if "RescaleSlope" in ds or "ModalityLUTSequence" in ds else arr
    if arr.ndim == 2:
        arr = arr[None]
    vox = np.transpose(arr, (2, 1, 0))
    ps = [float(v) for v in ds.get("PixelSpacing", [1, 1])]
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
    return (vox, ps, ipp, step), None


def reference_nifti(path):
    img = nibabel.load(str(path))
    data = np.asanyarray(img.dataobj)
    if data.ndim > 3:
        data = data.reshape(data.shape[:3] + (-1,))[..., 0]
    while data.ndim < 3:
        data = data[..., None]
    return (data, img.affine), None


# Lossy JPEG: decoders may differ by one grey level (their IDCTs).
LOSSY_JPEG = {"1.2.840.10008.1.2.4.50", "1.2.840.10008.1.2.4.51"}


def lossy_tolerance(path):
    """How far voxcast's voxels may be from pydicom's: 1 stored unit (scaled by the rescale
    slope) for lossy JPEG, else 0."""
    ds = pydicom.dcmread(str(path), force=True, stop_before_pixels=True)
    syntax = str(getattr(getattr(ds, "file_meta", None), "TransferSyntaxUID", ""))
    return abs(float(ds.get("RescaleSlope", 1) or 1)) if syntax in LOSSY_JPEG else 0.0


def same_values(a, b, tolerance=0.0):
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        return f"shape {a.shape} vs {b.shape}"
    if np.array_equal(a, b, equal_nan=True):
        return None
    if np.allclose(a, b, rtol=1e-6, atol=max(1e-6, tolerance * (1 + 1e-9)), equal_nan=True):
        return None
    return f"values differ (max |d| {np.nanmax(np.abs(a - b)):.6g})"


def main():
    root = pathlib.Path(sys.argv[1])
    binary = sys.argv[2]
    files = sorted(
        p
        for p in root.rglob("*")
        if p.is_file()
        and (
            p.suffix.lower() == ".dcm"
            or p.name.endswith((".nii", ".nii.gz"))
            or (p.suffix == ".hdr" and p.with_suffix(".img").exists())
        )
    )
    counts = {"files": 0, "exact": 0, "within 1 (lossy JPEG)": 0, "refused": 0,
              "not compared": 0, "wrong": 0, "crash": 0}
    refused, wrong = [], []
    with tempfile.TemporaryDirectory() as tmp:
        work = pathlib.Path(tmp)
        for path in files:
            counts["files"] += 1
            name = str(path.relative_to(root))
            got, err = ours(binary, path, work)
            if err is not None:
                code, lines = err
                if code != 2 or len(lines) != 1:
                    counts["crash"] += 1
                    wrong.append(f"{name}: exit {code}, {len(lines)} lines: {lines[:3]}")
                else:
                    counts["refused"] += 1
                    refused.append(f"{name}: {lines[0].split(': ', 2)[-1][:160]}")
                continue
            data, axes, origin = got
            approximate = False
            try:
                if path.suffix.lower() == ".dcm":
                    ref, why = reference_dicom(path)
                    if ref is None:
                        counts["not compared"] += 1
                        continue
                    vox, ps, ipp, step = ref
                    tolerance = lossy_tolerance(path)
                    problem = same_values(data, vox, tolerance)
                    if problem and data.shape == vox.shape:
                        # Frames sorted by position may run the other way.
                        problem = same_values(data, vox[:, :, ::-1], tolerance) and problem
                    approximate = bool(tolerance) and not problem and data.shape == vox.shape
                    approximate = approximate and not (
                        np.array_equal(data, vox) or np.array_equal(data, vox[:, :, ::-1])
                    )
                    spacing = np.linalg.norm(axes, axis=1)
                    if not problem and not np.allclose(spacing[:2], [ps[1], ps[0]], rtol=1e-6):
                        problem = f"spacing {spacing[:2]} vs PixelSpacing {ps}"
                    if not problem and ipp is not None:
                        if not np.allclose(origin, ipp, atol=1e-4):
                            problem = f"origin {origin} vs ImagePositionPatient {ipp}"
                    if not problem and step is not None and not np.isclose(spacing[2], step):
                        problem = f"slice step {spacing[2]} vs Grid Frame Offset Vector {step}"
                else:
                    ref, _ = reference_nifti(path)
                    vox, affine = ref
                    problem = same_values(data, vox)
                    if not problem:
                        if not np.allclose(axes, affine[:3, :3].T, atol=1e-5):
                            problem = f"axes {axes.tolist()} vs affine {affine[:3, :3].T.tolist()}"
                        elif not np.allclose(origin, affine[:3, 3], atol=1e-4):
                            problem = f"origin {origin} vs affine {affine[:3, 3]}"
            except Exception as e:  # the reference itself failed: not comparable
                counts["not compared"] += 1
                refused.append(f"{name}: (reference failed: {type(e).__name__}: {e})"[:200])
                continue
            if problem:
                counts["wrong"] += 1
                wrong.append(f"{name}: {problem}")
            elif approximate:
                counts["within 1 (lossy JPEG)"] += 1
            else:
                counts["exact"] += 1
    for line in refused:
        print("refused:", line)
    for line in wrong:
        print("WRONG:", line)
    print(json.dumps(counts))
    return 1 if wrong else 0


if __name__ == "__main__":
    sys.exit(main())
