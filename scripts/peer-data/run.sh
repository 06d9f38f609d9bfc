#!/usr/bin/env bash
# Other projects' test data against their own readers (check.py): fetches the pydicom and
# nibabel wheels with pip (cached in $VOXCAST_PEER_CACHE, default ~/.cache/voxcast-peer),
# extracts their test files, and compares voxcast's reading with pydicom's and nibabel's.
#   scripts/peer-data/run.sh [VOXCAST_BINARY]      (default target/debug/voxcast)
# Where the package registry cannot be reached it is skipped with a notice, unless CI=true.
set -euo pipefail
cd "$(dirname "$0")/../.."
binary=${1:-target/debug/voxcast}
cache=${VOXCAST_PEER_CACHE:-$HOME/.cache/voxcast-peer}
mkdir -p "$cache"
skip() {
  if [ "${CI:-}" = true ]; then
    echo "peer data: $1 (CI=true: failing)" >&2
    exit 1
  fi
  echo "peer data skipped: $1" >&2
  exit 0
}
if [ ! -x "$cache/venv/bin/python" ]; then
  if ! python3 -m venv "$cache/venv" >/dev/null 2>&1; then
    if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
      apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv >/dev/null
      rm -rf "$cache/venv"
      python3 -m venv "$cache/venv" || skip "no python3 venv"
    else
      skip "no python3 venv"
    fi
  fi
fi
pip=("$cache/venv/bin/python" -m pip -q --disable-pip-version-check)
packages=(pydicom==3.0.2 nibabel==5.5.0 pynrrd==1.1.3 numpy)
"${pip[@]}" install "${packages[@]}" >/dev/null 2>&1 || skip "cannot install ${packages[*]}"
files="$cache/files"
if [ ! -f "$files/.done" ]; then
  rm -rf "$files" "$cache/wheels"
  "${pip[@]}" download --no-deps -d "$cache/wheels" pydicom==3.0.2 nibabel==5.5.0 >/dev/null 2>&1 \
    || skip "cannot download the wheels"
  mkdir -p "$files"
  for w in "$cache"/wheels/*.whl; do
    "$cache/venv/bin/python" -c 'import sys, zipfile; zipfile.ZipFile(sys.argv[1]).extractall(sys.argv[2])' "$w" "$files"
  done
  touch "$files/.done"
fi
"$cache/venv/bin/python" scripts/peer-data/check.py "$files" "$binary"
