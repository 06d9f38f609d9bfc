#!/usr/bin/env python3
"""voxcast's OME-Zarr reader and writer against zarr-python and ome-zarr-py.

Three parts, one line per case (OK, or WRONG with the reasons), then a summary:
  read   stores written by zarr-python and ome-zarr-py, read by voxcast (zi_stores.py);
  write  pyramids written by voxcast, read by zarr-python and ome-zarr-py (zi_pyramids.py);
  error  broken stores voxcast must refuse in one line with exit 2 (zi_errors.py).
Every voxcast run is spawned from scripts/peer-data/peer_spawn.py, which reports its own peak
resident memory (wait4 ru_maxrss); a case with a run above 256 MiB is WRONG (MEMORY).
Exit 1 on any WRONG.

Usage: check.py VOXCAST_BINARY [--python-only] [--keep DIR] [--only PART]...
  --python-only  write every store and compute the expectations, run no voxcast
  --keep DIR     write the stores under DIR (kept) instead of a temporary folder
  --only PART    run only this part (read, write or error; may be repeated)
"""

import argparse
import json
import logging
import os
import pathlib
import sys
import tempfile
import time
import warnings

import numpy as np

from zi_common import MEMORY_LIMIT, MIB, Report, Spawner, Voxcast
import zi_errors
import zi_pyramids
import zi_stores


def self_test():
    """The numpy reference rules, on cases worked by hand."""
    a = np.arange(2 * 3 * 5, dtype=np.int16).reshape(2, 3, 5) - 14
    m = zi_pyramids.block_mean(a, [2, 2, 2], "int16")
    assert m.shape == (1, 2, 3)
    # Block (z 0-1, y 0-1, x 0-1): -14 -13 -9 -8 1 2 6 7 -> mean -3.5 -> -4 (half away from 0).
    assert m[0, 0, 0] == -4, m
    # Block (z 0-1, y 2, x 4): -14+14=0, 15 -> 0.0 and 15 -> 7.5 -> 8.
    assert m[0, 1, 2] == 8, m
    assert zi_pyramids.halving([23, 29, 37], [2.0, 0.5, 0.25]) == [1, 1, 2]
    assert zi_pyramids.halving([23, 29, 19], [2.0, 0.5, 0.5]) == [1, 2, 2]
    assert zi_pyramids.halving([1, 29, 19], [0.1, 0.5, 0.5]) == [1, 2, 2]
    assert zi_pyramids.halving([1, 1, 1], [1, 1, 1]) == [1, 1, 1]
    u = zi_pyramids.block_mean(np.array([[[255, 254]]], np.uint8), [1, 1, 2], "uint8")
    assert u[0, 0, 0] == 255  # 254.5 rounds up


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("binary")
    parser.add_argument("--python-only", action="store_true")
    parser.add_argument("--keep", type=pathlib.Path)
    parser.add_argument("--only", action="append", choices=["read", "write", "error"])
    args = parser.parse_args()
    start = time.monotonic()
    warnings.simplefilter("ignore")
    logging.disable(logging.WARNING)  # ome-zarr-py's notes on versions
    self_test()
    binary = str(pathlib.Path(args.binary).resolve())
    if not args.python_only and not os.access(binary, os.X_OK):
        print(f"zarr interop: no voxcast binary at {args.binary}", file=sys.stderr)
        return 1
    spawner = Spawner("zarr interop", 120)
    report = Report()
    with tempfile.TemporaryDirectory(prefix="voxcast-zarr-interop-") as tmp:
        root = args.keep or pathlib.Path(tmp)
        work = pathlib.Path(tmp) / "work"
        for d in ("read", "write", "error"):
            (root / d).mkdir(parents=True, exist_ok=True)
        work.mkdir(exist_ok=True)
        floor_kib = spawner.run(["true"], work)[3]
        voxcast = Voxcast(binary, spawner, work)

        t = time.monotonic()
        parts = args.only or ["read", "write", "error"]
        stores = zi_stores.build(root / "read") if "read" in parts else []
        pyramids = zi_pyramids.inputs(root / "write") if "write" in parts else []
        errors = zi_errors.build(root / "error") if "error" in parts else []
        written = time.monotonic() - t
        print(f"wrote {len(stores)} stores to read, {len(pyramids)} pyramid inputs, "
              f"{len(errors)} broken stores in {written:.1f} s", flush=True)
        if args.python_only:
            expects = sum(len(c.expects) for c in stores)
            print(f"python only: {expects} level readings expected; no voxcast run")
            for c in stores:
                print(f"  {c.name}: " + ", ".join(
                    f"L{e.level}{'' if e.channel is None else f'c{e.channel}'}"
                    f"{'' if e.frame is None else f't{e.frame}'} "
                    f"{'x'.join(map(str, reversed(e.voxels.shape)))} {e.voxels.dtype}"
                    for e in c.expects))
            spawner.close()
            print(f"wall time {time.monotonic() - start:.1f} s")
            return 0

        def run_case(part, name, fn):
            voxcast.start_case()
            try:
                problems, detail = fn()
            except Exception as e:  # a bug here, or an output Python cannot read
                problems, detail = [f"check failed: {type(e).__name__}: {e}"[:300]], ""
            if (m := voxcast.memory_problem()) is not None:
                problems.append(m)
            peak = f"peak {voxcast.case_peak / MIB:.0f} MiB"
            report.case(part, name, problems, f"{detail}, {peak}" if detail else peak)

        for case in stores:
            run_case("read", case.name, lambda: zi_stores.check(case, voxcast, work))
        for source, codec, shard, levels in pyramids:
            label = source if source.startswith("phantom:") else pathlib.Path(source).name
            name = f"{label} --levels {levels} --codec {codec}" + \
                (" --ngff 0.4" if shard == zi_pyramids.V04 else f" --shard {shard}" if shard else "")
            run_case("write", name,
                     lambda: zi_pyramids.check(source, codec, shard, levels, voxcast, work))
        for case in errors:
            run_case("error", case.name, lambda: zi_errors.check(case, voxcast, work))
    spawner.close()

    print()
    for line in report.wrong:
        print(line)
    total = {"OK": 0, "WRONG": 0}
    for part, c in report.counts.items():
        print(f"{part:>6}: {c['OK']} OK, {c['WRONG']} WRONG")
        total = {k: total[k] + c[k] for k in total}
    peak, argv = voxcast.largest
    which = " ".join(pathlib.Path(a).name if "/" in a else a for a in (argv or [])[1:])
    print(f"{'total':>6}: {total['OK']} OK, {total['WRONG']} WRONG; {voxcast.runs} voxcast runs, "
          f"largest peak {peak / MIB:.1f} MiB ({which}), limit {MEMORY_LIMIT // MIB} MiB "
          f"(peaks under {floor_kib / 1024:.0f} MiB read as that)")
    wall = time.monotonic() - start
    print(json.dumps({**total, "voxcast runs": voxcast.runs,
                      "largest peak MiB": round(peak / MIB, 1), "seconds": round(wall, 1)}))
    print(f"wall time {wall:.1f} s")
    return 1 if total["WRONG"] else 0


if __name__ == "__main__":
    sys.exit(main())
