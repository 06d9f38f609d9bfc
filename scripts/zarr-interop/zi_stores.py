"""Part 1: stores written by zarr-python and ome-zarr-py, read by voxcast.

Every store is written in a temporary folder, then read back with zarr-python: what it reads
(`zarr.open_array(...)[...]`) is what voxcast's `convert STORE out.raw --level N [--channel C]
[--frame T]` must write, byte for byte, and the multiscales metadata (read back as JSON, the
dataset's transforms then the image's, NGFF's rule re-done here) gives the `spacing` and
`origin` (x, y, z: the space axes reversed) that `info STORE --json --level N` must print,
with `dims` the level's space shape reversed, `type` the array's, and under `zarr` the Zarr
format, NGFF version (null for a plain array), number of levels, channels and frames.

The stores (volumes of 37 x 29 x 23 voxels, numpy shape (23, 29, 37), unless told):
  * hand-made with zarr-python and written attributes: Zarr v2 + NGFF 0.4, Zarr v3 + NGFF
    0.5, and v3 + 0.5 sharded, each with gzip, zstd and blosc, each in uint8, uint16, int16
    and float32 (36 stores), 3 levels with scale [2.0, 0.5, 0.25] (z, y, x) doubling per
    level and translation [-3.0, 1.5, 10.25] moving by half the finer voxel;
  * ome-zarr-py's write_image (NGFF 0.4 and 0.5, sharded, gzip and blosc; a 4D c,z,y,x and
    two 5D t,c,z,y,x images) and write_multiscale (its own levels, with translations);
  * plain arrays without OME metadata (v2 and v3);
  * a missing chunk (v2, v3) and a missing shard, and an inner chunk left out of a shard by
    zarr-python itself (all fill value): with a non-zero fill value (NaN too, v2 and v3);
  * big-endian voxels (v2 and v3), a Fortran-order v2 array, v3 with v2-style chunk keys,
    and an image-level coordinateTransformations (scale and translation after the
    datasets').
"""

import json
import warnings
from dataclasses import dataclass, field

import numcodecs
import numpy as np
import zarr
import zarr.codecs

from zi_common import (SHAPE, DTYPES, VOXCAST_TYPE, close, first_difference, little_endian_bytes,
                       volume)

CHUNKS = (8, 16, 16)
SHARDS = (16, 32, 32)
SCALE0 = [2.0, 0.5, 0.25]  # z, y, x
TRANSLATION0 = [-3.0, 1.5, 10.25]
# Blosc's inner compressor and shuffle differ per type, to cover more of it.
BLOSC = {
    "uint8": ("lz4", "shuffle"),
    "uint16": ("zstd", "bitshuffle"),
    "int16": ("blosclz", "shuffle"),
    "float32": ("zlib", "noshuffle"),
}
V2_SHUFFLE = {"noshuffle": numcodecs.Blosc.NOSHUFFLE, "shuffle": numcodecs.Blosc.SHUFFLE,
              "bitshuffle": numcodecs.Blosc.BITSHUFFLE}


def compressor(fmt, codec, dtype):
    """The compressor of `codec` for Zarr format `fmt` (numcodecs for v2, zarr.codecs for v3)."""
    cname, shuffle = BLOSC[dtype]
    if fmt == 2:
        return {
            "gzip": numcodecs.GZip(level=5),
            "zstd": numcodecs.Zstd(level=3),
            "blosc": numcodecs.Blosc(cname=cname, clevel=5, shuffle=V2_SHUFFLE[shuffle]),
            "none": None,
        }[codec]
    return {
        "gzip": zarr.codecs.GzipCodec(level=5),
        "zstd": zarr.codecs.ZstdCodec(level=3),
        "blosc": zarr.codecs.BloscCodec(cname=cname, clevel=5, shuffle=shuffle),
        "none": None,
    }[codec]


@dataclass
class Expect:
    """One level (and channel and frame) of a store, as zarr-python and the metadata give it."""
    level: int
    channel: object
    frame: object
    voxels: np.ndarray  # (z, y, x)
    spacing: list  # x, y, z
    origin: list  # x, y, z
    explicit: bool = True  # --level given (False: voxcast's default level and selection)


@dataclass
class StoreCase:
    name: str
    path: object
    expects: list = field(default_factory=list)
    note: str = ""
    # What `info --json` must say under `zarr` (zarr-format, ngff, levels, channels, frames).
    facts: dict = field(default_factory=dict)


