"""Other volume-producing code: nibabel and SimpleITK images keep their geometry, and agree
with voxcast.open of the same file (the shared datasets); a DICOM folder opens as a series."""

import numpy as np
import pytest

import voxcast


def _same_volume(a, b):
    ia, ib = a.info(), b.info()
    assert ia["dims"] == ib["dims"]
    for key in ("spacing", "origin"):
        assert np.allclose(ia[key], ib[key], atol=1e-5), key
    assert np.allclose(ia["direction"], ib["direction"], atol=1e-6)
    assert ia["space"] == ib["space"] and ia["orientation"] == ib["orientation"]
    zyx = [v.array if v.axes == "zyx" else v.array.T for v in (a, b)]
    assert np.array_equal(np.asarray(zyx[0], np.float64), np.asarray(zyx[1], np.float64))


@pytest.mark.parametrize("name", ["avg152-nifti/avg152T1_RL_nifti.nii.gz", "ct-abdomen-nifti/example_ct.nii.gz"])
def test_from_nibabel_equals_open(data_dir, name):
    nib = pytest.importorskip("nibabel") if not _ci() else __import__("nibabel")
    path = data_dir / name
    ours = voxcast.open(path)
    theirs = voxcast.Volume.from_nibabel(nib.load(path))
    _same_volume(theirs, ours)
    assert theirs.axes == "xyz" and theirs.shape == nib.load(path).shape[:3]
    assert voxcast.render(theirs, size=48, azimuth=30).to_png() == voxcast.render(ours, size=48, azimuth=30).to_png()


# (Not frogtissue: its header understates CompressedDataSize, and ITK stops there.)
@pytest.mark.parametrize("name", ["headmr-mhd/HeadMRVolume.mhd", "brain-mri-nrrd/brain1_image.nrrd"])
def test_from_simpleitk_equals_open(data_dir, name):
    sitk = pytest.importorskip("SimpleITK") if not _ci() else __import__("SimpleITK")
    path = data_dir / name
    ours = voxcast.open(path)
    theirs = voxcast.Volume.from_simpleitk(sitk.ReadImage(str(path)))
    _same_volume(theirs, ours)
    assert voxcast.render(theirs, size=48, mode="mip").to_png() == voxcast.render(ours, size=48, mode="mip").to_png()


def test_a_dicom_folder_opens_as_a_series(data_dir):
    volume = voxcast.open(data_dir / "dicom-mr-t1-brain")
    assert volume.format and "DICOM" in volume.format
    assert volume.info()["dims"] == [256, 256, 35]
    assert volume.space == "LPS" and volume.orientation
    assert volume.array.shape == (35, 256, 256)


def _ci():
    import os

    return os.environ.get("CI") == "true"
