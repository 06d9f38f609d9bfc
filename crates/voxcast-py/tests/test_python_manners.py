"""The GIL is released while rendering; Ctrl-C stops a long render; images show themselves."""

import _thread
import signal
import struct
import threading
import time

import numpy as np
import pytest

import voxcast


@pytest.fixture(scope="module")
def slow():
    """A render that takes a while: a small step on a 96³ volume, 320²."""
    volume = voxcast.open("phantom:marschner-lobb:96")
    return voxcast.Renderer(volume, step=0.02, size=320, shading=True, ert=1.0, threads=1)


def test_another_thread_runs_during_a_render(slow):
    counts = []
    stop = threading.Event()

    def count():
        n = 0
        while not stop.is_set():
            n += 1
        counts.append(n)

    t = threading.Thread(target=count)
    t.start()
    start = time.perf_counter()
    slow.render()
    elapsed = time.perf_counter() - start
    stop.set()
    t.join()
    # With the GIL held the other thread would barely count (it would get the GIL only
    # between bytecodes of this one, which is blocked in the render).
    print(f"render {elapsed:.2f} s; the other thread counted to {counts[0]}")
    assert elapsed > 0.2
    assert counts[0] > 100_000


def test_ctrl_c_stops_a_long_render(slow):
    full_start = time.perf_counter()
    slow.render()
    full = time.perf_counter() - full_start
    # Ctrl-C at 0.1 s, and once more at 0.5 s only if the first has not been handled yet:
    # one CI run on a loaded machine saw the render finish without an interrupt (not
    # reproduced since). A second interrupt after the first was handled would be raised
    # outside pytest.raises, so the handler records that it ran.
    handled = threading.Event()

    def on_interrupt(signum, frame):
        handled.set()
        raise KeyboardInterrupt

    def again():
        if not handled.is_set():
            _thread.interrupt_main()

    previous = signal.signal(signal.SIGINT, on_interrupt)
    timers = [threading.Timer(0.1, _thread.interrupt_main), threading.Timer(0.5, again)]
    start = time.perf_counter()
    for timer in timers:
        timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            slow.render()
    finally:
        timers[1].cancel()
        signal.signal(signal.SIGINT, previous)
    stopped = time.perf_counter() - start
    print(f"a full render {full:.2f} s; interrupted after 0.1 s, stopped at {stopped:.2f} s")
    assert stopped < max(0.6 * full, 0.5)
    # The renderer is still usable afterwards.
    assert slow.render(step=0.5, size=32).shape == (32, 32, 4)


def _png_size(data):
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])
    return width, height


def test_an_image_is_an_array_that_shows_itself():
    image = voxcast.render(voxcast.open("phantom:sphere:24"), size=(40, 30))
    assert isinstance(image, np.ndarray) and isinstance(image, voxcast.Image)
    assert type(np.asarray(image)) is np.ndarray
    png = image._repr_png_()
    assert _png_size(png) == (40, 30)
    assert png == image.to_png()
    # Slices are arrays; those that are not images do not pretend to be.
    assert image[..., :3]._repr_png_() is None
    assert isinstance(image[5:10], voxcast.Image) and _png_size(image[5:10]._repr_png_()) == (40, 5)
    transparent = voxcast.render(voxcast.open("phantom:sphere:24"), size=8, background="transparent")
    assert transparent.transparent
    assert transparent.to_png()[25] == 6  # colour type RGBA
    assert image.to_png()[25] == 2  # RGB


def test_orbit_frames_equal_single_renders_and_animate(tmp_path):
    volume = voxcast.open("phantom:shepp-logan:32")
    renderer = voxcast.Renderer(volume, size=32, shading=True)
    frames = renderer.orbit(4, path=tmp_path / "orbit.png", delay_ms=50)
    assert len(frames) == 4
    for i, frame in enumerate(frames):
        assert frame.to_png() == voxcast.render(volume, size=32, shading=True, azimuth=90 * i).to_png()
    apng = (tmp_path / "orbit.png").read_bytes()
    actl = apng.index(b"acTL")
    assert struct.unpack(">II", apng[actl + 4: actl + 12]) == (4, 0)  # 4 frames, looping
    voxcast.orbit(volume, 3, size=24, path=tmp_path / "orbit.gif")
    gif = (tmp_path / "orbit.gif").read_bytes()
    assert gif.startswith(b"GIF89a") and gif.count(b"\x21\xf9\x04") == 3  # a control block per frame
    with pytest.raises(ValueError, match="azimuth"):
        renderer.orbit(3, azimuth=4)
    with pytest.raises(ValueError, match=".gif or .png"):
        voxcast.orbit(volume, 2, size=8, path=tmp_path / "orbit.mp4")
