"""Transfer functions from points, files, presets and colormap names."""

import json

import numpy as np
import pytest

import voxcast


@pytest.fixture(scope="module")
def volume():
    return voxcast.open("phantom:shepp-logan:32")


def test_a_preset_object_equals_the_preset_name(volume):
    tf = voxcast.TransferFunction.from_preset("hot")
    assert voxcast.render(volume, tf=tf, size=32).to_png() == voxcast.render(volume, preset="hot", size=32).to_png()


def test_points_dict_and_file_agree(tmp_path, volume):
    points = dict(color=[(0, 0, 0, 0), (1, 1, 0.5, 0.2)], opacity=[(0, 0), (0.2, 0), (1, 0.3)])
    tf = voxcast.TransferFunction(**points)
    tf.save(tmp_path / "tf.json")
    doc = {"color": [list(p) for p in points["color"]], "opacity": [list(p) for p in points["opacity"]]}
    a = voxcast.render(volume, tf=tf, size=32).to_png()
    assert voxcast.render(volume, tf=tmp_path / "tf.json", size=32).to_png() == a
    assert voxcast.render(volume, tf=doc, size=32).to_png() == a
    assert voxcast.render(volume, tf=voxcast.TransferFunction.from_file(tmp_path / "tf.json"), size=32).to_png() == a


def test_a_paraview_colormap_file_is_read(tmp_path, volume):
    paraview = [{"Name": "two", "ColorSpace": "RGB", "RGBPoints": [0, 0, 0, 1, 1, 1, 1, 0],
                 "Points": [0, 0, 0.5, 0, 1, 0.2, 0.5, 0]}]
    (tmp_path / "pv.json").write_text(json.dumps(paraview))
    image = voxcast.render(volume, tf=tmp_path / "pv.json", size=32)
    assert image[..., 2].max() > 0  # blue at the low end, yellow at the high end


def test_cmap_names_need_no_matplotlib_and_match_it(volume):
    for name in ("viridis", "grey", "gray_r", "inferno", "coolwarm"):
        image = voxcast.render(volume, cmap=name, opacity="sigmoid", size=24)
        assert image[..., :3].max() > 0, name
    try:
        import matplotlib
    except ImportError:
        return
    from voxcast._transfer import colormap_colors

    for name in ("viridis", "magma", "Blues", "twilight"):
        ours = np.array([c[1:] for c in colormap_colors(name)])
        xs = np.array([c[0] for c in colormap_colors(name)])
        theirs = matplotlib.colormaps[name](np.linspace(0.5 / 256, 1 - 0.5 / 256, 256))[:, :3]
        interp = np.stack([np.interp(np.linspace(0.5 / 256, 1 - 0.5 / 256, 256), xs, ours[:, c]) for c in range(3)], 1)
        assert np.abs(interp - theirs).max() < 0.02, name
    # A name only matplotlib knows, and a Colormap object.
    assert voxcast.render(volume, cmap="cubehelix", size=16).shape == (16, 16, 4)
    assert voxcast.render(volume, cmap=matplotlib.colormaps["PiYG"], size=16).shape == (16, 16, 4)


def test_opacity_forms():
    from voxcast._transfer import opacity_points

    assert opacity_points("linear") == [(0.0, 0.0), (1.0, 1.0)]
    assert opacity_points("linear_r") == [(0.0, 1.0), (1.0, 0.0)]
    sig = opacity_points("sigmoid")
    assert sig[0] == (0.0, 0.0) and sig[-1][1] == pytest.approx(1.0) and sig[16][1] == pytest.approx(0.5)
    assert opacity_points(0.3) == [(0.0, 0.3), (1.0, 0.3)]
    assert opacity_points([0, 0.5, 1]) == [(0.0, 0.0), (0.5, 0.5), (1.0, 1.0)]
    geom = [y for _, y in opacity_points("geom")]
    assert geom[0] == 0 and geom[-1] == pytest.approx(1) and all(a <= b for a, b in zip(geom, geom[1:]))


def test_a_hounsfield_preset_on_data_that_is_not_hu_warns(volume):
    """The CLI's warning, as a Python warning; ct-skin:relative fits the data and does not."""
    with pytest.warns(UserWarning, match="preset=ct-skin is in Hounsfield units"):
        voxcast.render(volume, preset="ct-skin", size=16)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        relative = voxcast.render(volume, tf=voxcast.TransferFunction.from_preset("ct-skin:relative"), size=32)
        voxcast.render(volume, preset="mri", size=16)
    assert relative[..., :3].std() > 0
    with pytest.raises(ValueError, match="NAME:relative"):
        voxcast.TransferFunction.from_preset("ct-skin:absolute")