def pyramid_levels(a, count):
    """`count` levels of `a`: each the previous one taken every second voxel (only the
    values matter here: voxcast reads what is stored)."""
    levels = [a]
    for _ in range(count - 1):
        levels.append(np.ascontiguousarray(levels[-1][..., ::2, ::2, ::2]))
    return levels


def level_transforms(count, scale0=SCALE0, translation0=TRANSLATION0, lead=0):
    """Per level, the dataset's coordinateTransformations: the scale doubling, the
    translation moving by half the finer voxel (the NGFF convention for 2x levels)."""
    out, s, t = [], list(scale0), list(translation0)
    for _ in range(count):
        out.append([{"type": "scale", "scale": [1.0] * lead + s},
                    {"type": "translation", "translation": [0.0] * lead + t}])
        t = [ti + 0.5 * si for ti, si in zip(t, s)]
        s = [2 * si for si in s]
    return out


def space_axes(names="zyx"):
    return [{"name": n, "type": "space", "unit": "micrometer"} for n in names]


def write_ngff_attrs(group, fmt, datasets, axes, global_transforms=None):
    """NGFF 0.4 (Zarr v2: `multiscales` with its version) or 0.5 (Zarr v3: under `ome`)."""
    ms = {"name": "volume", "axes": axes, "datasets": datasets}
    if global_transforms:
        ms["coordinateTransformations"] = global_transforms
    if fmt == 2:
        group.attrs["multiscales"] = [{"version": "0.4", **ms}]
    else:
        group.attrs["ome"] = {"version": "0.5", "multiscales": [ms]}


def hand_made(path, fmt, dtype, codec, shards=None, levels=3, fill_value=None,
              array_kwargs=None, global_transforms=None, data=None):
    """An NGFF image written with zarr-python: arrays "0".."levels-1" and the attributes by
    hand."""
    group = zarr.open_group(str(path), mode="w", zarr_format=fmt)
    data = volume(dtype) if data is None else data
    datasets = []
    for k, (level, ct) in enumerate(zip(pyramid_levels(data, levels),
                                        level_transforms(levels))):
        kwargs = dict(name=str(k), shape=level.shape, dtype=level.dtype, chunks=CHUNKS,
                      compressors=compressor(fmt, codec, dtype))
        if shards:
            kwargs["shards"] = shards
        if fill_value is not None:
            kwargs["fill_value"] = fill_value
        kwargs.update(array_kwargs or {})
        arr = group.create_array(**kwargs)
        arr[...] = level
        datasets.append({"path": str(k), "coordinateTransformations": ct})
    write_ngff_attrs(group, fmt, datasets, space_axes(), global_transforms)
    return data


def ngff_expectations(path, level_selections=None):
    """The expectations of every level of the NGFF image at `path`, read back with
    zarr-python; `level_selections` (level -> [(channel, frame), ...]) picks the channel and
    frame of images with more than 3 axes."""
    group = zarr.open_group(str(path), mode="r")
    attrs = group.attrs.asdict()
    ms = (attrs["ome"] if "ome" in attrs else attrs)["multiscales"][0]
    axes = ms["axes"]
    n = len(axes)
    space = [i for i, a in enumerate(axes) if a.get("type") == "space"]
    g_scale, g_translation = transforms(ms.get("coordinateTransformations"), n)
    expects = []
    for k, ds in enumerate(ms["datasets"]):
        scale, translation = transforms(ds.get("coordinateTransformations"), n)
        scale_all = [scale[i] * g_scale[i] for i in range(n)]
        origin_all = [translation[i] * g_scale[i] + g_translation[i] for i in range(n)]
        arr = zarr.open_array(str(path / ds["path"]), mode="r")
        data = arr[...]
        spacing = [scale_all[i] for i in reversed(space)]
        origin = [origin_all[i] for i in reversed(space)]
        for channel, frame in (level_selections or {}).get(k, [(None, None)]):
            index = []
            for i, a in enumerate(axes):
                if i in space:
                    index.append(slice(None))
                elif a.get("type") == "time":
                    index.append(frame or 0)
                else:
                    index.append(channel or 0)
            expects.append(Expect(k, channel, frame, data[tuple(index)], spacing, origin))
    return expects


def transforms(list_, n):
    """The scale and translation of a coordinateTransformations list (identity where absent):
    NGFF's order, a scale after a translation scaling it."""
    scale, translation = [1.0] * n, [0.0] * n
    for t in list_ or []:
        if t["type"] == "scale":
            translation = [ti * si for ti, si in zip(translation, t["scale"])]
            scale = [a * si for a, si in zip(scale, t["scale"])]
        elif t["type"] == "translation":
            translation = [ti + di for ti, di in zip(translation, t["translation"])]
    return scale, translation


