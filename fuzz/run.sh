#!/usr/bin/env bash
# Coverage-guided fuzzing of one target on stable Rust, without cargo-fuzz:
#   fuzz/run.sh TARGET [SECONDS]      (TARGET: nrrd, metaimage, vtk_legacy, vti, nifti,
#                                      tiff_stack, dicom; or all, each for SECONDS)
# Builds with libFuzzer's SanitizerCoverage instrumentation (the flags cargo-fuzz passes,
# minus AddressSanitizer), then runs from the seeds; crashes land in fuzz/artifacts/TARGET/.
# A single allocation above 256 MiB (the inputs are at most 64 KiB), a peak above 2 GiB or
# an input that takes 10 s counts as a finding.
set -euo pipefail
cd "$(dirname "$0")"
self="$PWD/$(basename "$0")"
target=${1:?target name}
seconds=${2:-30}
if [ "$target" = all ]; then
  for t in nrrd metaimage vtk_legacy vti nifti tiff_stack dicom; do "$self" "$t" "$seconds"; done
  exit 0
fi
export RUSTFLAGS="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
 -Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
 -Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing -Cdebug-assertions -Coverflow-checks"
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-target}/instrumented
# An explicit --target keeps the instrumentation out of build scripts (as cargo-fuzz does).
host=$(rustc -vV | sed -n 's/^host: //p')
cargo build --release --target "$host" --bin "$target"
mkdir -p "corpus/$target" "artifacts/$target"
"$CARGO_TARGET_DIR/$host/release/$target" "corpus/$target" "seeds/$target" \
  -artifact_prefix="artifacts/$target/" -max_total_time="$seconds" -max_len=65536 -rss_limit_mb=2048 \
  -malloc_limit_mb=256 -timeout=10
