"""Part 2: OME-Zarr pyramids written by voxcast, read by zarr-python and ome-zarr-py.

`voxcast convert INPUT out.ome.zarr --chunk 16 --levels 4 --codec C [--shard 32]` for
phantoms (every codec, with and without shards; u8, u16, i16 and f32) and, with --levels 5,
for two anisotropic stores with a translation written by zarr-python. Then, with zarr-python and ome-zarr-py's
reader (parse_url + Reader):
  * the group is NGFF 0.5 (the group's `ome.version` and ome-zarr-py's detected format), with
    the levels asked, of z, y, x space axes, each array of the input's type, its codec (and sharding)
    as asked;
  * ome-zarr-py's dask arrays equal zarr-python's reading;
  * level 0 equals `voxcast convert INPUT level0.raw`;
  * level k equals the 2x block mean of level k-1 as stored, computed here with numpy: an
    axis halves when it has more than one voxel and its spacing is less than 1.5 times the
    smallest spacing of the axes that still have more than one voxel (size ceil(n/2)); a
    coarse voxel is the mean of the fine voxels of its block that exist; integers round half
    away from zero (sign(m) floor(|m| + 1/2)) clamped to the type's range; float32 is the
    mean in float64 cast to float32 (a difference of one float32 ulp, from another order of
    summation, is allowed and told);
  * level k's scale is level 0's times 2 on each halved axis, and its translation
    t_k = t_(k-1) + (f - 1)/2 s_(k-1), level 0's being the input's spacing and origin
    (`voxcast info INPUT --json`);
  * voxcast reads its own pyramid back: `convert out.ome.zarr lk.raw --level k` equals
    zarr-python's level k.
"""

import json
import shutil
import warnings

import numpy as np
import zarr

from zi_common import VOXCAST_TYPE, close, first_difference, little_endian_bytes
import zi_stores

CHUNK, SHARD, LEVELS = 16, 32, 4
TYPE_OF = {v: k for k, v in VOXCAST_TYPE.items()}


def halving(dims, spacing):
    """The factor (1 or 2) per axis of the next level from one of `dims` and `spacing`."""
    multi = [s for n, s in zip(dims, spacing) if n > 1]
    if not multi:
        return [1] * len(dims)
    finest = min(multi)
    return [2 if n > 1 and s < 1.5 * finest else 1 for n, s in zip(dims, spacing)]


