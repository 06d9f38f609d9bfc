#!/usr/bin/env bash
# The Python package (crates/voxcast-py) built and tested as a user installs it: a fresh venv,
# `pip install ./crates/voxcast-py` (maturin from PyPI in pip's isolated build, cargo for the
# rest), then the pytest suite (crates/voxcast-py/tests) against the CLI binary given.
#   scripts/python/run.sh [VOXCAST_BINARY]   (default target/debug/voxcast)
# CI builds the extension with the dev profile (MATURIN_PEP517_ARGS), so that it reuses the
# test build's artifacts in target/ instead of a second, release build of the whole library;
# the dev profile optimises the render crates (Cargo.toml), so the renders are as fast. A user's
# `pip install` builds release. The test dependencies are pinned; nibabel, SimpleITK and
# matplotlib are there for the interop tests (the package itself needs only numpy).
# Where no venv can be made it is skipped with a notice, unless CI=true.
set -euo pipefail
start=$(date +%s.%N)
cd "$(dirname "$0")/../.."
binary=${1:-target/debug/voxcast}
cache=${VOXCAST_PEER_CACHE:-$HOME/.cache/voxcast-peer}/python-package
since() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }
what="python package"
rm -rf "$cache/venv"
# shellcheck source=../lib/venv.sh
. scripts/lib/venv.sh
packages=(
  numpy==2.4.6 pytest==9.2.0 iniconfig==2.3.1 packaging==26.4 pluggy==1.7.0 Pygments==2.21.0
  nibabel==5.5.0 importlib_resources==7.1.0 typing_extensions==4.16.0 simpleitk==2.5.8
  matplotlib==3.11.2 contourpy==1.3.3 cycler==0.12.1 fonttools==4.69.1 kiwisolver==1.5.1
  pillow==13.0.0 pyparsing==3.3.4 python-dateutil==4.0.0
)
t=$(date +%s.%N)
"${pip[@]}" install --no-deps "${packages[@]}" >/dev/null 2>&1 || skip "cannot install ${packages[*]}"
echo "python package: ${#packages[@]} pinned test packages ready in $(since "$t") s"
t=$(date +%s.%N)
# maturin pinned too: PIP_CONSTRAINT reaches the pip that fills the isolated build env.
echo "maturin==1.16.0" > "$cache/build-constraints.txt"
PIP_CONSTRAINT="$cache/build-constraints.txt" MATURIN_PEP517_ARGS="--profile dev" \
  "${pip[@]}" install ./crates/voxcast-py
echo "python package: pip install ./crates/voxcast-py (dev profile) in $(since "$t") s"
t=$(date +%s.%N)
"$python" -c 'import time; t = time.perf_counter(); import voxcast; print(f"python package: import voxcast {1000 * (time.perf_counter() - t):.0f} ms")'
VOXCAST_BIN="$binary" "$python" -B -m pytest -q -p no:cacheprovider crates/voxcast-py/tests
echo "python package: wall time $(since "$start") s (venv and build included)"
