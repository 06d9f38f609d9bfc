"""Options: the CLI's, as keywords, with napari's and PyVista's names as aliases; every bad
one a Python exception with the library's message."""

import numpy as np
import pytest

import voxcast


@pytest.fixture(scope="module")
def volume():
    return voxcast.open("phantom:shepp-logan:32")


def test_aliases_mean_the_same(volume):
    same = [({"mode": "composite"}, {"mode": "dvr"}), ({"mode": "translucent"}, {}),
            ({"mode": "maximum"}, {"mode": "mip"}), ({"mode": "minimum"}, {"mode": "minip"}),
            ({"filter": "linear"}, {"filter": "trilinear"}), ({"shading": "on"}, {"shading": True}),
            ({"size": 40}, {"size": (40, 40)}), ({"size": "40x40"}, {"size": [40, 40]})]
    for a, b in same:
        assert voxcast.render(volume, size=40, **{k: v for k, v in a.items() if k != "size"}).to_png() == \
            voxcast.render(volume, size=40, **{k: v for k, v in b.items() if k != "size"}).to_png(), a
    assert voxcast.render(volume, size=a["size"]).shape == (40, 40, 4)


@pytest.mark.parametrize(
    "options,message",
    [
        ({"mode": "nope"}, "unknown mode 'nope'"),
        ({"mode": "additive"}, "no additive"),
        ({"lmip_threshold": 2}, "lmip_threshold applies to mode='lmip'"),
        ({"ambient": 0.3}, "shading=True"),
        ({"gradients": "precomputed"}, "gradients='precomputed' needs shading=True"),
        ({"gradient_budget": 10, "shading": True}, "gradient_budget needs gradients='auto'"),
        ({"gradients": "sometimes", "shading": True}, "on-the-fly, precomputed, auto"),
        ({"traversal": "dda", "strategy": "splat"}, "traversal applies to strategy='raycast'"),
        ({"view": "z", "azimuth": 10}, "cannot be combined with azimuth"),
        ({"step": -1}, "step"),
        ({"size": (0, 10)}, "size"),
        ({"crop": (1, 2, 3)}, "crop"),
        ({"preset": "nope"}, "unknown preset"),
        ({"preset": "hot", "cmap": "viridis"}, "give one"),
        ({"cmap": "no-such-map"}, "colormap 'no-such-map'"),
        ({"opacity": "wobbly"}, "opacity 'wobbly'"),
        ({"dtype": "float64"}, "dtype"),
        ({"threads": -2}, "threads"),
        ({"threads": 5000}, "threads=5000"),
        ({"background": "mauve"}, "background"),
        ({"tf": {"color": [[0, 1, 1, 1]]}}, "opacity"),
    ],
)
def test_bad_options_are_value_errors(volume, options, message):
    with pytest.raises(ValueError, match=message):
        voxcast.render(volume, **options)


def test_unknown_and_input_options(volume):
    with pytest.raises(voxcast.OptionError, match="did you mean step"):
        voxcast.render(volume, stepp=1)
    with pytest.raises(TypeError):
        voxcast.render(volume, colour="red")
    with pytest.raises(ValueError, match="voxcast.open"):
        voxcast.render(volume, dims=(1, 2, 3))
    with pytest.raises(voxcast.OptionError):
        voxcast.Renderer(volume, azimut=3)


def test_files_are_os_errors(tmp_path, volume):
    with pytest.raises(OSError, match="no-such"):
        voxcast.open(tmp_path / "no-such.nrrd")
    with pytest.raises(OSError):
        voxcast.render(volume, tf=tmp_path / "no-such-tf.json")
    with pytest.raises(OSError):
        voxcast.TransferFunction.from_file(tmp_path / "no-such-tf.json")
    bad = tmp_path / "bad.nrrd"
    bad.write_bytes(b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 100 100 100\nencoding: raw\n\n" + b"\0" * 10)
    with pytest.raises(OSError, match="bad.nrrd"):
        voxcast.open(bad)
    raw = tmp_path / "short.raw"
    raw.write_bytes(b"\0" * 100)
    with pytest.raises(OSError):
        voxcast.open(raw, dims=(10, 10, 10), type="u8")
    with pytest.raises(OSError):
        voxcast.render(volume).save(tmp_path / "no-such-dir" / "out.png")


def test_the_input_file_is_not_modified(tmp_path):
    raw = tmp_path / "v.raw"
    np.arange(512, dtype=np.uint16).tofile(raw)
    before = raw.read_bytes()
    v = voxcast.open(raw, dims=(8, 8, 8), type="u16")
    voxcast.render(v, size=16)
    assert raw.read_bytes() == before


def test_the_typed_options_are_the_accepted_ones():
    """RenderOptions (what editors complete) lists exactly the keywords render takes."""
    from voxcast import _render

    assert set(voxcast.RenderOptions.__annotations__) == set(_render._KEYS) | set(_render._OWN)
