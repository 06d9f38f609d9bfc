#!/usr/bin/env bash
# voxcast's OME-Zarr reader and writer against zarr-python 3.1.6 and ome-zarr-py 0.18.0
# (check.py): stores those write, voxcast reads (every level, channel and frame, byte for
# byte, with spacing and origin); pyramids voxcast writes, they read (2x block means,
# scales, translations, codecs); broken stores voxcast must refuse in one line (exit 2).
# Each voxcast run's own peak resident memory must stay under 256 MiB.
#   scripts/zarr-interop/run.sh [VOXCAST_BINARY [CHECK_OPTIONS]]   (default target/debug/voxcast)
# CHECK_OPTIONS go to check.py: --only read|write|error, --keep DIR, --python-only.
# The Python packages go into the venv peer-data uses ($VOXCAST_PEER_CACHE/venv, default
# ~/.cache/voxcast-peer/venv), every one pinned and installed without resolving (--no-deps),
# so nothing floats. Where they cannot be installed it is skipped with a notice, unless
# CI=true.
set -euo pipefail
start=$(date +%s.%N)
cd "$(dirname "$0")/../.."
binary=${1:-target/debug/voxcast}
cache=${VOXCAST_PEER_CACHE:-$HOME/.cache/voxcast-peer}
mkdir -p "$cache"
since() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }
what="zarr interop"
# shellcheck source=../lib/venv.sh
. scripts/lib/venv.sh
# zarr-python and ome-zarr-py with what they import for what check.py does (numpy,
# packaging and typing_extensions at peer-data's pins). `import ome_zarr` alone needs dask,
# pydantic (through ome-zarr-models), scipy and scikit-image (its scaler, imported at load),
# and RangeHTTPServer (ome_zarr.utils, used by the writer); fsspec, aiohttp, s3fs, requests,
# networkx, imageio and pillow are not imported on these paths and are left out.
packages=(
  numpy==2.4.6 packaging==26.4 typing_extensions==4.16.0
  zarr==3.1.6 numcodecs==0.16.6 donfig==0.8.1.post1 PyYAML==6.0.5 google-crc32c==1.9.1
  ome-zarr==0.18.0 ome-zarr-models==1.7 pydantic-zarr==0.9.2
  pydantic==2.12.5 pydantic_core==2.41.5 annotated-types==0.8.0 typing-inspection==0.4.5
  dask==2026.11.0 toolz==1.2.0 cloudpickle==3.1.3 importlib_metadata==10.2.0
  lazy-importer==0.1.0 Deprecated==1.3.1 wrapt==2.5.2
  scipy==1.17.1 scikit-image==0.26.0 lazy-loader==0.6 rangehttpserver==1.4.0
)
t=$(date +%s.%N)
"${pip[@]}" install --no-deps "${packages[@]}" >/dev/null 2>&1 || skip "cannot install ${packages[*]}"
"$python" -c 'import zarr, numcodecs, ome_zarr.writer, ome_zarr.reader' >/dev/null 2>&1 \
  || skip "zarr and ome_zarr do not import after installing ${packages[*]}"
echo "zarr interop: ${#packages[@]} pinned packages ready in $(since "$t") s"
status=0
"$python" -B scripts/zarr-interop/check.py "$binary" "${@:2}" || status=$?
echo "zarr interop: wall time $(since "$start") s (install included)"
exit $status
