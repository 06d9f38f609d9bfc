"""NRRD files (pynrrd's test cases, kept in the shared data folder's peer-cases/) against
pynrrd: its data, `space directions` and `space origin`. What pynrrd does with each case is
the README's table there: a case that pynrrd refuses must be refused by voxcast too. (pynrrd
also refuses a raw data file longer than its voxels, which voxcast reads from the byte skip
as teem does; no case here is one.)"""

import re

import nrrd
import numpy as np

from peer_common import Refuses, Reference, affine_grid


def is_nrrd(path):
    return path.suffix.lower() in (".nrrd", ".nhdr")


def expected(readme):
    """{file name: "refuses" | "reads"} from the README's table (its second column says
    what pynrrd does; a dash: not an NRRD case)."""
    table = {}
    for line in readme.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 2 or not re.search(r"\.\w+$", cells[0]):
            continue
        if cells[1].startswith("refuses"):
            table[cells[0]] = "refuses"
        elif cells[1].startswith("reads"):
            table[cells[0]] = "reads"
    return table


def reference(path):
    try:
        data, header = nrrd.read(str(path))
    except Exception as e:  # pynrrd refuses it
        raise Refuses(f"pynrrd: {type(e).__name__}: {e}"[:200])
    while data.ndim < 3:
        data = data[..., None]
    dim = data.ndim
    if "space directions" in header:
        rows = [r for r in np.asarray(header["space directions"], dtype=float) if not np.isnan(r).any()]
        axes = np.array(rows[:3])
    else:
        spacings = np.nan_to_num(np.asarray(header.get("spacings", [1.0] * dim), dtype=float), nan=1.0)
        axes = np.diag(spacings[:3])
    origin = np.asarray(header.get("space origin", np.zeros(axes.shape[1])), dtype=float)
    return Reference(data, affine_grid(axes, origin, header.get("space")))