def store_facts(path):
    """The Zarr format, NGFF version (None: a plain array), number of levels, channels and
    frames of the store at `path`, as zarr-python reads them."""
    node = zarr.open(str(path), mode="r")
    fmt = node.metadata.zarr_format
    if isinstance(node, zarr.Array):
        return {"zarr-format": fmt, "ngff": None, "levels": 1, "channels": 1, "frames": 1}
    attrs = node.attrs.asdict()
    ngff = attrs["ome"]["version"] if "ome" in attrs else attrs["multiscales"][0]["version"]
    ms = (attrs["ome"] if "ome" in attrs else attrs)["multiscales"][0]
    shape = node[ms["datasets"][0]["path"]].shape
    channels = frames = 1
    for a, n in zip(ms["axes"], shape):
        if a.get("type") == "time":
            frames *= n
        elif a.get("type") != "space":
            channels *= n
    return {"zarr-format": fmt, "ngff": ngff, "levels": len(ms["datasets"]),
            "channels": channels, "frames": frames}


def plain_expectations(path):
    arr = zarr.open_array(str(path), mode="r")
    return [Expect(0, None, None, arr[...], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0], explicit=False)]


def chunk_file(array_path, chunk_index, fmt, separator=None):
    """The file of chunk (or shard) `chunk_index` of the array at `array_path`."""
    if fmt == 2:
        return array_path / (separator or ".").join(str(i) for i in chunk_index)
    return array_path.joinpath("c", *[str(i) for i in chunk_index])


