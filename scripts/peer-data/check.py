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

Memory: each `voxcast convert` is reaped with os.wait4 and its own peak resident size
(ru_maxrss; spawned from the small peer_spawn.py, so that check.py's size is not counted in)
must be within

    max(64 MiB, 4 x the volume read + 16 MiB, 2 x the file + 16 MiB)

where the volume read is the output NRRD's voxels x bytes per voxel (0 for a refused file,
whose bound is thus the floor unless the file itself is larger) and the file is its size on
disk (a detached NRRD header's data files included). 4 x: convert may hold the decoded
volume in the file's type, its converted copy (such as rescaled floats) and the encoded
output at once; 2 x the file: a reader may hold the whole file and a decompressed or
reassembled copy of it. A file over its bound fails like a mismatch ("MEMORY"): a 674-byte
file may take 64 MiB, not the 3.6 GB that issue 17 found. The largest peak and the largest
peak/bound of each project are printed.

Usage: check.py DIR_OF_EXTRACTED_WHEELS VOXCAST_BINARY [PEER_CASES_DIR]
"""

import json
import pathlib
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
from spawner import Spawner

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
OUTCOMES = [
    "files", "exact", "lossy", "refused", "not compared", "known", "wrong", "over memory"
]


# Files whose difference from the reference is known and filed (issue 17), with the cause:
# listed as "known" and not failing, until they read right (then "fixed" fails, so that the
# entry is removed).
KNOWN_WRONG = {}


MIB = 1024 * 1024
# The memory bound (see the module docstring): a floor, a multiple of the volume read, and of
# the file's own size.
FLOOR = 64 * MIB
VOLUME_TIMES, FILE_TIMES, SLACK = 4, 2, 16 * MIB


def bound(declared, file_size):
    """The most resident memory voxcast may take on a file of `file_size` bytes from which it
    read a volume of `declared` bytes (0: refused)."""
    b = max(FLOOR, FILE_TIMES * file_size + SLACK)
    if declared:
        b = max(b, VOLUME_TIMES * declared + SLACK)
    return b


def file_size(path):
    """The bytes of `path`, and of a detached NRRD header's data files beside it."""
    size = path.stat().st_size
    if path.suffix.lower() == ".nhdr":
        try:
            for name in nrrd.read_header(str(path)).get("data file", "").split():
                data = path.parent / name
                if data.is_file():
                    size += data.stat().st_size
        except Exception:  # an unreadable header: its own size only
            pass
    return size


def ours(spawner, binary, path, work):
    """(voxcast's voxels [x, y, z], axes, origin and space, or None), the problem or None, and
    (peak resident KiB, the bytes of the volume read: 0 when refused)."""
    out = work / "out.nrrd"
    if out.exists():
        out.unlink()
    code, _, stderr, peak = spawner.run([binary, "convert", str(path), str(out)], work)
    lines = [l for l in stderr.splitlines() if not l.startswith("warning:")]
    if "panicked" in stderr or code not in (0, 2):
        return None, ("crash", f"exit {code}: {' | '.join(lines[-3:])[:300]}"), (peak, 0)
    if code != 0:
        if len(lines) != 1:
            return None, ("crash", f"exit 2 with {len(lines)} lines: {lines[:3]}"), (peak, 0)
        line = lines[0].removeprefix("voxcast: error: ").removeprefix(f"{path}: ")
        return None, ("refused", line[:200]), (peak, 0)
    data, header = nrrd.read(str(out))
    axes = np.array(header["space directions"], dtype=float)  # one row per voxel axis
    origin = np.array(header["space origin"], dtype=float)
    return (data, axes, origin, header.get("space")), None, (peak, data.nbytes)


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


def check_one(spawner, binary, path, module, expect, work):
    """(outcome, message, (peak resident KiB, bytes of the volume read)) for one file;
    `expect` is "refuses", "reads" or None."""
    got, err, memory = ours(spawner, binary, path, work)
    return (*judge(path, module, expect, got, err), memory)


def judge(path, module, expect, got, err):
    """(outcome, message) for voxcast's reading `got` (or its problem `err`) of one file."""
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
    memory = {}  # project -> [largest peak, its bound, its file, largest peak/bound, its file]
    over = []
    spawner = Spawner("peer data", 300)  # started before the references load anything big
    with tempfile.TemporaryDirectory() as tmp:
        floor_kib = spawner.run(["true"], pathlib.Path(tmp))[3]  # what nothing measures
    with tempfile.TemporaryDirectory() as tmp:
        work = pathlib.Path(tmp)
        for project, path, module in files_of(root, peer_cases):
            name = path.name if project == "pynrrd" else str(path.relative_to(root))
            expect = expected.get(path.name) if project == "pynrrd" else None
            outcome, message, (peak_kib, declared) = check_one(
                spawner, binary, path, module, expect, work
            )
            peak, limit = peak_kib * 1024, bound(declared, file_size(path))
            m = memory.setdefault(project, [0, 0, "", 0.0, ""])  # peak, bound, file; ratio, file
            if peak > m[0]:
                m[:3] = peak, limit, name
            if peak / limit > m[3]:
                m[3:] = peak / limit, name
            if peak > limit:
                over.append(f"MEMORY {project}: {name}: peak {peak / MIB:.1f} MiB over the bound "
                            f"{limit / MIB:.1f} MiB ({outcome}"
                            f"{f', {declared / MIB:.2f} MiB read' if declared else ''})")
            if name in KNOWN_WRONG:
                if outcome == "wrong" and not message.startswith("CRASH"):
                    outcome, message = "known", f"{KNOWN_WRONG[name]}: {message}"
                else:
                    outcome, message = "wrong", f"{outcome} now: remove it from KNOWN_WRONG"
            c = counts.setdefault(project, {o: 0 for o in OUTCOMES})
            c["files"] += 1
            c[outcome] += 1
            c["over memory"] += peak > limit
            if message:
                listed[outcome].append(f"{project}: {name}: {message}")
    spawner.close()
    labels = [("refused", "refused"), ("not compared", "not compared"), ("lossy", "lossy"),
              ("known", "known wrong"), ("wrong", "WRONG")]
    for outcome, label in labels:
        for line in listed[outcome]:
            print(f"{label}: {line}")
    for line in over:
        print(line)
    total = {o: sum(c[o] for c in counts.values()) for o in OUTCOMES}
    for project, c in counts.items():
        print(f"{project:>13}: " + ", ".join(f"{c[o]} {o}" for o in OUTCOMES))
    print(f"{'total':>13}: " + ", ".join(f"{total[o]} {o}" for o in OUTCOMES))
    print(f"memory: peak resident per file within max({FLOOR // MIB} MiB, {VOLUME_TIMES} x the "
          f"volume read + {SLACK // MIB} MiB, {FILE_TIMES} x the file + {SLACK // MIB} MiB)")
    print(f"{'':>13}  (peaks under {floor_kib / 1024:.0f} MiB read as that: the size of the "
          f"process that spawns them)")
    for project, (peak, limit, name, ratio, ratio_name) in memory.items():
        which = "the same" if ratio_name == name else ratio_name
        print(f"{project:>13}: largest peak {peak / MIB:.1f} MiB ({name}, bound "
              f"{limit / MIB:.0f} MiB), largest peak/bound {ratio:.2f} ({which})")
    if memory:
        peak, _, name, _, _ = max(memory.values(), key=lambda m: m[0])
        _, _, _, ratio, ratio_name = max(memory.values(), key=lambda m: m[3])
        print(f"{'total':>13}: {total['files']} files, largest peak {peak / MIB:.1f} MiB "
              f"({name}), largest peak/bound {ratio:.2f} ({ratio_name}), "
              f"{total['over memory']} over the bound")
        total["largest peak MiB"] = round(peak / MIB, 1)
        total["largest peak/bound"] = round(ratio, 3)
    print(json.dumps(total))
    return 1 if total["wrong"] or total["over memory"] else 0


if __name__ == "__main__":
    sys.exit(main())
