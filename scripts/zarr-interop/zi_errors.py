"""Part 3: broken stores. `voxcast convert STORE out.raw [--level N]` must refuse each one
with exit status 2 and exactly one line on stderr (no panic), and leave no out.raw behind.

  * a compressed chunk (gzip, zstd, blosc; Zarr v2 and v3) overwritten with as many random
    bytes, truncated to half its length, and emptied; an uncompressed chunk truncated;
    a shard overwritten with random bytes and one truncated (its index cut);
  * metadata whose scale, or translation, has the wrong number of values (NGFF 0.4 and 0.5);
  * a level whose array has another number of axes than the metadata names (2 for z, y, x at
    level 0; 4 at level 1), and a dataset whose array is missing;
  * a --level, --channel or --frame beyond the store's;
  * decompression bombs, refused within the memory limit: a gzip chunk (v2, v3) and zstd
    frames (RLE blocks, with and without the size in the frame header) decoding to 512 MiB,
    and a blosc chunk whose header says 2 GiB;
  * `convert STORE out.ome.zarr` of a store whose last chunk (or shard) is bad: refused, and
    neither out.ome.zarr nor anything else left in the folder.
Each damaged chunk is shown to be one: zarr-python fails to read the store too (the case
says what zarr-python did; bombs are not given to zarr-python).
"""

import functools
import shutil
import struct
import warnings
import zlib
from dataclasses import dataclass, field

import numpy as np
import zarr

from zi_stores import CHUNKS, SHARDS, chunk_file, hand_made, space_axes, level_transforms, \
    write_ngff_attrs
from zi_common import MEMORY_LIMIT, MIB, SHAPE, volume

SEED = 20240617
# A decompression bomb's decoded size: twice the memory limit.
BOMB = 2 * MEMORY_LIMIT


@dataclass
class ErrorCase:
    name: str
    path: object
    extra: list = field(default_factory=list)  # more convert arguments
    note: str = ""  # what was damaged (empty: the metadata)
    out: str = "out.raw"  # the output convert must not leave behind
    zarr_python: bool = True  # show that zarr-python fails too (not for bombs)


@functools.lru_cache(maxsize=None)
def gzip_bomb(size):
    """A gzip member that inflates to `size` zero bytes (streamed: never `size` here)."""
    co = zlib.compressobj(9, zlib.DEFLATED, 31)
    block = bytes(1 << 20)
    parts = [co.compress(block) for _ in range(size >> 20)]
    return b"".join(parts) + co.flush()


def zstd_rle_frame(size, declare):
    """A zstd frame of RLE blocks that decodes to `size` zero bytes; the frame header gives
    the content size where `declare`, else none (only the 128 KiB window)."""
    frame = bytearray(struct.pack("<I", 0xFD2FB528))
    if declare:
        frame += bytes([0xC0, 7 << 3]) + struct.pack("<Q", size)  # 8-byte size, 128 KiB window
    else:
        frame += bytes([0x00, 7 << 3])  # no size, 128 KiB window
    block, left = 128 * 1024, size
    while left:
        n = min(block, left)
        left -= n
        header = (1 if left == 0 else 0) | (1 << 1) | (n << 3)  # last?, RLE, size
        frame += struct.pack("<I", header)[:3] + b"\0"
    return bytes(frame)


