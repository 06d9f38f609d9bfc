#!/usr/bin/env bash
# Other projects' test data against their own readers (check.py): fetches the wheels of
# pydicom, pydicom-data, nibabel, nilearn, scikit-image and pyvista with pip (cached in
# $VOXCAST_PEER_CACHE, default ~/.cache/voxcast-peer), extracts their test files, and
# compares voxcast's reading with pydicom's (pylibjpeg decoding JPEG, JPEG-LS, JPEG 2000 and
# RLE), nibabel's, tifffile's and VTK's; pynrrd's cases come from the shared data folder
# ($VOXCAST_DATA/peer-cases, default ../shared/data/peer-cases).
#   scripts/peer-data/run.sh [VOXCAST_BINARY]      (default target/debug/voxcast)
# Where the package registry cannot be reached it is skipped with a notice, unless CI=true.
set -euo pipefail
cd "$(dirname "$0")/../.."
binary=${1:-target/debug/voxcast}
cache=${VOXCAST_PEER_CACHE:-$HOME/.cache/voxcast-peer}
data=${VOXCAST_DATA:-../shared/data}
what="peer data"
# shellcheck source=../lib/venv.sh
. scripts/lib/venv.sh
# The readers, every dependency pinned (installed without resolving, so nothing floats).
readers=(
  numpy==2.4.6 packaging==26.4 importlib_resources==7.1.0 typing_extensions==4.16.0
  pydicom==3.0.2 nibabel==5.5.0 pynrrd==1.1.3 tifffile==2026.3.3
  pylibjpeg==2.1.0 pylibjpeg-libjpeg==2.5.0 pylibjpeg-openjpeg==2.6.0 pylibjpeg-rle==2.2.0
)
"${pip[@]}" install --no-deps "${readers[@]}" >/dev/null 2>&1 || skip "cannot install ${readers[*]}"
# VTK (for pyvista's .vti/.vtk files) is a 100 MB wheel, about 20 s to install: without it
# those files are counted as not compared, with the reason.
vtk=vtk==9.7.1
if ! "$python" -c 'import vtkmodules.vtkIOXML' >/dev/null 2>&1; then
  "${pip[@]}" install --no-deps "$vtk" >/dev/null 2>&1 \
    || echo "peer data: cannot install $vtk: pyvista's files are not compared" >&2
fi
# The wheels whose test files are compared (only their files are used, not their code).
wheels=(pydicom==3.0.2 pydicom-data==1.0.0 nibabel==5.5.0 nilearn==0.14.1 scikit-image==0.26.0
  pyvista==0.49.1)
files="$cache/files"
if [ "$(cat "$files/.done" 2>/dev/null)" != "${wheels[*]}" ]; then
  rm -rf "$files" "$cache/wheels"
  "${pip[@]}" download --no-deps -d "$cache/wheels" "${wheels[@]}" >/dev/null 2>&1 \
    || skip "cannot download ${wheels[*]}"
  mkdir -p "$files"
  for w in "$cache"/wheels/*.whl; do
    "$python" -c 'import sys, zipfile; zipfile.ZipFile(sys.argv[1]).extractall(sys.argv[2])' "$w" "$files"
  done
  echo "${wheels[*]}" >"$files/.done"
fi
cases="$data/peer-cases"
if [ ! -d "$cases" ]; then
  [ "${CI:-}" = true ] && { echo "peer data: no $cases (CI=true: failing)" >&2; exit 1; }
  echo "peer data: no $cases: pynrrd's cases skipped (set VOXCAST_DATA)" >&2
fi
"$python" -B scripts/peer-data/check.py "$files" "$binary" "$cases"
