"""Arrays in: read in place where the dtype is native (the buffer shared, not copied), else
copied or converted by the stated rule; bad arrays refused with a clear ValueError."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import voxcast


def test_a_native_array_is_read_in_place(shepp):
    volume = voxcast.Volume(shepp)
    assert not volume.copied
    assert volume.array is shepp
    assert volume.info()["shares_array"]
    assert volume.shape == shepp.shape and volume.dtype == np.float32


def test_the_buffer_is_shared_so_writes_show_through(shepp):
    """Documented: the volume reads the array's memory; a change made after Volume(...) is
    seen by the next render (the value range is the one computed at construction)."""
    array = shepp.copy()
    volume = voxcast.Volume(array)
    before = voxcast.render(volume, mode="mip", view="z")
    array[:, :, : array.shape[2] // 2] = 0
    after = voxcast.render(volume, mode="mip", view="z")
    assert not np.array_equal(before, after)
    assert np.all(after[:, : array.shape[2] // 2, :3] == 0)
    assert voxcast.render(voxcast.Volume(array), mode="mip", view="z").to_png() == after.to_png()


_PEAK_SCRIPT = textwrap.dedent(
    """
    import resource, sys, numpy as np, voxcast
    peak = lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    # Warm up: the extension's code pages and the worker threads become resident on a first
    # render of anything; what follows measures what this array's render adds.
    voxcast.render(np.ones((8, 8, 8), np.uint8), size=(256, 256), shading=True)
    # Filled slice by slice, so that nothing transient raises the peak beyond the array.
    n = 256
    array = np.empty((n, n, n), np.uint8, order="F" if sys.argv[1] == "fortran" else "C")
    y, x = np.mgrid[0:n, 0:n]
    for z in range(n):
        r2 = (x - n / 2) ** 2 + (y - n / 2) ** 2 + (z - n / 2) ** 2
        array[z] = np.where(r2 < (0.4 * n) ** 2, 200, 0)
    del x, y, r2
    before = peak()
    volume = voxcast.Volume(array)
    image = voxcast.render(volume, size=(256, 256), shading=True)
    print(peak() - before, array.nbytes // 1024, int(volume.copied))
    """
)


def _peak_growth(order):
    out = subprocess.run([sys.executable, "-c", _PEAK_SCRIPT, order], capture_output=True, text=True, check=True)
    grown, array_kib, copied = map(int, out.stdout.split())
    return grown, array_kib, bool(copied)


def test_peak_memory_grows_far_less_than_the_array():
    """A 256³ uint8 array (16 MiB) renders without a copy of its voxels: the peak resident
    memory of a fresh Python process (ru_maxrss, from the OS) grows by less than three
    quarters of the array (measured: 9.9 MiB). What it grows by is the library's skip
    structures, which the CLI builds too (the packet kernel's value ranges per 4³ block at
    three margins, 24 bytes per block: 6 MiB here; the frame's visibility tables, 0.8 MiB)
    and the frame's buffers. The same render of a Fortran-ordered array, which must be
    copied, grows by three quarters of the array more: the bound tells a copy from none."""
    grown, array_kib, copied = _peak_growth("c")
    print(f"in place: peak RSS grew {grown} KiB for a {array_kib} KiB array")
    assert not copied
    assert grown < array_kib * 3 // 4, f"peak RSS grew {grown} KiB for a {array_kib} KiB array"
    grown_copy, _, copied = _peak_growth("fortran")
    print(f"copied: peak RSS grew {grown_copy} KiB")
    assert copied and grown_copy > grown + array_kib * 3 // 4


def test_fortran_and_strided_arrays_are_copied_or_refused(shepp):
    fortran = np.asfortranarray(shepp)
    volume = voxcast.Volume(fortran)
    assert volume.copied and not np.shares_memory(volume.array, fortran)
    assert voxcast.render(volume).to_png() == voxcast.render(shepp).to_png()
    strided = shepp[:, ::2, :]
    assert voxcast.Volume(strided).copied
    with pytest.raises(ValueError, match="copy=False"):
        voxcast.Volume(fortran, copy=False)
    with pytest.raises(ValueError, match="copy=False"):
        voxcast.Volume(strided, copy=False)
    # A Fortran-ordered (x, y, z) array is a (z, y, x) C-ordered one: no copy.
    assert not voxcast.Volume(shepp.T, axes="xyz", copy=False).copied
    with pytest.raises(ValueError, match="copy=False"):
        voxcast.Volume(fortran.T, axes="xyz", copy=False)


def test_other_dtypes_follow_the_readers_rule():
    ramp = np.arange(4 * 5 * 6).reshape(4, 5, 6)
    cases = {
        "int8": ("uint8", ramp.astype(np.int8) % 100),  # all in 0..=255: u8
        "int32": ("int16", ramp.astype(np.int32) - 1000),  # fits i16
        "uint32": ("uint16", ramp.astype(np.uint32) * 500),  # fits u16
        "int64": ("float32", ramp.astype(np.int64) * 100000),  # fits no 16-bit type
        "float64": ("float32", ramp.astype(np.float64) / 7),
    }
    for name, (want, array) in cases.items():
        volume = voxcast.Volume(array)
        assert volume.copied, name
        assert volume.dtype == want, name
        assert np.array_equal(volume.array, array.astype(want)), name
        with pytest.raises(ValueError, match="copy=False"):
            voxcast.Volume(array, copy=False)
    assert voxcast.Volume(ramp < 50).dtype == np.uint8  # bool: 0/1 as uint8, no copy
    assert not voxcast.Volume(ramp < 50).copied
    assert voxcast.Volume(ramp.astype(np.float16)).dtype == np.float32
    big_endian = ramp.astype(">u2")
    v = voxcast.Volume(big_endian)
    assert v.copied and v.dtype == np.uint16 and np.array_equal(v.array, ramp)


@pytest.mark.parametrize(
    "array,message",
    [
        (np.zeros((4, 4), np.uint8), "3D array"),
        (np.zeros((2, 2, 2, 2), np.uint8), "3D array"),
        (np.zeros((0, 4, 4), np.uint8), "empty"),
        (np.zeros((4, 4, 4), np.complex64), "dtype complex64"),
        (np.array([[["a"]]]), "dtype <U1"),
        (np.full((4, 4, 4), np.nan, np.float32), "no finite value"),
        (np.full((4, 4, 4), np.inf, np.float64), "no finite value"),
    ],
)
def test_bad_arrays_are_value_errors(array, message):
    with pytest.raises(ValueError, match=message):
        voxcast.Volume(array)


def test_absurd_sizes_are_refused_without_allocating():
    huge = np.broadcast_to(np.uint8(1), (4096, 4096, 4096))  # 64 GiB, never allocated
    with pytest.raises(ValueError, match="over the limit"):
        voxcast.Volume(huge)
    converted = np.broadcast_to(np.int64(1), (2048, 2048, 1024))  # 2³² voxels to convert
    with pytest.raises(ValueError, match="over the limit"):
        voxcast.Volume(converted)
    too_many = np.broadcast_to(np.float32(1), (1 << 14, 1 << 14, 1 << 13))
    with pytest.raises(ValueError):
        voxcast.Volume(too_many)
    with pytest.raises(ValueError, match="16384"):
        voxcast.render(np.ones((4, 4, 4), np.uint8), size=(100000, 10))


def test_geometry_follows_the_array_axis_order(shepp):
    v = voxcast.Volume(shepp, spacing=(3, 2, 1), origin=(30, 20, 10))
    assert v.spacing == (3, 2, 1) and v.origin == (30, 20, 10)
    assert v.info()["spacing"] == [1, 2, 3] and v.info()["origin"] == [10, 20, 30]
    flip = np.diag([1.0, 1.0, -1.0])  # x (the last array axis) reversed
    d = voxcast.Volume(shepp, direction=flip).info()["direction"]
    assert d == [[-1, 0, 0], [0, 1, 0], [0, 0, 1]]
    with pytest.raises(ValueError, match="spacing"):
        voxcast.Volume(shepp, spacing=(1, 2))
    with pytest.raises(ValueError, match="positive"):
        voxcast.Volume(shepp, spacing=(1, 0, 1))
    with pytest.raises(ValueError, match="singular"):
        voxcast.Volume(shepp, direction=np.zeros((3, 3)))


def test_opened_volumes_give_a_read_only_view(tmp_path):
    v = voxcast.open("phantom:sphere:16:u16")
    a, b = v.array, v.array
    assert np.shares_memory(a, b) and not a.flags.writeable
    with pytest.raises(ValueError):
        a[0, 0, 0] = 1
    del v  # the view keeps the voxels alive
    assert int(a.max()) > 0


def test_read_only_arrays_are_read_in_place():
    array = np.arange(64, dtype=np.uint8).reshape(4, 4, 4)
    array.setflags(write=False)
    assert not voxcast.Volume(array).copied

