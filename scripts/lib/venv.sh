# The Python venv the interchange checks share (scripts/peer-data, scripts/zarr-interop):
# sourced after setting `what` (the check's name in messages) and `cache` (the folder of the
# venv, $VOXCAST_PEER_CACHE). Defines `skip REASON` (a notice and exit 0; under CI=true a
# failure), creates $cache/venv where it is missing (installing Debian's python3-venv when
# root), and sets `python` and `pip` (quiet, no version check).
skip() {
  if [ "${CI:-}" = true ]; then
    echo "$what: $1 (CI=true: failing)" >&2
    exit 1
  fi
  echo "$what skipped: $1" >&2
  exit 0
}
mkdir -p "$cache"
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
python="$cache/venv/bin/python"
pip=("$python" -m pip -q --disable-pip-version-check)
