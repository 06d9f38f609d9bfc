#!/usr/bin/env bash
# Side-by-side benchmark of voxcast against VTK's CPU ray caster
# (vtkFixedPointVolumeRayCastMapper): the same scenes, the same voxels, one run on one machine.
# Prints a table (median ms of each, the ratio VTK/voxcast, image differences in 8-bit
# levels) and writes it under bench/results/. See bench/README.md.
#
#   bench/compare-vtk.sh [--threads N] [--frames N] [--rounds N] [--only ml|tooth|walnut]...
#
# Environment: VOXCAST (the voxcast binary; otherwise it is built with
# `cargo build --release -p voxcast-cli`), VOXCAST_DATA (the data folder, default
# ../shared/data), VTK_VENV (default bench/.venv), PYTHON (default python3),
# COMPARE_VTK_ARGS (more arguments for compare_vtk.py; bench/gpu.sh passes the GPU ones).
set -euo pipefail

VTK_VERSION=9.7.2
NUMPY_VERSION=2.4.6

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"

die() {
    echo "compare-vtk.sh: error: $*" >&2
    exit 2
}
note() { echo "compare-vtk.sh: $*" >&2; }

usage() {
    sed -n '2,11p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'
}

threads=2
frames=10
rounds=1
only=()
while [[ $# -gt 0 ]]; do
    case "$1" in
        --threads) [[ $# -ge 2 ]] || die "--threads needs a value"; threads="$2"; shift 2 ;;
        --threads=*) threads="${1#*=}"; shift ;;
        --frames) [[ $# -ge 2 ]] || die "--frames needs a value"; frames="$2"; shift 2 ;;
        --frames=*) frames="${1#*=}"; shift ;;
        --rounds) [[ $# -ge 2 ]] || die "--rounds needs a value"; rounds="$2"; shift 2 ;;
        --rounds=*) rounds="${1#*=}"; shift ;;
        --only) [[ $# -ge 2 ]] || die "--only needs a value"; only+=("$2"); shift 2 ;;
        --only=*) only+=("${1#*=}"); shift ;;
        -h|--help) usage; exit 0 ;;
        *) die "unknown argument '$1' (see --help)" ;;
    esac
done
[[ "$threads" =~ ^[1-9][0-9]*$ ]] || die "--threads must be a whole number >= 1, not '$threads'"
[[ "$frames" =~ ^[1-9][0-9]*$ ]] || die "--frames must be a whole number >= 1, not '$frames'"
[[ "$rounds" =~ ^[1-9][0-9]*$ ]] || die "--rounds must be a whole number >= 1, not '$rounds'"
for o in "${only[@]+"${only[@]}"}"; do
    case "$o" in ml|tooth|walnut|ml1024) ;; *) die "--only takes ml, tooth, walnut or ml1024, not '$o'" ;; esac
done

# 1. System libraries: the VTK wheel renders off screen through EGL with Mesa's software
#    rasteriser (no X server, no GPU). Install them only where they are missing.
need_pkgs=()
# (grep without -q: with pipefail, grep -q closing the pipe early fails ldconfig with SIGPIPE)
have_lib() { ldconfig -p 2>/dev/null | grep -F "$1" >/dev/null; }
have_lib 'libEGL.so.1 ' || need_pkgs+=(libegl1)
have_lib 'libEGL_mesa.so.0 ' || need_pkgs+=(libegl-mesa0)
compgen -G '/usr/lib/*/dri/swrast_dri.so' >/dev/null || compgen -G '/usr/lib/dri/swrast_dri.so' >/dev/null \
    || need_pkgs+=(libgl1-mesa-dri)
if [[ ${#need_pkgs[@]} -gt 0 ]]; then
    command -v apt-get >/dev/null || die "missing ${need_pkgs[*]} (EGL/Mesa) and no apt-get to install them"
    sudo=()
    [[ $(id -u) -eq 0 ]] || sudo=(sudo)
    note "installing ${need_pkgs[*]} (EGL and Mesa for VTK's off-screen window)"
    "${sudo[@]}" apt-get update -qq
    DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${need_pkgs[@]}" >/dev/null
fi

# 2. The venv with VTK (the wheel is ~140 MB: installed once, reused).
venv="${VTK_VENV:-$here/.venv}"
python="${PYTHON:-python3}"
if [[ ! -x "$venv/bin/python" ]]; then
    command -v "$python" >/dev/null || die "no $python to create the venv with"
    note "creating the venv $venv"
    "$python" -m venv "$venv" || die "python3 -m venv failed (Debian: apt-get install python3-venv)"
fi
if ! "$venv/bin/python" -c "import vtk, numpy, sys; sys.exit(vtk.vtkVersion.GetVTKVersion() != '$VTK_VERSION')" 2>/dev/null; then
    note "installing vtk==$VTK_VERSION numpy==$NUMPY_VERSION into $venv"
    "$venv/bin/python" -m pip install --quiet "vtk==$VTK_VERSION" "numpy==$NUMPY_VERSION" \
        || die "pip install vtk==$VTK_VERSION numpy==$NUMPY_VERSION failed"
fi

# 3. The voxcast binary.
if [[ -n "${VOXCAST:-}" ]]; then
    voxcast="$VOXCAST"
    [[ -x "$voxcast" ]] || die "VOXCAST=$voxcast is not an executable"
else
    command -v cargo >/dev/null || die "no cargo to build voxcast with (or set VOXCAST)"
    note "building voxcast (cargo build --release -p voxcast-cli)"
    (cd "$root" && cargo build --release --quiet -p voxcast-cli) || die "cargo build failed"
    target_dir="$(cd "$root" && cargo metadata --format-version 1 --no-deps \
        | "$venv/bin/python" -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')"
    voxcast="$target_dir/release/voxcast"
    [[ -x "$voxcast" ]] || die "the build left no $voxcast"
fi

# 4. The data folder (the ML phantom needs none; tooth and walnut are skipped without it).
data="${VOXCAST_DATA:-$root/../shared/data}"

# Mesa's rasteriser draws VTK's final textured quad; keep its threads to the same count.
export LP_NUM_THREADS="$threads"
export VTK_DEFAULT_OPENGL_WINDOW="${VTK_DEFAULT_OPENGL_WINDOW:-vtkEGLRenderWindow}"

only_args=()
for o in "${only[@]+"${only[@]}"}"; do only_args+=(--only "$o"); done
read -r -a extra <<< "${COMPARE_VTK_ARGS:-}"
exec "$venv/bin/python" "$here/compare_vtk.py" --voxcast "$voxcast" --data "$data" \
    --threads "$threads" --frames "$frames" --rounds "$rounds" "${only_args[@]+"${only_args[@]}"}" \
    "${extra[@]+"${extra[@]}"}"
