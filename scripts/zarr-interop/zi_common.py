"""What the three parts of the Zarr interoperability check share: the test volumes, running
voxcast (each run's own peak resident memory measured by scripts/peer-data/peer_spawn.py),
reading its outputs, and the per-case report.
"""

import json
import math
import pathlib
import sys
from dataclasses import dataclass, field

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "peer-data"))
from spawner import Spawner  # noqa: E402,F401 (check.py builds it from here)

MIB = 1024 * 1024
# The most resident memory one voxcast run may take on these small inputs.
MEMORY_LIMIT = 256 * MIB
# The test volume's numpy shape (z, y, x): 37 x 29 x 23 voxels, x fastest.
SHAPE = (23, 29, 37)
DTYPES = ["uint8", "uint16", "int16", "float32"]
# numpy dtype -> voxcast's voxel type name.
VOXCAST_TYPE = {"uint8": "u8", "uint16": "u16", "int16": "i16", "float32": "f32"}


def volume(dtype, shape=SHAPE, offset=0):
    """A volume of `dtype` and numpy `shape` (..., z, y, x) whose values tell every axis and
    direction apart: a ramp along each axis plus a small pattern, shifted by `offset` (and by
    1000 per index of any leading axes)."""
    idx = np.indices(shape, dtype=np.int64)
    z, y, x = idx[-3], idx[-2], idx[-1]
    lead = sum(1000 * (k + 1) * idx[k] for k in range(len(shape) - 3)) if len(shape) > 3 else 0
    if dtype == "uint8":
        v = (x + 5 * y + 11 * z + 17 * ((x * y) % 3) + offset + lead // 1000 * 7) % 256
    elif dtype == "uint16":
        v = 30000 + x + 37 * y + 1073 * z + 7 * ((x * y + z) % 5) + offset + lead
    elif dtype == "int16":
        v = -12000 + x + 37 * y + 1073 * z - 5 * ((x + 2 * y) % 4) + offset + lead
    elif dtype == "float32":
        v = (0.25 * x - 1.5 * y + 3.125 * z + 0.01 * np.sin(0.7 * x + 0.3 * y) + offset
             + 0.5 * lead)
    else:
        raise ValueError(dtype)
    return np.asarray(v).astype(dtype)


def little_endian_bytes(a):
    """The bytes voxcast's .raw output must hold for the (z, y, x) array `a`: little-endian,
    x fastest (numpy C order)."""
    a = np.asarray(a)
    return np.ascontiguousarray(a.astype(a.dtype.newbyteorder("<"))).tobytes()


def first_difference(got, expected):
    """Where two arrays of the same shape first differ, in words (None where equal)."""
    got, expected = np.asarray(got), np.asarray(expected)
    if got.shape != expected.shape:
        return f"shape {got.shape} vs {expected.shape}"
    same = (got == expected) | (np.isnan(got) & np.isnan(expected)
                                if got.dtype.kind == "f" else False)
    if np.all(same):
        return None
    where = np.argwhere(~same)
    z, y, x = (int(v) for v in where[0][-3:])
    return (f"{len(where)} of {got.size} voxels differ, first at x={x} y={y} z={z}: "
            f"got {got[tuple(where[0])].item()!r}, expected {expected[tuple(where[0])].item()!r}")


def close(a, b, rel=1e-12):
    """True where the lists of numbers `a` and `b` are equal to `rel` (relative)."""
    return len(a) == len(b) and all(
        math.isclose(float(p), float(q), rel_tol=rel, abs_tol=1e-12) for p, q in zip(a, b))


@dataclass
class Run:
    argv: list
    code: int
    stdout: str
    stderr: str
    peak: int  # bytes

    def lines(self):
        """stderr's lines, warnings left out."""
        return [l for l in self.stderr.splitlines() if l.strip() and not l.startswith("warning:")]

    def crashed(self):
        return "panicked" in self.stderr or self.code not in (0, 2)

    def why(self):
        """Why it failed, quoting voxcast."""
        lines = self.lines()
        kind = "CRASH " if self.crashed() else ""
        return f"{kind}exit {self.code}: {' | '.join(lines[-3:])[:300] or '(no message)'}"


def selection_args(level=None, channel=None, frame=None):
    args = []
    if level is not None:
        args += ["--level", str(level)]
    if channel is not None:
        args += ["--channel", str(channel)]
    if frame is not None:
        args += ["--frame", str(frame)]
    return args


class Voxcast:
    """The binary under test, run through the spawner; every run's peak memory is kept for
    the case it belongs to."""

    def __init__(self, binary, spawner, work):
        self.binary, self.spawner, self.work = binary, spawner, work
        self.runs = 0
        self.case_peak = 0
        self.case_peak_argv = None
        self.largest = (0, None)

    def run(self, *args):
        argv = [self.binary, *[str(a) for a in args]]
        code, out, err, peak_kib = self.spawner.run(argv, self.work)
        r = Run(argv, code, out, err, peak_kib * 1024)
        self.runs += 1
        if r.peak > self.case_peak:
            self.case_peak, self.case_peak_argv = r.peak, argv
        if r.peak > self.largest[0]:
            self.largest = (r.peak, argv)
        return r

    def start_case(self):
        self.case_peak, self.case_peak_argv = 0, None

    def memory_problem(self):
        """The problem where a run of the current case went over the limit, else None."""
        if self.case_peak > MEMORY_LIMIT:
            argv = " ".join(pathlib.Path(a).name if "/" in a else a
                            for a in self.case_peak_argv[1:])
            return (f"MEMORY: {self.case_peak / MIB:.1f} MiB peak over "
                    f"{MEMORY_LIMIT // MIB} MiB ({argv})")
        return None

    def convert_raw(self, source, out, level=None, channel=None, frame=None, dtype=None):
        """(voxels, None) as voxcast's .raw of `source` holds them (as bytes, or an array of
        `dtype` where given), or (None, problem)."""
        if out.exists():
            out.unlink()
        r = self.run("convert", source, out, *selection_args(level, channel, frame))
        if r.code != 0 or r.crashed():
            return None, f"convert {r.why()}"
        if not out.is_file():
            return None, "convert exited 0 but wrote no .raw"
        data = out.read_bytes()
        out.unlink()
        if dtype is not None:
            return np.frombuffer(data, dtype=np.dtype(dtype).newbyteorder("<")), None
        return data, None

    def info(self, source, level=None, channel=None, frame=None):
        """(info --json as a dict, None) or (None, problem)."""
        r = self.run("info", source, "--json", *selection_args(level, channel, frame))
        if r.code != 0 or r.crashed():
            return None, f"info {r.why()}"
        try:
            return json.loads(r.stdout), None
        except ValueError as e:
            return None, f"info --json printed no JSON ({e}): {r.stdout[:200]!r}"


@dataclass
class Report:
    """One line per case (OK / WRONG with the reasons), counted per part."""

    lines: list = field(default_factory=list)
    counts: dict = field(default_factory=dict)
    wrong: list = field(default_factory=list)

    def case(self, part, name, problems, detail=""):
        c = self.counts.setdefault(part, {"OK": 0, "WRONG": 0})
        if problems:
            c["WRONG"] += 1
            more = f" (+{len(problems) - 1} more: {'; '.join(problems[1:3])})" \
                if len(problems) > 1 else ""
            line = f"WRONG {part}: {name}: {problems[0]}{more}" + (f" [{detail[:300]}]"
                                                                  if detail else "")
            self.wrong.append(line)
        else:
            c["OK"] += 1
            line = f"OK    {part}: {name}" + (f": {detail}" if detail else "")
        print(line, flush=True)
        self.lines.append(line)
