"""voxcast.render(array, …) gives the PNG `voxcast render` gives for the same data written to
raw, byte for byte: the same scene, the same library, the same encoder."""

import numpy as np
import pytest

import voxcast
from conftest import write_raw

# (keywords, the CLI's flags): every family of options, each scene small.
SCENES = [
    ({}, []),
    ({"shading": True, "azimuth": 30, "elevation": 20, "preset": "viridis"},
     ["--shading", "on", "--azimuth", "30", "--elevation", "20", "--preset", "viridis"]),
    ({"mode": "mip", "view": "-y"}, ["--mode", "mip", "--view", "-y"]),
    ({"mode": "maximum", "jitter": True, "azimuth": 45}, ["--mode", "mip", "--jitter", "--azimuth", "45"]),
    ({"mode": "average", "projection": "perspective", "zoom": 1.5},
     ["--mode", "average", "--projection", "perspective", "--zoom", "1.5"]),
    ({"mode": "lmip", "lmip_threshold": 0.3}, ["--mode", "lmip", "--lmip-threshold", "0.3"]),
    ({"mode": "iso", "iso": [(0.25, (1, 0, 0), 0.5), 0.9]},
     ["--mode", "iso", "--iso", "0.25:#ff0000:0.5", "--iso", "0.9"]),
    ({"mode": "slice", "slice_normal": (0, 1, 0)}, ["--mode", "slice", "--slice-normal", "0,1,0"]),
    ({"crop": (4, 40, 0, 47, 10, 30), "clip_planes": [(24, 24, 24, 1, 0, 0)], "background": "transparent"},
     ["--crop", "4,40,0,47,10,30", "--clip-plane", "24,24,24,1,0,0", "--background", "transparent"]),
    ({"strategy": "shear-warp", "azimuth": 20}, ["--strategy", "shear-warp", "--azimuth", "20"]),
    ({"traversal": "dda", "step": 0.8, "ert": 0.9, "filter": "nearest"},
     ["--traversal", "dda", "--step", "0.8", "--ert", "0.9", "--filter", "nearest"]),
    ({"cmap": "hot", "opacity": "linear"}, None),  # the TF file written below
]


@pytest.mark.parametrize("options,flags", SCENES, ids=[str(i) for i in range(len(SCENES))])
def test_render_equals_the_cli(tmp_path, cli, shepp, options, flags):
    size = {"size": (72, 60)}
    raw = write_raw(tmp_path, shepp)
    if flags is None:
        tf = voxcast.TransferFunction.from_cmap(options["cmap"], options["opacity"])
        tf.save(tmp_path / "tf.json")
        flags = ["--tf", tmp_path / "tf.json"]
    out = tmp_path / "cli.png"
    cli("render", *raw, *flags, "--size", "72x60", "-o", out)
    image = voxcast.render(shepp, **options, **size)
    assert image.shape == (60, 72, 4) and image.dtype == np.uint8
    assert image.to_png() == out.read_bytes()
    image.save(tmp_path / "py.png")
    assert (tmp_path / "py.png").read_bytes() == out.read_bytes()


@pytest.mark.parametrize("dtype", ["uint8", "uint16", "int16"])
def test_every_native_type_equals_the_cli(tmp_path, cli, dtype):
    kind = "u8" if dtype == "uint8" else "u16"
    array = np.ascontiguousarray(voxcast.open(f"phantom:marschner-lobb:40:{kind}").array)
    if dtype == "int16":
        array = (array.astype(np.int32) - 20000).astype(np.int16)
    assert array.dtype == dtype
    raw = write_raw(tmp_path, array)
    cli("render", *raw, "--shading", "on", "--azimuth", "10", "--size", "64x64", "-o", tmp_path / "cli.png")
    image = voxcast.render(array, shading=True, azimuth=10, size=64)
    assert image.to_png() == (tmp_path / "cli.png").read_bytes()


def test_precomputed_gradients_equal_the_cli(tmp_path, cli, shepp):
    raw = write_raw(tmp_path, shepp)
    flags = ["--shading", "on", "--gradients", "precomputed", "--azimuth", "20", "--size", "64x64"]
    cli("render", *raw, *flags, "-o", tmp_path / "cli.png")
    image = voxcast.render(shepp, shading=True, gradients="precomputed", azimuth=20, size=64)
    assert image.to_png() == (tmp_path / "cli.png").read_bytes()
    fly = voxcast.render(shepp, shading=True, azimuth=20, size=64)
    assert fly.to_png() != image.to_png()


def test_spacing_and_axes_xyz_equal_the_cli(tmp_path, cli, shepp):
    """A (x, y, z) Fortran-ordered array with spacing per axis: read in place, the same frame
    as the raw file with --spacing."""
    raw = write_raw(tmp_path, shepp)
    cli("render", *raw, "--spacing", "1,1.5,2", "--elevation", "30", "--size", "64x64", "-o", tmp_path / "cli.png")
    xyz = shepp.T  # Fortran order, no copy
    volume = voxcast.Volume(xyz, spacing=(1, 1.5, 2), axes="xyz")
    assert not volume.copied and np.shares_memory(volume.array, shepp)
    zyx = voxcast.Volume(shepp, spacing=(2, 1.5, 1))
    for v in (volume, zyx):
        assert voxcast.render(v, elevation=30, size=(64, 64)).to_png() == (tmp_path / "cli.png").read_bytes()


def test_float_images_quantize_as_the_cli(tmp_path, cli, shepp):
    raw = write_raw(tmp_path, shepp)
    cli("render", *raw, "--size", "50x40", "--depth", "16", "-o", tmp_path / "cli16.png")
    image = voxcast.render(shepp, size=(50, 40), dtype="float32")
    assert image.dtype == np.float32
    assert image.to_png(depth=16) == (tmp_path / "cli16.png").read_bytes()
    assert image.to_png() == voxcast.render(shepp, size=(50, 40)).to_png()