def build(root):
    """Writes every store under `root`; returns the StoreCases."""
    warnings.simplefilter("ignore")  # ome-zarr-py's deprecation notes, zarr's v2 notes
    cases = []

    def add(name, path, expects, note=""):
        cases.append(StoreCase(name, path, expects, note, store_facts(path)))

    # The matrix: format x codec x type, 3 levels each.
    for fmt, ngff, shards in [(2, "0.4", None), (3, "0.5", None), (3, "0.5", SHARDS)]:
        for codec in ["gzip", "zstd", "blosc"]:
            for dtype in DTYPES:
                kind = f"v{fmt}-ngff{ngff}{'-sharded' if shards else ''}"
                path = root / f"{kind}-{codec}-{dtype}.zarr"
                hand_made(path, fmt, dtype, codec, shards=shards)
                add(f"{kind} {codec} {dtype} (zarr-python)", path, ngff_expectations(path))

    from ome_zarr.format import FormatV04
    from ome_zarr.writer import write_image, write_multiscale

    factors = [{"z": 2, "y": 2, "x": 2}, {"z": 4, "y": 4, "x": 4}]
    scale = {"z": SCALE0[0], "y": SCALE0[1], "x": SCALE0[2]}

    def ome_image(name, data, axes, fmt=None, storage=None, factors=factors, sel=None,
                  note=""):
        path = root / f"{name}.zarr"
        kwargs = {"storage_options": storage} if storage else {}
        s = {a: scale.get(a, 1.0) for a in axes}
        write_image(data, str(path), scale_factors=factors, axes=axes, fmt=fmt, scale=s,
                    **kwargs)
        add(f"{name} (ome-zarr-py write_image)", path, ngff_expectations(path, sel), note)
        return path

    u16, f32 = volume("uint16"), volume("float32")
    ome_image("ome-v0.4-u16", u16, "zyx", fmt=FormatV04(), storage={"chunks": CHUNKS})
    ome_image("ome-v0.4-blosc-i16", volume("int16"), "zyx", fmt=FormatV04(),
              storage={"chunks": CHUNKS, "compressor": numcodecs.Blosc(cname="zstd")})
    ome_image("ome-v0.5-f32", f32, "zyx", storage={"chunks": CHUNKS})
    ome_image("ome-v0.5-gzip-u8", volume("uint8"), "zyx",
              storage={"chunks": CHUNKS, "compressors": [zarr.codecs.GzipCodec()]})
    ome_image("ome-v0.5-sharded-u16", u16, "zyx", storage={"chunks": CHUNKS, "shards": SHARDS})
    ome_image("ome-v0.5-yx-factors-u16", u16, "zyx", storage={"chunks": CHUNKS},
              factors=[2, 4], note="integer scale_factors: z kept")
    sel4 = {k: [(1, None), (2, None), (None, None)] for k in range(3)}
    ome_image("ome-v0.5-4d-czyx-u16", volume("uint16", (3,) + SHAPE), "czyx",
              storage={"chunks": (1,) + CHUNKS, "shards": (1,) + SHARDS}, sel=sel4)
    sel5 = {k: [(2, 1), (0, 1), (1, None), (None, None)] for k in range(3)}
    ome_image("ome-v0.5-5d-tczyx-f32", volume("float32", (2, 3) + SHAPE), "tczyx",
              storage={"chunks": (1, 1) + CHUNKS}, sel=sel5)
    ome_image("ome-v0.4-5d-tczyx-i16", volume("int16", (2, 3) + SHAPE), "tczyx",
              fmt=FormatV04(), storage={"chunks": (1, 1) + CHUNKS}, sel=sel5)

    # write_multiscale: our own levels and transforms (a translation at level 0).
    for fmt_name, fmt, gfmt in [("0.4", FormatV04(), 2), ("0.5", None, 3)]:
        path = root / f"ome-multiscale-v{fmt_name}-i16.zarr"
        group = zarr.open_group(str(path), mode="w", zarr_format=gfmt)
        levels = pyramid_levels(volume("int16"), 3)
        write_multiscale(levels, group, fmt=fmt, axes=space_axes(),
                         coordinate_transformations=level_transforms(3),
                         storage_options={"chunks": CHUNKS})
        add(f"ome-multiscale-v{fmt_name}-i16 (ome-zarr-py write_multiscale, translations)",
            path, ngff_expectations(path))

    # Plain arrays, no OME metadata.
    for fmt in (2, 3):
        path = root / f"plain-v{fmt}-u16.zarr"
        arr = zarr.create_array(str(path), shape=SHAPE, dtype="uint16", chunks=CHUNKS,
                                zarr_format=fmt, compressors=compressor(fmt, "zstd", "uint16"))
        arr[...] = u16
        add(f"plain array v{fmt} u16 (no OME metadata)", path, plain_expectations(path))
    path = root / "plain-v3-sharded-f32.zarr"
    arr = zarr.create_array(str(path), shape=SHAPE, dtype="float32", chunks=CHUNKS,
                            shards=SHARDS, compressors=compressor(3, "blosc", "float32"))
    arr[...] = f32
    add("plain array v3 sharded f32 (no OME metadata)", path, plain_expectations(path))

    # Missing chunks and shards read as the fill value.
    missing = [
        ("v2-u16", 2, "uint16", None, 4321, (1, 1, 1)),
        ("v3-i16", 3, "int16", None, -999, (1, 1, 1)),
        ("v3-sharded-f32", 3, "float32", SHARDS, 7.5, (1, 0, 1)),
        ("v3-f32-nan", 3, "float32", None, float("nan"), (0, 1, 2)),
        ("v2-f32-nan", 2, "float32", None, float("nan"), (2, 0, 1)),
    ]
    for name, fmt, dtype, shards, fill, index in missing:
        path = root / f"missing-chunk-{name}.zarr"
        hand_made(path, fmt, dtype, "zstd", shards=shards, levels=1, fill_value=fill)
        chunk_file(path / "0", index, fmt).unlink()
        expects = ngff_expectations(path)
        box = tuple(slice(i * c, (i + 1) * c)
                    for i, c in zip(index, shards or CHUNKS))
        seen = expects[0].voxels[box]
        assert np.all((seen == np.asarray(fill, dtype)) | (np.isnan(fill) & np.isnan(seen))), \
            "deletion not seen"
        what = "shard" if shards else "chunk"
        add(f"missing {what} {name} (fill value {fill})", path, expects)
    # An inner chunk all fill value: zarr-python leaves it out of the shard (empty index).
    path = root / "empty-inner-chunk-v3-sharded-u16.zarr"
    data = volume("uint16")
    data[8:16, 16:29, 0:16] = 1234
    hand_made(path, 3, "uint16", "gzip", shards=SHARDS, levels=1, fill_value=1234, data=data)
    shard = (path / "0" / "c" / "0" / "0" / "0").read_bytes()
    index = np.frombuffer(shard[-(8 * 16 + 4):-4], "<u8").reshape(2, 2, 2, 2)
    assert np.all(index[1, 1, 0] == 2**64 - 1), "zarr-python wrote the all-fill chunk"
    add("inner chunk left out of a shard v3 u16 (fill value 1234)", path,
        ngff_expectations(path))

    # Extras: byte order, memory order, chunk keys, image-level transforms.
    path = root / "v2-big-endian-u16.zarr"
    hand_made(path, 2, "uint16", "gzip", levels=2, data=volume("uint16").astype(">u2"))
    assert ">" in json.loads((path / "0" / ".zarray").read_text())["dtype"]
    add("v2 big-endian >u2", path, ngff_expectations(path))
    path = root / "v3-big-endian-i16.zarr"
    hand_made(path, 3, "int16", "zstd", levels=2,
              array_kwargs={"serializer": zarr.codecs.BytesCodec(endian="big")})
    add("v3 big-endian i16 (bytes codec endian big)", path, ngff_expectations(path))
    path = root / "v2-order-F-f32.zarr"
    hand_made(path, 2, "float32", "blosc", levels=2, array_kwargs={"order": "F"})
    assert json.loads((path / "0" / ".zarray").read_text())["order"] == "F"
    add("v2 order F f32", path, ngff_expectations(path))
    path = root / "v2-slash-keys-u8.zarr"
    hand_made(path, 2, "uint8", "zstd", levels=2,
              array_kwargs={"chunk_key_encoding": {"name": "v2", "separator": "/"}})
    add("v2 dimension_separator / u8", path, ngff_expectations(path))
    path = root / "v3-v2-chunk-keys-u16.zarr"
    hand_made(path, 3, "uint16", "zstd", levels=2,
              array_kwargs={"chunk_key_encoding": {"name": "v2", "separator": "."}})
    add("v3 chunk_key_encoding v2 '.' u16", path, ngff_expectations(path))
    for fmt in (2, 3):
        path = root / f"v{fmt}-image-transforms-u16.zarr"
        hand_made(path, fmt, "uint16", "zstd", levels=2, global_transforms=[
            {"type": "scale", "scale": [3.0, 2.0, 0.5]},
            {"type": "translation", "translation": [7.0, -2.5, 0.125]}])
        add(f"v{fmt} image-level scale+translation u16", path, ngff_expectations(path))

    # No --level: voxcast's default is level 0, channel 0, frame 0.
    for case in cases:
        if case.expects and case.expects[0].explicit:
            e = next(e for e in case.expects if e.level == 0)
            if e.channel is None and e.frame is None:
                case.expects.append(Expect(0, None, None, e.voxels, e.spacing, e.origin,
                                           explicit=False))
    return cases