def block_mean(a, factors, dtype):
    """The mean of each block of `a` (factors per axis, 1 or 2; an odd end a block of 1) in
    `dtype`: integers rounded half away from zero and clamped, float32 from float64."""
    s = a.astype(np.float64)
    c = np.ones_like(s)
    for axis, f in enumerate(factors):
        if f == 1:
            continue
        pad = [(0, 0)] * s.ndim
        pad[axis] = (0, s.shape[axis] % 2)
        s, c = np.pad(s, pad), np.pad(c, pad)
        shape = s.shape[:axis] + (s.shape[axis] // 2, 2) + s.shape[axis + 1:]
        s, c = s.reshape(shape).sum(axis=axis + 1), c.reshape(shape).sum(axis=axis + 1)
    m = s / c
    dtype = np.dtype(dtype)
    if dtype.kind in "iu":
        info = np.iinfo(dtype)
        r = np.sign(m) * np.floor(np.abs(m) + 0.5)
        return np.clip(r, info.min, info.max).astype(dtype)
    return m.astype(dtype)


def ulps(got, expected):
    """The largest float32 ulp distance between two float32 arrays."""
    g = got.astype(np.float32).view(np.int32).astype(np.int64)
    e = expected.astype(np.float32).view(np.int32).astype(np.int64)
    g = np.where(g < 0, -(g & 0x7FFFFFFF), g)
    e = np.where(e < 0, -(e & 0x7FFFFFFF), e)
    return int(np.max(np.abs(g - e))) if g.size else 0


def inputs(root):
    """(voxcast INPUT, codec, shard side or None, levels); `--ngff 0.4` cases (Zarr v2, no
    sharding) are written as `(INPUT, codec, "0.4", levels)` with the shard slot naming the
    version."""
    cases = []
    for codec in ["zstd", "gzip", "blosc", "none"]:
        for shard in [None, SHARD]:
            cases.append(("phantom:shepp-logan:67", codec, shard, LEVELS))
    cases += [
        ("phantom:marschner-lobb:40:f32", "zstd", None, LEVELS),
        ("phantom:marschner-lobb:40:f32", "blosc", SHARD, LEVELS),
        ("phantom:sphere:33:u8", "gzip", None, LEVELS),
        ("phantom:sphere:33:u8", "none", SHARD, LEVELS),
        ("phantom:shepp-logan:35:i16", "zstd", SHARD, LEVELS),
    ]
    # NGFF 0.4 (Zarr v2 arrays): each codec.
    for codec, source in [("zstd", "phantom:shepp-logan:67"), ("gzip", "phantom:sphere:33:u8"),
                          ("blosc", "phantom:marschner-lobb:40:f32"),
                          ("none", "phantom:shepp-logan:35:i16")]:
        cases.append((source, codec, V04, LEVELS))
    # Anisotropic (scale z, y, x = 2, 0.5, 0.25) with a translation, written by zarr-python:
    # x halves alone, then x and y, then every axis (5 levels, so that z does too).
    warnings.simplefilter("ignore")
    for fmt, dtype in [(3, "int16"), (2, "float32")]:
        path = root / f"aniso-v{fmt}-{dtype}.zarr"
        zi_stores.hand_made(path, fmt, dtype, "zstd", levels=1)
        cases.append((str(path), "zstd" if fmt == 3 else "blosc", None if fmt == 3 else SHARD,
                      LEVELS + 1))
    return cases


def codec_problem(meta, codec, shard, shape):
    """What is wrong with a level array's zarr.json (None: as asked)."""
    grid = meta.get("chunk_grid", {}).get("configuration", {}).get("chunk_shape")
    codecs = meta.get("codecs", [])
    if meta.get("zarr_format") != 3:
        return f"zarr_format {meta.get('zarr_format')}, expected 3"
    if shard:
        if not codecs or codecs[0].get("name") != "sharding_indexed":
            return f"not sharded: codecs {[c.get('name') for c in codecs]}"
        inner = codecs[0]["configuration"]["chunk_shape"]
        codecs = codecs[0]["configuration"]["codecs"]
        for n, o, i in zip(shape, grid, inner):
            if not (i <= CHUNK and (i == CHUNK or i >= n) and o % i == 0 and o <= shard
                    and (o == shard or o >= n)):
                return f"shard {grid} of chunks {inner} for shape {list(shape)}, asked " \
                       f"--shard {shard} --chunk {CHUNK}"
    else:
        if codecs and codecs[0].get("name") == "sharding_indexed":
            return "sharded, but no --shard was given"
        for n, c in zip(shape, grid):
            if not (c <= CHUNK and (c == CHUNK or c >= n)):
                return f"chunks {grid} for shape {list(shape)}, asked --chunk {CHUNK}"
    names = [c.get("name") for c in codecs]
    compressors = [n for n in names if n not in ("bytes", "transpose", "crc32c")]
    want = [] if codec == "none" else [codec]
    if compressors != want:
        return f"codecs {names}, asked --codec {codec}"
    return None


# The shard slot of a case that writes NGFF 0.4 instead.
V04 = "ngff-0.4"


def v2_codec_problem(meta, codec):
    """What is wrong with a v2 level's compressor for `--codec codec` (None: nothing)."""
    got = (meta.get("compressor") or {}).get("id")
    want = None if codec == "none" else codec
    return None if got == want else f"compressor {got!r}, expected {want!r}"


def check(source, codec, shard, levels, voxcast, work):
    """The problems of one pyramid (empty: none), and what was checked."""
    v04 = shard == V04
    if v04:
        shard = None
    from ome_zarr.io import parse_url
    from ome_zarr.reader import Multiscales, Reader

    out = work / "out.ome.zarr"
    shutil.rmtree(out, ignore_errors=True)
    args = ["convert", source, out, "--chunk", CHUNK, "--levels", levels, "--codec", codec]
    if shard:
        args += ["--shard", shard]
    if v04:
        args += ["--ngff", "0.4"]
    version = "0.4" if v04 else "0.5"
    r = voxcast.run(*args)
    if r.code != 0 or r.crashed():
        return [f"convert to .ome.zarr {r.why()}"], ""
    info, problem = voxcast.info(source)
    if problem:
        return [f"input {problem}"], ""
    dtype = TYPE_OF[info["type"]]
    level0, problem = voxcast.convert_raw(source, work / "level0.raw")
    if problem:
        return [f"input {problem}"], ""
    problems = []
    try:
        group = zarr.open_group(str(out), mode="r")
        attrs = group.attrs.asdict()
        if v04:
            ms = attrs["multiscales"][0]
            if ms.get("version") != "0.4" or "ome" in attrs:
                problems.append(f"multiscales version {ms.get('version')!r}, expected '0.4'")
        else:
            ome = attrs.get("ome", {})
            if ome.get("version") != "0.5":
                problems.append(f"ome.version {ome.get('version')!r}, expected '0.5'")
            ms = ome["multiscales"][0]
        loc = parse_url(str(out))
        if loc is None or loc.version != version:
            problems.append(f"ome-zarr-py detects version {getattr(loc, 'version', None)}")
        nodes = list(Reader(loc)())
        node = next((n for n in nodes if any(isinstance(s, Multiscales) for s in n.specs)),
                    None)
        if node is None:
            return problems + ["ome-zarr-py finds no multiscales image"], ""
    except Exception as e:  # zarr-python or ome-zarr-py cannot read it
        return problems + [f"Python cannot read it: {type(e).__name__}: {e}"[:300]], ""
    axes = [(a.get("name"), a.get("type")) for a in ms["axes"]]
    if axes != [("z", "space"), ("y", "space"), ("x", "space")]:
        problems.append(f"axes {axes}, expected z, y, x space")
    datasets = ms["datasets"]
    if len(datasets) != levels or len(node.data) != levels:
        problems.append(f"{len(datasets)} levels ({len(node.data)} by ome-zarr-py), "
                        f"expected {levels}")
    reader_transforms = node.metadata.get("coordinateTransformations", [])
    spacing = list(reversed(info["spacing"]))  # z, y, x
    origin = list(reversed(info["origin"]))
    previous, factors_all = None, []
    for k, ds in enumerate(datasets):
        arr = zarr.open_array(str(out / ds["path"]), mode="r")
        data = arr[...]
        what = f"level {k}"
        if k < len(node.data):
            by_reader = np.asarray(node.data[k].compute())
            if (d := first_difference(by_reader, data)) is not None:
                problems.append(f"{what}: ome-zarr-py and zarr-python differ: {d}")
        if data.dtype != np.dtype(dtype):
            problems.append(f"{what}: type {data.dtype}, expected {dtype} (the input's)")
        if v04:
            meta = json.loads((out / ds["path"] / ".zarray").read_text())
            p = v2_codec_problem(meta, codec)
        else:
            meta = json.loads((out / ds["path"] / "zarr.json").read_text())
            p = codec_problem(meta, codec, shard, data.shape)
        if p is not None:
            problems.append(f"{what}: {p}")
        if k == 0:
            expected, factors = None, [1, 1, 1]
            if little_endian_bytes(data) != level0:
                got = np.frombuffer(level0, np.dtype(dtype).newbyteorder("<"))
                d = first_difference(data.ravel(), got) if got.size == data.size else \
                    f"{got.size} voxels in level0.raw, {data.size} in level 0"
                problems.append(f"{what}: differs from `convert INPUT level0.raw`: {d}")
        else:
            factors = halving(previous.shape, spacing)
            expected = block_mean(previous, factors, dtype)
            origin = [t + (f - 1) / 2 * s for t, f, s in zip(origin, factors, spacing)]
            spacing = [s * f for s, f in zip(spacing, factors)]
            if data.shape != expected.shape:
                problems.append(f"{what}: shape {data.shape}, expected {expected.shape} "
                                f"(factors z, y, x {factors})")
            elif (d := first_difference(data, expected)) is not None:
                u = ulps(data, expected) if data.dtype == np.float32 else None
                if u is not None and u <= 1:
                    factors_all.append(f"level {k} within 1 float32 ulp")
                else:
                    problems.append(f"{what}: not the block mean of level {k - 1} "
                                    f"(factors z, y, x {factors}): {d}")
        ts = {t["type"]: t for t in ds.get("coordinateTransformations", [])}
        got_s = ts.get("scale", {}).get("scale", [1.0] * 3)
        got_t = ts.get("translation", {}).get("translation", [0.0] * 3)
        if not close(got_s, spacing, 1e-9):
            problems.append(f"{what}: scale {got_s}, expected {spacing}")
        if not close(got_t, origin, 1e-9):
            problems.append(f"{what}: translation {got_t}, expected {origin}")
        if k < len(reader_transforms) and reader_transforms[k] != ds.get(
                "coordinateTransformations"):
            problems.append(f"{what}: ome-zarr-py's transforms differ from the JSON's")
        back, problem = voxcast.convert_raw(out, work / "back.raw", level=k)
        if problem:
            problems.append(f"{what}: voxcast reading its own pyramid: {problem}")
        elif back != little_endian_bytes(data):
            problems.append(f"{what}: voxcast reads its own level back differently")
        previous = data
    shapes = " ".join("x".join(map(str, reversed(zarr.open_array(str(out / d["path"]),
                                                                mode="r").shape)))
                      for d in datasets)
    detail = f"{len(datasets)} levels {shapes}" + (f"; {', '.join(factors_all)}"
                                                   if factors_all else "")
    return problems, detail
