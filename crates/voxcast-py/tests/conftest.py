"""Shared fixtures: the CLI binary to compare against, the shared datasets, small volumes."""

import os
import pathlib
import subprocess

import numpy as np
import pytest

import voxcast

REPO = pathlib.Path(__file__).resolve().parents[3]


def _missing(what):
    """Skip, or fail under CI=true (where everything the tests need is installed)."""
    if os.environ.get("CI") == "true":
        pytest.fail(f"{what} is missing (CI=true: failing)")
    pytest.skip(f"{what} is missing")


@pytest.fixture(scope="session")
def cli():
    """`voxcast` (the CLI): $VOXCAST_BIN, else target/debug or target/release."""
    for candidate in (os.environ.get("VOXCAST_BIN"), REPO / "target/debug/voxcast", REPO / "target/release/voxcast"):
        if candidate and pathlib.Path(candidate).is_file():
            path = str(candidate)

            def run(*args):
                done = subprocess.run([path, *map(str, args)], capture_output=True, text=True)
                assert done.returncode == 0, f"voxcast {' '.join(map(str, args))}: {done.stderr}"
                return done

            return run
    _missing("the voxcast binary (cargo build -p voxcast-cli, or VOXCAST_BIN)")


@pytest.fixture(scope="session")
def data_dir():
    """The shared datasets ($VOXCAST_DATA, default ../shared/data beside the repository)."""
    path = pathlib.Path(os.environ.get("VOXCAST_DATA", REPO.parent / "shared" / "data"))
    if not path.is_dir():
        _missing(f"the shared datasets ({path})")
    return path


@pytest.fixture(scope="session")
def shepp():
    """Shepp–Logan 48³ as a float32 (z, y, x) array (the library's phantom)."""
    return np.ascontiguousarray(voxcast.open("phantom:shepp-logan:48").array)


def write_raw(tmp_path, array, name="v.raw"):
    """`array` (z, y, x) as a raw file and the CLI flags that read it."""
    path = tmp_path / name
    array.tofile(path)
    kind = {"uint8": "u8", "uint16": "u16", "int16": "i16", "float32": "f32"}[array.dtype.name]
    nz, ny, nx = array.shape
    return [path, "--dims", f"{nx},{ny},{nz}", "--type", kind]
