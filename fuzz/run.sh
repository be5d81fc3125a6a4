#!/usr/bin/env bash
# Runs the libFuzzer targets for a bounded time each (issue 10). Builds nothing.
#
#   fuzz/run.sh BUILD_DIR SECONDS [TARGET...]
#
# BUILD_DIR is a build configured with -DCMAKE_CXX_COMPILER=clang++ -DRGBDHAND_BUILD_FUZZERS=ON
# and built. For each target (default: all) this
#   1. regenerates the seed corpora with BUILD_DIR/fuzz/rgbdhand_fuzz_seeds into BUILD_DIR/corpus/,
#   2. copies the seeds and fuzz/regressions/<target>/* into the working corpus
#      BUILD_DIR/fuzz-corpus/<target>/ (kept between runs, so coverage accumulates),
#   3. runs the target for SECONDS with -rss_limit_mb=2048 -timeout=10; findings (crash-*, leak-*,
#      timeout-*, oom-*) go to BUILD_DIR/fuzz-findings/<target>/, the log to BUILD_DIR/fuzz-logs/,
# then prints a table and exits non-zero when any target found something or failed.
# FUZZ_JOBS (default 2) targets run in parallel.

set -u

if [[ $# -lt 2 ]]; then
  echo "usage: $0 BUILD_DIR SECONDS [TARGET...]" >&2
  exit 2
fi
build=$(cd "$1" && pwd) || { echo "$0: no build folder $1" >&2; exit 2; }
seconds=$2
shift 2
if ! [[ $seconds =~ ^[0-9]+$ ]] || [[ $seconds -lt 1 ]]; then
  echo "$0: SECONDS must be a positive whole number (got '$seconds')" >&2
  exit 2
fi
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
jobs=${FUZZ_JOBS:-2}

all_targets=(fuzz_image fuzz_tum_recording fuzz_pair_recording fuzz_calibration fuzz_manifest
             fuzz_ground_truth fuzz_model fuzz_pipeline_config fuzz_rosbag)
targets=("$@")
[[ ${#targets[@]} -eq 0 ]] && targets=("${all_targets[@]}")

# Largest input per target: binary formats up to 1 MB, text formats 64 KB (models 256 KB).
max_len_of() {
  case $1 in
    fuzz_image | fuzz_pair_recording | fuzz_rosbag) echo 1048576 ;;
    fuzz_model) echo 262144 ;;
    *) echo 65536 ;;
  esac
}

for t in "${targets[@]}"; do
  if [[ ! -x $build/fuzz/$t ]]; then
    echo "$0: $build/fuzz/$t is not built (known targets: ${all_targets[*]})" >&2
    exit 2
  fi
done
seeds=$build/fuzz/rgbdhand_fuzz_seeds
if [[ ! -x $seeds ]]; then
  echo "$0: $seeds is not built" >&2
  exit 2
fi
mkdir -p "$build/corpus" "$build/fuzz-corpus" "$build/fuzz-findings" "$build/fuzz-logs"
"$seeds" "$build/corpus" || { echo "$0: writing the seed corpora failed" >&2; exit 1; }

# Quieter OpenCV (its warnings on undecodable images would fill the logs and slow the run).
export OPENCV_LOG_LEVEL=ERROR
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=0:abort_on_error=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

run_one() {
  local t=$1
  local corpus=$build/fuzz-corpus/$t findings=$build/fuzz-findings/$t log=$build/fuzz-logs/$t.log
  mkdir -p "$corpus" "$findings"
  cp -f "$build/corpus/$t"/* "$corpus"/ 2>/dev/null
  if [[ -d $here/regressions/$t ]]; then
    cp -f "$here/regressions/$t"/* "$corpus"/ 2>/dev/null
  fi
  local dict=()
  [[ -f $build/corpus/$t.dict ]] && dict=("-dict=$build/corpus/$t.dict")
  local marker=$build/fuzz-logs/$t.start
  : >"$marker"
  "$build/fuzz/$t" "$corpus" "${dict[@]}" \
    -max_total_time="$seconds" -runs="${FUZZ_RUNS:-10000000}" -rss_limit_mb=2048 -timeout=10 -max_len="$(max_len_of "$t")" \
    -print_final_stats=1 -artifact_prefix="$findings/" >"$log" 2>&1
  local status=$?
  local found
  found=$(find "$findings" -type f -newer "$marker" \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' -o -name 'oom-*' -o -name 'slow-unit-*' \) | wc -l)
  local execs rate
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  echo "$t ${execs:--} ${rate:--} $found $status" >"$build/fuzz-logs/$t.result"
  echo "$t: done (exit $status, $found finding(s); log $log)"
}

echo "fuzzing ${#targets[@]} target(s) for ${seconds}s each, $jobs at a time"
running=0
for t in "${targets[@]}"; do
  rm -f "$build/fuzz-logs/$t.result"
  run_one "$t" &
  running=$((running + 1))
  if [[ $running -ge $jobs ]]; then
    wait -n
    running=$((running - 1))
  fi
done
wait

failed=0
printf '\n%-22s %12s %8s %8s %6s\n' target executions exec/s crashes exit
for t in "${targets[@]}"; do
  if [[ -f $build/fuzz-logs/$t.result ]]; then
    read -r name execs rate found status <"$build/fuzz-logs/$t.result"
  else
    name=$t execs=- rate=- found=0 status=-1
  fi
  crashes=no
  if [[ $found -gt 0 || $status -ne 0 ]]; then
    crashes=yes
    failed=1
  fi
  printf '%-22s %12s %8s %8s %6s\n' "$name" "$execs" "$rate" "$crashes" "$status"
done
if [[ $failed -ne 0 ]]; then
  echo
  echo "findings in $build/fuzz-findings/<target>/, logs in $build/fuzz-logs/ (see fuzz/README.md to reproduce)"
fi
exit $failed
