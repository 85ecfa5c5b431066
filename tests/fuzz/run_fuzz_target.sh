#!/usr/bin/env bash
# Runs one libFuzzer target for a bounded time (CTest label `fuzz`, see tools/fuzz):
#   run_fuzz_target.sh FUZZER TARGET SECONDS SOURCE_DIR BINARY_DIR
# New inputs go to BINARY_DIR/fuzz_corpus/TARGET (never into the source tree), crashes to
# BINARY_DIR/fuzz_artifacts/TARGET/; the kept cases tests/data/fuzz/TARGET/ are the seeds.
# A case over 10 s (a hang) or 2 GB (unbounded memory) is a finding, like a crash.
set -euo pipefail
fuzzer=$1 target=$2 seconds=$3 src=$4 bin=$5
mkdir -p "$bin/fuzz_corpus/$target" "$bin/fuzz_artifacts/$target"
export PICKBENCH_FUZZ_TARGET=$target
# LeakSanitizer off: yaml-cpp and assimp keep static state until exit.
export ASAN_OPTIONS=detect_leaks=0:abort_on_error=1
# The scratch files of the targets go to a folder of this run, removed here however the fuzzer
# ends (a finding ends it without its own clean-up).
scratch=$(mktemp -d "${TMPDIR:-/tmp}/pickbench_fuzz.XXXXXX")
trap 'rm -rf "$scratch"' EXIT
rc=0
TMPDIR=$scratch "$fuzzer" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
  -print_final_stats=1 -artifact_prefix="$bin/fuzz_artifacts/$target/" \
  "$bin/fuzz_corpus/$target" "$src/tests/data/fuzz/$target" || rc=$?
exit "$rc"
