"""Part 3: broken stores. `voxcast convert STORE out.raw [--level N]` must refuse each one
with exit status 2 and exactly one line on stderr (no panic), and leave no out.raw behind.

  * a compressed chunk (gzip, zstd, blosc; Zarr v2 and v3) overwritten with as many random
    bytes, truncated to half its length, and emptied; an uncompressed chunk truncated;
    a shard overwritten with random bytes and one truncated (its index cut);
  * metadata whose scale, or translation, has the wrong number of values (NGFF 0.4 and 0.5);
  * a level whose array has another number of axes than the metadata names (2 for z, y, x at
    level 0; 4 at level 1), and a dataset whose array is missing;
  * a --level, --channel or --frame beyond the store's.
Each corruption is first shown to be one: zarr-python fails to read the store (or, where it
reads it, the case says so).
"""

import json
import shutil
import warnings

import numpy as np
import zarr

import zi_stores
from zi_stores import CHUNKS, SHARDS, chunk_file, hand_made, space_axes, level_transforms, \
    write_ngff_attrs
from zi_common import SHAPE, volume

SEED = 20240617


def build(root):
    """(name, store, extra convert arguments, note) for every broken store."""
    warnings.simplefilter("ignore")
    rng = np.random.default_rng(SEED)
    cases = []

    def damaged(name, fmt, codec, how, shards=None):
        path = root / f"{name}.zarr"
        hand_made(path, fmt, "uint16", codec, shards=shards, levels=1)
        f = chunk_file(path / "0", (0, 0, 0), fmt)
        data = f.read_bytes()
        if how == "random":
            f.write_bytes(rng.integers(0, 256, len(data), dtype=np.uint8).tobytes())
        elif how == "truncated":
            f.write_bytes(data[: len(data) // 2])
        elif how == "empty":
            f.write_bytes(b"")
        cases.append((name, path, [], f"{len(data)}-byte {'shard' if shards else 'chunk'}"))

    for fmt in (2, 3):
        for codec in ("gzip", "zstd", "blosc"):
            for how in ("random", "truncated"):
                damaged(f"v{fmt}-{codec}-chunk-{how}", fmt, codec, how)
        damaged(f"v{fmt}-zstd-chunk-empty", fmt, "zstd", "empty")
        damaged(f"v{fmt}-uncompressed-chunk-truncated", fmt, "none", "truncated")
    damaged("v3-shard-random", 3, "zstd", "random", shards=SHARDS)
    damaged("v3-shard-truncated", 3, "gzip", "truncated", shards=SHARDS)

    def metadata(name, fmt, datasets, arrays, axes=None):
        """A store of `arrays` (path -> numpy array) whose NGFF metadata is `datasets`."""
        path = root / f"{name}.zarr"
        group = zarr.open_group(str(path), mode="w", zarr_format=fmt)
        for key, a in arrays.items():
            arr = group.create_array(name=key, shape=a.shape, dtype=a.dtype,
                                     chunks=a.shape[:-3] + CHUNKS if a.ndim >= 3 else a.shape)
            arr[...] = a
        write_ngff_attrs(group, fmt, datasets, axes or space_axes())
        return path

    u16 = volume("uint16")
    for fmt, ngff in ((2, "0.4"), (3, "0.5")):
        ct = level_transforms(1)[0]
        bad_scale = [{"type": "scale", "scale": [2.0, 0.5]}, ct[1]]
        path = metadata(f"ngff{ngff}-scale-2-values", fmt,
                        [{"path": "0", "coordinateTransformations": bad_scale}], {"0": u16})
        cases.append((f"NGFF {ngff} scale with 2 values for 3 axes", path, [], ""))
        bad_t = [ct[0], {"type": "translation", "translation": [1.0, 2.0, 3.0, 4.0]}]
        path = metadata(f"ngff{ngff}-translation-4-values", fmt,
                        [{"path": "0", "coordinateTransformations": bad_t}], {"0": u16})
        cases.append((f"NGFF {ngff} translation with 4 values for 3 axes", path, [], ""))
    two = level_transforms(2)
    path = metadata("level0-2d", 3, [{"path": "0", "coordinateTransformations": two[0]}],
                    {"0": u16[0]})
    cases.append(("level 0 array 2D, metadata z, y, x", path, [], ""))
    path = metadata("level1-4d", 3,
                    [{"path": str(k), "coordinateTransformations": two[k]} for k in (0, 1)],
                    {"0": u16, "1": u16[None, ::2, ::2, ::2].copy()})
    cases.append(("level 1 array 4D, metadata z, y, x", path, ["--level", "1"], ""))
    path = metadata("level1-missing", 3,
                    [{"path": str(k), "coordinateTransformations": two[k]} for k in (0, 1)],
                    {"0": u16})
    cases.append(("level 1's array missing", path, ["--level", "1"], ""))
    path = metadata("two-levels", 3,
                    [{"path": str(k), "coordinateTransformations": two[k]} for k in (0, 1)],
                    {"0": u16, "1": u16[::2, ::2, ::2].copy()})
    cases.append(("--level 2 of a 2-level store", path, ["--level", "2"], ""))
    axes5 = [{"name": "t", "type": "time"}, {"name": "c", "type": "channel"}] + space_axes()
    ct5 = [[{"type": "scale", "scale": [1.0, 1.0] + t[0]["scale"]},
            {"type": "translation", "translation": [0.0, 0.0] + t[1]["translation"]}]
           for t in level_transforms(1)]
    path = metadata("tczyx", 3, [{"path": "0", "coordinateTransformations": ct5[0]}],
                    {"0": volume("uint16", (2, 3) + SHAPE)}, axes=axes5)
    cases.append(("--channel 3 of 3 channels", path, ["--channel", "3"], ""))
    cases.append(("--frame 2 of 2 frames", path, ["--frame", "2"], ""))
    return cases


def zarr_python_fails(path):
    """How zarr-python fails on the store (None: it reads every level)."""
    try:
        g = zarr.open(str(path), mode="r")
        arrays = [g] if isinstance(g, zarr.Array) else [g[k] for k in g.array_keys()]
        attrs = g.attrs.asdict()
        ms = (attrs.get("ome", attrs)).get("multiscales")
        for ds in (ms[0]["datasets"] if ms else []):
            if ds["path"] not in g:
                return f"no array {ds['path']}"
        for a in arrays:
            a[...]
    except Exception as e:
        return f"{type(e).__name__}"
    return None


def check(case, voxcast, work):
    name, path, extra, note = case
    out = work / "out.raw"
    if out.exists():
        out.unlink()
    r = voxcast.run("convert", path, out, *extra)
    problems = []
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    if r.crashed():
        problems.append(r.why())
    elif r.code != 2:
        problems.append(f"exit {r.code}, expected 2" + (f": {lines[0][:200]}" if lines else ""))
    if "panicked" not in r.stderr and len(lines) != 1:
        problems.append(f"{len(lines)} lines on stderr, expected 1: {lines[:3]}")
    if out.exists():
        problems.append("left out.raw behind")
        out.unlink()
    said = lines[0][:240] if lines else ""
    detail = f"exit {r.code}: {said}"
    if note:  # a damaged chunk or shard: does zarr-python see it too?
        zp = zarr_python_fails(path)
        detail += f" [{note}; zarr-python: {zp or 'reads it without error'}]"
    return problems, detail
