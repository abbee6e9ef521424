#!/usr/bin/env bash
# Runs every fuzz target of a fuzz build (cmake -B BUILD_DIR -DRAYONET_FUZZ=ON
# -DCMAKE_CXX_COMPILER=clang++) on a temporary copy of its seed corpus (fuzz/corpus/<name>/,
# so the checkout is not written to), one target after another, with libFuzzer's OPTIONS
# added to the limits below. Stops at the first target that finds a crash; its input is
# kept in BUILD_DIR/fuzz-artifacts/. See docs/RELIABILITY.md#fuzzing.
#   scripts/fuzz.sh BUILD_DIR [OPTIONS...]      e.g. scripts/fuzz.sh build-fuzz -max_total_time=15
# FUZZ_TARGETS="npy mesh" limits the run to those targets.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:?usage: scripts/fuzz.sh BUILD_DIR [libFuzzer options...]}
shift
targets=${FUZZ_TARGETS:-$(cd "$build/bin" && ls fuzz_* | sed 's/^fuzz_//')}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$build/fuzz-artifacts"
for name in $targets; do
  cp -r "fuzz/corpus/$name" "$work/$name"
  echo "== fuzz_$name $*"
  status=0
  # 2 GiB and 10 s per input: a reader that needs more on these small inputs is a finding.
  "$build/bin/fuzz_$name" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
    -artifact_prefix="$build/fuzz-artifacts/$name-" "$@" "$work/$name" > "$work/$name.log" 2>&1 || status=$?
  if [ "$status" -ne 0 ]; then
    tail -n 80 "$work/$name.log"
    echo "fuzz_$name failed (exit $status); its input is in $build/fuzz-artifacts/"
    exit "$status"
  fi
  grep -aE '^(INFO: Seed|Done|stat::(number_of_executed_units|average_exec_per_sec|peak_rss_mb))' "$work/$name.log"
done
