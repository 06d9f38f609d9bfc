"""Issue 24: a frame's work is known before it renders (the library's estimate), and a very
long frame warns first."""

import warnings

import numpy as np
import pytest

import voxcast


@pytest.fixture(scope="module")
def volume():
    # 65³ voxels of unit spacing: the diagonal is 64·√3 = 110.85 voxels.
    return voxcast.Volume((np.arange(65**3) % 251).astype(np.uint8).reshape(65, 65, 65))


def test_the_work_of_a_frame_is_rays_times_the_diagonal_over_the_step(volume):
    # 221.7 steps of 0.5: 221 steps and the first sample.
    assert voxcast.work(volume, size=(10, 20)) == {"rays": 200, "samples_per_ray": 222, "samples": 44400}
    assert voxcast.Renderer(volume, step=1.0).work(size=(10, 20))["samples_per_ray"] == 111
    with pytest.raises(ValueError):
        voxcast.work(volume, step=-1)


def test_a_very_long_frame_warns_before_it_renders(volume):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        voxcast.render(volume, size=16)
        # As an error, the warning stops the frame before it starts.
        with pytest.raises(UserWarning, match="this frame may take a long time: up to 4096x4096 rays"):
            voxcast.render(volume, size=(4096, 4096), step=0.01)
