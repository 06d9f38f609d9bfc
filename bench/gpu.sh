#!/usr/bin/env bash
# voxcast's GPU backend against VTK's GPU mapper (vtkGPUVolumeRayCastMapper, OpenGL through
# EGL off screen), on a machine with an NVIDIA GPU: the scenes of bench/compare-vtk.sh (ML
# 256^3 u8, tooth, walnut; dvr, dvr shaded, mip) plus a 1024^3 u16 volume at 1024x1024.
# Builds the release binary (the gpu feature is on by default), then prints the medians of
# both, their ratio and the image differences (8-bit levels), and writes them under
# bench/results/ as compare-vtk.sh does.
#
#   bench/gpu.sh [--frames N] [--rounds N] [--only ml|tooth|walnut|ml1024]...
#
# Environment: as bench/compare-vtk.sh (VOXCAST, VOXCAST_DATA, VTK_VENV, PYTHON,
# COMPARE_VTK_ARGS: more arguments for compare_vtk.py, e.g. "--size 256x256 --results DIR");
# GPU_BENCH_ANY_ADAPTER=1 runs it on whatever adapter voxcast finds (lavapipe: a dry run of
# the script with small scenes, e.g. --only ml --frames 1; its figures mean nothing).
# Not run in CI and not on a machine without an NVIDIA GPU (it says so and exits 2).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
die() {
    echo "gpu.sh: error: $*" >&2
    exit 2
}

if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
    sed -n '2,15p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'
    exit 0
fi
any_adapter="${GPU_BENCH_ANY_ADAPTER:-0}"
if [[ "$any_adapter" != 1 ]]; then
    command -v nvidia-smi >/dev/null && nvidia-smi -L >/dev/null 2>&1 \
        || die "no NVIDIA GPU (nvidia-smi -L fails): this benchmark needs one (GPU_BENCH_ANY_ADAPTER=1 for a dry run)"
    nvidia-smi -L >&2
fi

# The binary, built here unless VOXCAST names one; it must find the GPU.
if [[ -z "${VOXCAST:-}" ]]; then
    (cd "$root" && cargo build --release --quiet -p voxcast-cli) || die "cargo build failed"
    VOXCAST="$(cd "$root" && cargo metadata --format-version 1 --no-deps \
        | python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')/release/voxcast"
fi
[[ -x "$VOXCAST" ]] || die "VOXCAST=$VOXCAST is not an executable"
export VOXCAST
"$VOXCAST" info --backends >&2
if [[ "$any_adapter" == 1 ]]; then
    want='^gpu: [^n]'
else
    want='^gpu: .*discrete'
fi
"$VOXCAST" info --backends | grep -q "$want" \
    || die "voxcast finds no suitable GPU adapter (voxcast info --backends)"

# VTK's window on the NVIDIA EGL driver, no X server.
export VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow

args=("$@")
have_only=0
for a in "${args[@]+"${args[@]}"}"; do [[ "$a" == --only* ]] && have_only=1; done
if [[ $have_only -eq 0 ]]; then
    args+=(--only ml --only tooth --only walnut --only ml1024)
fi
COMPARE_VTK_ARGS="--backend gpu --vtk-mapper gpu --target-ratio 1.0 ${COMPARE_VTK_ARGS:-}" \
    exec "$here/compare-vtk.sh" "${args[@]}"