def build(root):
    """Every broken store, as ErrorCases."""
    warnings.simplefilter("ignore")
    rng = np.random.default_rng(SEED)
    cases = []

    def damaged(name, fmt, codec, how, shards=None, index=(0, 0, 0), out="out.raw"):
        path = root / f"{name}.zarr"
        hand_made(path, fmt, "uint16", codec, shards=shards, levels=1)
        f = chunk_file(path / "0", index, fmt)
        data = f.read_bytes()
        what = f"{len(data)}-byte {'shard' if shards else 'chunk'} {index}"
        bomb = False
        if how == "random":
            f.write_bytes(rng.integers(0, 256, len(data), dtype=np.uint8).tobytes())
        elif how == "truncated":
            f.write_bytes(data[: len(data) // 2])
        elif how == "empty":
            f.write_bytes(b"")
        elif how == "gzip-bomb":
            f.write_bytes(gzip_bomb(BOMB))
            what, bomb = f"a chunk of {f.stat().st_size} bytes inflating to {BOMB // MIB} MiB", True
        elif how.startswith("zstd-bomb"):
            declare = how.endswith("sized")
            f.write_bytes(zstd_rle_frame(BOMB, declare))
            what = (f"a zstd frame of {f.stat().st_size} bytes decoding to {BOMB // MIB} MiB, "
                    f"{'its size in the header' if declare else 'no size in the header'}")
            bomb = True
        elif how == "blosc-claims":
            # The header's decoded size (bytes 4-7) says 2 GiB; the rest is the real chunk.
            f.write_bytes(data[:4] + struct.pack("<I", 0x7FFF0000) + data[8:])
            what, bomb = f"a blosc chunk whose header says 2 GiB decoded ({len(data)} bytes)", True
        cases.append(ErrorCase(name, path, note=what, out=out, zarr_python=not bomb))

    for fmt in (2, 3):
        for codec in ("gzip", "zstd", "blosc"):
            for how in ("random", "truncated"):
                damaged(f"v{fmt}-{codec}-chunk-{how}", fmt, codec, how)
        damaged(f"v{fmt}-zstd-chunk-empty", fmt, "zstd", "empty")
        damaged(f"v{fmt}-uncompressed-chunk-truncated", fmt, "none", "truncated")
    damaged("v3-shard-random", 3, "zstd", "random", shards=SHARDS)
    damaged("v3-shard-truncated", 3, "gzip", "truncated", shards=SHARDS)
    # Decompression bombs: refused within the memory limit.
    damaged("v2-gzip-bomb", 2, "gzip", "gzip-bomb")
    damaged("v3-gzip-bomb", 3, "gzip", "gzip-bomb")
    damaged("v3-zstd-bomb-sized", 3, "zstd", "zstd-bomb-sized")
    damaged("v3-zstd-bomb-unsized", 3, "zstd", "zstd-bomb-unsized")
    damaged("v2-zstd-bomb-unsized", 2, "zstd", "zstd-bomb-unsized")
    damaged("v3-blosc-claims-2GiB", 3, "blosc", "blosc-claims")
    # Converting to a pyramid: the last chunk is bad, so the writer fails part way; no
    # out.ome.zarr (nor its folder in the making) may be left.
    damaged("v3-zstd-last-chunk-random-to-ome-zarr", 3, "zstd", "random", index=(2, 1, 2),
            out="out.ome.zarr")
    damaged("v3-sharded-last-shard-truncated-to-ome-zarr", 3, "gzip", "truncated",
            shards=SHARDS, index=(1, 0, 1), out="out.ome.zarr")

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
        cases.append(ErrorCase(f"NGFF {ngff} scale with 2 values for 3 axes", path))
        bad_t = [ct[0], {"type": "translation", "translation": [1.0, 2.0, 3.0, 4.0]}]
        path = metadata(f"ngff{ngff}-translation-4-values", fmt,
                        [{"path": "0", "coordinateTransformations": bad_t}], {"0": u16})
        cases.append(ErrorCase(f"NGFF {ngff} translation with 4 values for 3 axes", path))
    two = level_transforms(2)
    path = metadata("level0-2d", 3, [{"path": "0", "coordinateTransformations": two[0]}],
                    {"0": u16[0]})
    cases.append(ErrorCase("level 0 array 2D, metadata z, y, x", path))
    path = metadata("level1-4d", 3,
                    [{"path": str(k), "coordinateTransformations": two[k]} for k in (0, 1)],
                    {"0": u16, "1": u16[None, ::2, ::2, ::2].copy()})
    cases.append(ErrorCase("level 1 array 4D, metadata z, y, x", path, ["--level", "1"]))
    path = metadata("level1-missing", 3,
                    [{"path": str(k), "coordinateTransformations": two[k]} for k in (0, 1)],
                    {"0": u16})
    cases.append(ErrorCase("level 1's array missing", path, ["--level", "1"]))
    path = metadata("two-levels", 3,
                    [{"path": str(k), "coordinateTransformations": two[k]} for k in (0, 1)],
                    {"0": u16, "1": u16[::2, ::2, ::2].copy()})
    cases.append(ErrorCase("--level 2 of a 2-level store", path, ["--level", "2"]))
    axes5 = [{"name": "t", "type": "time"}, {"name": "c", "type": "channel"}] + space_axes()
    ct5 = [[{"type": "scale", "scale": [1.0, 1.0] + t[0]["scale"]},
            {"type": "translation", "translation": [0.0, 0.0] + t[1]["translation"]}]
           for t in level_transforms(1)]
    path = metadata("tczyx", 3, [{"path": "0", "coordinateTransformations": ct5[0]}],
                    {"0": volume("uint16", (2, 3) + SHAPE)}, axes=axes5)
    cases.append(ErrorCase("--channel 3 of 3 channels", path, ["--channel", "3"]))
    cases.append(ErrorCase("--frame 2 of 2 frames", path, ["--frame", "2"]))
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
    out = work / case.out
    shutil.rmtree(out, ignore_errors=True) if out.is_dir() else out.unlink(missing_ok=True)
    before = set(work.iterdir())
    args = ["convert", case.path, out, *case.extra]
    if case.out.endswith(".ome.zarr"):
        args += ["--chunk", "8"]
    r = voxcast.run(*args)
    problems = []
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    if r.crashed():
        problems.append(r.why())
    elif r.code != 2:
        problems.append(f"exit {r.code}, expected 2" + (f": {lines[0][:200]}" if lines else ""))
    if "panicked" not in r.stderr and len(lines) != 1:
        problems.append(f"{len(lines)} lines on stderr, expected 1: {lines[:3]}")
    left = sorted(p.name for p in set(work.iterdir()) - before - {work / "stdout", work / "stderr"})
    if left:
        problems.append(f"left {', '.join(left)} behind")
        for p in left:
            shutil.rmtree(work / p, ignore_errors=True)
            (work / p).unlink(missing_ok=True)
    said = lines[0].replace(f"{case.path.parent}/", "")[:240] if lines else ""
    detail = f"exit {r.code}: {said}"
    if case.note:  # what was damaged; and does zarr-python see it too?
        zp = zarr_python_fails(case.path) if case.zarr_python else None
        seen = f"; zarr-python: {zp or 'reads it without error'}" if case.zarr_python else ""
        detail += f" [{case.note}{seen}]"
    return problems, detail
