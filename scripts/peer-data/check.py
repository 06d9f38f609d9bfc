#!/usr/bin/env python3
"""Other projects' test data, read by voxcast and by those projects' own readers.

Every volume-like test file that ships in the wheels run.sh extracts (pydicom, pydicom-data,
nibabel, nilearn, scikit-image, pyvista), and pynrrd's cases in the shared data folder, is
read by `voxcast convert FILE out.nrrd` and by the project's reader (one module per format:
peer_dicom, peer_nifti, peer_nrrd, peer_tiff, peer_vtk). The voxels, spacing, origin and
axes must agree exactly (floats to 1e-6 relative; lossy JPEG and JPEG 2000 to one grey level,
counted as "lossy" with the differences listed). A file voxcast refuses must be refused in
one line with exit code 2, naming the cause; refusals are listed with their reason. A file
that the reference refuses (or that voxcast does not read, such as colour TIFF) must be
refused. Exit 1 on any mismatch, crash (exit code not 0 or 2, a panic) or multi-line error.

Usage: check.py DIR_OF_EXTRACTED_WHEELS VOXCAST_BINARY [PEER_CASES_DIR]
"""

import json
import pathlib
import subprocess
import sys
import tempfile
import warnings

import nrrd
import numpy as np

import peer_dicom
import peer_nifti
import peer_nrrd
import peer_tiff
import peer_vtk
from peer_common import NotCompared, Refuses, value_difference

# The top folder of each wheel, and the project it belongs to.
PROJECTS = {
    "pydicom": "pydicom",
    "data_store": "pydicom-data",
    "nibabel": "nibabel",
    "nilearn": "nilearn",
    "skimage": "scikit-image",
    "pyvista": "pyvista",
}
# Which files each format module takes, in this order.
FORMATS = [
    (peer_nifti.is_nifti, peer_nifti),
    (peer_nrrd.is_nrrd, peer_nrrd),
    (peer_tiff.is_tiff, peer_tiff),
    (peer_vtk.is_vtk, peer_vtk),
    (peer_dicom.is_dicom, peer_dicom),
]
OUTCOMES = ["files", "exact", "lossy", "refused", "not compared", "known", "wrong"]


# Files whose difference from the reference is known and filed (issue 17), with the cause:
# listed as "known" and not failing, until they read right (then "fixed" fails, so that the
# entry is removed).
KNOWN_WRONG = {}


def ours(binary, path, work):
    """voxcast's voxels [x, y, z], axes, origin and space, or (None, the problem)."""
    out = work / "out.nrrd"
    if out.exists():
        out.unlink()
    r = subprocess.run(
        [binary, "convert", str(path), str(out)], capture_output=True, text=True, timeout=300
    )
    lines = [l for l in r.stderr.splitlines() if not l.startswith("warning:")]
    if "panicked" in r.stderr or r.returncode not in (0, 2):
        return None, ("crash", f"exit {r.returncode}: {' | '.join(lines[-3:])[:300]}")
    if r.returncode != 0:
        if len(lines) != 1:
            return None, ("crash", f"exit 2 with {len(lines)} lines: {lines[:3]}")
        line = lines[0].removeprefix("voxcast: error: ").removeprefix(f"{path}: ")
        return None, ("refused", line[:200])
    data, header = nrrd.read(str(out))
    axes = np.array(header["space directions"], dtype=float)  # one row per voxel axis
    origin = np.array(header["space origin"], dtype=float)
    return (data, axes, origin, header.get("space")), None


def files_of(root, peer_cases):
    """(project, path, format module) for every file to check."""
    found = []
    for top, project in PROJECTS.items():
        for path in sorted((root / top).rglob("*")) if (root / top).is_dir() else []:
            if not path.is_file():
                continue
            for accepts, module in FORMATS:
                if accepts(path):
                    found.append((project, path, module))
                    break
    if peer_cases is not None:
        for path in sorted(peer_cases.iterdir()):
            for accepts, module in FORMATS:
                if accepts(path):
                    found.append(("pynrrd", path, module))
                    break
    return found


def check_one(binary, path, module, expect, work):
    """(outcome, message) for one file; `expect` is "refuses", "reads" or None."""
    got, err = ours(binary, path, work)
    if err is not None:
        kind, message = err
        if kind == "crash":
            return "wrong", f"CRASH {message}"
        if expect == "reads":
            return "wrong", f"the reference reads it, voxcast refuses: {message}"
        return "refused", message
    data, axes, origin, space = got
    try:
        ref = module.reference(path)
    except NotCompared as e:
        return "not compared", str(e)
    except Refuses as e:
        return "wrong", f"read, but it must be refused ({e})"
    except Exception as e:  # the reference itself failed here
        return "not compared", f"reference failed: {type(e).__name__}: {e}"[:200]
    if expect == "refuses":
        return "wrong", "the reference refuses it, voxcast reads it"
    if hasattr(module, "matches"):
        difference = module.matches(data, ref)
    else:
        difference = value_difference(data, ref.voxels)
    if difference is not None:
        worst, share, words = difference
        if not (ref.lossy and worst <= ref.tolerance):
            return "wrong", words
    problem = ref.check_grid(axes, origin, space)
    if problem:
        return "wrong", problem
    if difference is not None:
        return "lossy", f"{ref.lossy}: {words} (allowed {ref.tolerance:g})"
    return "exact", ""


def main():
    warnings.simplefilter("ignore")  # the references' notes on odd files (padding, VRs)
    root = pathlib.Path(sys.argv[1])
    binary = sys.argv[2]
    peer_cases = pathlib.Path(sys.argv[3]) if len(sys.argv) > 3 else None
    if peer_cases is not None and not peer_cases.is_dir():
        print(f"peer data: no {peer_cases}: pynrrd's cases not compared")
        peer_cases = None
    expected = peer_nrrd.expected(peer_cases / "README.md") if peer_cases else {}
    counts = {}
    listed = {o: [] for o in OUTCOMES}
    with tempfile.TemporaryDirectory() as tmp:
        work = pathlib.Path(tmp)
        for project, path, module in files_of(root, peer_cases):
            name = path.name if project == "pynrrd" else str(path.relative_to(root))
            expect = expected.get(path.name) if project == "pynrrd" else None
            outcome, message = check_one(binary, path, module, expect, work)
            if name in KNOWN_WRONG:
                if outcome == "wrong" and not message.startswith("CRASH"):
                    outcome, message = "known", f"{KNOWN_WRONG[name]}: {message}"
                else:
                    outcome, message = "wrong", f"{outcome} now: remove it from KNOWN_WRONG"
            c = counts.setdefault(project, {o: 0 for o in OUTCOMES})
            c["files"] += 1
            c[outcome] += 1
            if message:
                listed[outcome].append(f"{project}: {name}: {message}")
    labels = [("refused", "refused"), ("not compared", "not compared"), ("lossy", "lossy"),
              ("known", "known wrong"), ("wrong", "WRONG")]
    for outcome, label in labels:
        for line in listed[outcome]:
            print(f"{label}: {line}")
    total = {o: sum(c[o] for c in counts.values()) for o in OUTCOMES}
    for project, c in counts.items():
        print(f"{project:>13}: " + ", ".join(f"{c[o]} {o}" for o in OUTCOMES))
    print(f"{'total':>13}: " + ", ".join(f"{total[o]} {o}" for o in OUTCOMES))
    print(json.dumps(total))
    return 1 if total["wrong"] else 0


if __name__ == "__main__":
    sys.exit(main())