def check(case, voxcast, work):
    """The problems voxcast has with one store (empty: none), and what was checked."""
    problems, runs = [], 0
    out = work / "out.raw"
    for e in case.expects:
        level = e.level if e.explicit else None
        what = f"level {e.level}" + (f" channel {e.channel}" if e.channel is not None else "") \
            + (f" frame {e.frame}" if e.frame is not None else "") \
            + ("" if e.explicit else " (no --level)")
        data, problem = voxcast.convert_raw(case.path, out, level, e.channel, e.frame)
        runs += 1
        if problem:
            problems.append(f"{what}: {problem}")
            continue
        want = little_endian_bytes(e.voxels)
        if data != want:
            if len(data) != len(want):
                problems.append(f"{what}: .raw has {len(data)} bytes, expected {len(want)}")
            else:
                got = np.frombuffer(data, e.voxels.dtype.newbyteorder("<")).reshape(
                    e.voxels.shape)
                d = first_difference(got, e.voxels)
                problems.append(f"{what}: {d or 'the same values, NaNs of other bits'}")
        info, problem = voxcast.info(case.path, level, e.channel, e.frame)
        runs += 1
        if problem:
            problems.append(f"{what}: {problem}")
            continue
        dims = list(reversed(e.voxels.shape))
        if info.get("dims") != dims:
            problems.append(f"{what}: info dims {info.get('dims')}, expected {dims}")
        if not close(info.get("spacing", []), e.spacing):
            problems.append(f"{what}: info spacing {info.get('spacing')}, expected {e.spacing}")
        if not close(info.get("origin", []), e.origin):
            problems.append(f"{what}: info origin {info.get('origin')}, expected {e.origin}")
        zinfo = info.get("zarr") or {}
        for key, want in case.facts.items():
            got = len(zinfo.get("levels", [])) if key == "levels" else zinfo.get(key)
            if got != want:
                problems.append(f"{what}: info zarr {key} {got!r}, expected {want!r}")
        vtype = VOXCAST_TYPE[e.voxels.dtype.newbyteorder("=").name]
        if info.get("type") != vtype:
            problems.append(f"{what}: info type {info.get('type')}, expected {vtype}")
    levels = sorted({e.level for e in case.expects})
    detail = f"{len(levels)} level{'s' * (len(levels) > 1)}, {runs} runs"
    return problems, detail + (f" ({case.note})" if case.note else "")
