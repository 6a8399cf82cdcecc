#!/usr/bin/env bash
# Sets up, builds and runs the whole test suite: the normal build, clang-tidy on the libraries,
# the same suite under ASan+UBSan, and a short run of every libFuzzer target. `--quick` runs the
# normal build only.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
jobs=${ZENEA_JOBS:-2}
quick=false
[ "${1:-}" = "--quick" ] && quick=true
werror=OFF
[ "${CI:-}" = "true" ] && werror=ON
# Unity build (each target in one unit: far less compile CPU, docs/performance.md "The test
# suite"); ZENEA_UNITY=OFF builds file by file, as a developer's incremental build does.
unity=${ZENEA_UNITY:-ON}

"$root/tools/install-deps.sh"

# Runs a step and prints its wall time ("-- build: 312 s"), as docs/performance.md quotes them.
timed() {
  local label=$1 start=$SECONDS
  shift
  "$@"
  echo "-- $label: $((SECONDS - start)) s"
}

# Ninja for a new build tree: it compiles a target's units while the targets it links are still
# being built, so both cores stay busy (the unity build 264 s against Make's 278 s). A tree
# configured before keeps its generator.
configure_and_build() {
  local dir=$1 generator=()
  shift
  [ -f "$dir/CMakeCache.txt" ] || generator=(-G Ninja)
  cmake "${generator[@]}" -S "$root" -B "$dir" -DZENEA_WERROR=$werror -DZENEA_UNITY_BUILD=$unity "$@" \
    >"$dir.configure.log" 2>&1 ||
    { cat "$dir.configure.log"; exit 1; }
  cmake --build "$dir" -j "$jobs"
}

# Every C++ source as .clang-format says: a diff to apply is printed for each file that is not.
check_formatting() {
  local unformatted=()
  # Both cores: each file's name is printed when clang-format would change it.
  mapfile -t unformatted < <(git -C "$root" ls-files '*.cpp' '*.hpp' | xargs -P "$jobs" -I{} \
    sh -c 'clang-format --dry-run -Werror "$1/$2" >/dev/null 2>&1 || echo "$2"' _ "$root" {})
  [ ${#unformatted[@]} -eq 0 ] && return 0
  for file in "${unformatted[@]}"; do
    diff -u "$root/$file" <(clang-format "$root/$file") | head -n 20
  done
  echo "clang-format: ${#unformatted[@]} file(s) not formatted (clang-format -i FILE)"
  return 1
}
echo "== formatting (clang-format)"
timed formatting check_formatting

# -g1 (line tables only) in both builds: stack traces and sanitizer reports keep file:line, and
# the compile is about a third faster than with -g's full debug information. ZENEA_TEST_SHARDS in
# both builds: each unit-test suite runs as 4 processes instead of one per test (a process's
# start costs more CPU than most unit tests; tests/CMakeLists.txt).
shards=-DZENEA_TEST_SHARDS=4
echo "== build and test (RelWithDebInfo)"
timed build configure_and_build "$root/build" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" \
  -DCMAKE_EXPORT_COMPILE_COMMANDS=ON $shards
# clang-tidy needs only the build's compile database, so it runs beside the tests: they leave part
# of the two cores idle (child processes waited for, files polled), and it fills that time. In a
# process group of its own (setsid), so that a failed test step stops it whole.
if ! $quick; then
  lint_log=$(mktemp)
  setsid "$root/tools/lint.sh" "$root/build" >"$lint_log" 2>&1 &
  lint_pid=$!
  trap 'kill -- -"$lint_pid" 2>/dev/null || true; rm -f "$lint_log"' EXIT
fi
timed tests ctest --test-dir "$root/build" --output-on-failure -j "$jobs"
$quick && exit 0

echo "== lint (clang-tidy on the libraries, .clang-tidy; started beside the tests)"
lint_status=0 lint_wait_start=$SECONDS
wait "$lint_pid" || lint_status=$?
echo "-- lint, waited for after the tests: $((SECONDS - lint_wait_start)) s"
cat "$lint_log"
[ $lint_status -eq 0 ] || exit 1

echo "== build and test under AddressSanitizer + UndefinedBehaviorSanitizer (clang)"
# Debug keeps the asserts; -O1 makes the sanitised end-to-end runs several times faster than -O0.
# EIGEN_NO_DEBUG drops Eigen's own index checks (the sanitizers see out-of-bounds accesses): the
# sanitised tests take a fifth less time with them off.
# The Slurm test (label slurm) runs in the normal build only: the sweep code it drives is
# sanitised here by the tools tests, and its daemons are not ours. No Python package (a sanitizer
# build has none: an interpreter that is not sanitised cannot load a sanitised module).
# Its simulator's per-pulse path is the portable copy only; clang, so that both compilers are
# tested (and it compiles this build a quarter faster than GCC). ZENEA_FUZZ: the same build holds
# the fuzz targets of the last step, only the parsers instrumented for their coverage.
CXX=clang++ CC=clang timed "sanitizer build" configure_and_build "$root/build-asan" \
  -DCMAKE_BUILD_TYPE=Debug \
  -DCMAKE_CXX_FLAGS_DEBUG="-g1 -O1 -DEIGEN_NO_DEBUG" -DZENEA_SANITIZE=ON -DZENEA_FUZZ=ON \
  -DZENEA_BUILD_BENCHMARKS=OFF -DZENEA_PULSE_DISPATCH=OFF $shards
# Left out of the sanitised run, to keep the suite short: end-to-end runs of 6-35 s under the
# sanitisers whose code shorter sanitised tests run too. Every shipped scenario is simulated by
# this build in the same-bytes step below; scene_loader_test loads OBJ, glTF and COLLADA; the
# evaluation library's tests and EvalCommand.TruthFromAShorterRunDoesNotMatchTheCapture run the
# evaluation and `zenea eval`; the sweep's dry run its jobs; MapperClockJump and Odometry's clock
# jump tests the clock jump; the compact truth has its own tests; the registration tests the
# paper-rotation variant's rotation search; the odometry's other synthetic drives its held
# prediction (the straight after a corner runs in the normal build only), a synthetic tunnel
# entered speeding up the held axis of the shipped tunnel's 35 s (OdometryTunnel); the scenario
# thresholds run sanitised on paper_zenea and the street canyon's stops (simulate, both methods,
# eval end to end), the plaza's and the street canyon's continuous drives in the normal build
# only. What these runs add (the process-level behaviour: killed pools, locks, output folders)
# the normal build tests.
long_runs='GeneratedScenes.ShippedScenariosRunShort|BringYourOwnMesh.ObjGltfAndColladaSimulate'
long_runs+='|PipelineClock.EvalTrajectoryTakesTheRunsOwn|Simulate.ContinuousLoopIsDeterministic'
long_runs+='|SweepCommand.RunsEveryJobAndReportsPerAxisValue|SweepCommand.CompactTruthLeaves'
long_runs+='|SweepCommand.ResumesAfterSigkill|SweepCommand.FailedJobsAreListed'
long_runs+='|EvalCommand.TheMapsFrameInTheWorld|EvalCommand.WritesOnlyIntoItsOutputFolder'
long_runs+='|EvalCommand.MethodOptionPicksTheMethods|MapCommand.ASensorClockJump'
long_runs+='|SimulateCommand.ASecondRunIntoTheSameDirectory|PaperVariants.RegisterEveryAcquisition'
long_runs+='|MeetsItsThresholds/plaza_loop|MeetsItsThresholds/street_canyon'
long_runs+='|OdometryTunnel.TheAxisHeldFromThePortal'
# The unit-test suites run as gtest shards: their long run is left out by gtest's filter (the
# environment's; the tests registered one by one name theirs on the command line, which wins).
unit_long_runs='-Odometry.AStraightWhereOnlyTheTranslationsAreFreeKeepsItsOwnTurn'
timed "sanitizer tests" env ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
  GTEST_FILTER="$unit_long_runs" \
  ctest --test-dir "$root/build-asan" --output-on-failure -j "$jobs" -LE 'consumer|slurm' \
  -E "$long_runs"

# The same capture and truth bytes (tools/simulation_bytes.sh: every scenario, four sensor
# variants) from every copy of the per-pulse path this CPU runs (ZENEA_PULSE_ISA: portable, AVX2,
# AVX-512) and from the sanitizer build: the compiler (GCC, clang), the instruction set and the
# optimisation level must not change them.
same_simulation_bytes() {
  local listing logs isas=(portable)
  listing=$(mktemp)
  logs=$(mktemp -d)
  grep -qw avx2 /proc/cpuinfo && isas+=(avx2)
  # x86-64-v4's AVX-512 subsets, as the simulator checks them (sim/pulse_isa.cpp)
  [ "$(grep -m1 -ow -E 'avx512(f|bw|cd|dq|vl)' /proc/cpuinfo | sort -u | wc -l)" -eq 5 ] &&
    isas+=(avx512)
  local bytes=("$root/tools/simulation_bytes.sh" --duration 0.1 --threads 2)
  # The portable copy's bytes are the reference; the run-time choice is one of the copies checked.
  ZENEA_PULSE_ISA=portable "${bytes[@]}" --zenea "$root/build/tools/zenea" >"$listing"
  # The checks side by side: a short run is mostly one thread's work (the scene, the drive).
  local checks=() pids=()
  for isa in "${isas[@]:1}"; do
    checks+=("the $isa copy of the per-pulse path")
    ZENEA_PULSE_ISA=$isa "${bytes[@]}" --zenea "$root/build/tools/zenea" --check "$listing" \
      >"$logs/${#checks[@]}.log" 2>&1 &
    pids+=($!)
  done
  # The sanitizer build, four times slower, in the shipped variant and the one that takes the
  # general path through every echo model (dual return, sub-rays, dropouts); the shipped one
  # writes every output, so that every scenario's scene, occupancy grid and top view are made
  # under the sanitizers too (the sanitised tests leave the longer runs of the terrain scenes out).
  checks+=("the sanitizer build (shipped)")
  "${bytes[@]}" --zenea "$root/build-asan/tools/zenea" --check "$listing" --variants shipped \
    --every-output >"$logs/${#checks[@]}.log" 2>&1 &
  pids+=($!)
  checks+=("the sanitizer build (dual-4-sub-rays-dropouts)")
  "${bytes[@]}" --zenea "$root/build-asan/tools/zenea" --check "$listing" \
    --variants dual-4-sub-rays-dropouts >"$logs/${#checks[@]}.log" 2>&1 &
  pids+=($!)
  local failed=0
  for k in "${!pids[@]}"; do
    wait "${pids[k]}" && continue
    cat "$logs/$((k + 1)).log"
    echo "${checks[k]} simulates different bytes"
    failed=1
  done
  rm -rf "$listing" "$logs"
  [ $failed -eq 0 ] || exit 1
  echo "the same bytes from GCC's ${isas[*]} copies and clang's portable sanitizer build"
}
timed "same bytes from every copy and build" same_simulation_bytes

# Every parser, 60 s (ZENEA_FUZZ_SECONDS), a per-input timeout and a memory limit, so that a hang
# or a header that makes a reader allocate gigabytes fails like a crash does.
fuzz_seconds=${ZENEA_FUZZ_SECONDS:-60}
echo "== fuzz targets (libFuzzer, all at once for $fuzz_seconds s; built by the sanitizer build)"
# One target on a scratch copy of its seed corpus, its output in $2 (the corpus stays as committed).
run_fuzzer() {
  local name=$1 log=$2 work status=0
  work=$(mktemp -d)
  mkdir "$work/corpus"
  cp "$root/tests/fuzz/corpus/$name"/* "$work/corpus"/
  TMPDIR="$work" "$root/build-asan/tests/fuzz/$name" -max_total_time="$fuzz_seconds" \
      -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 "$work/corpus" >"$log" 2>&1 || status=$?
  rm -rf "$work"
  return $status
}
# Every target at once, for the same wall time: the step costs $fuzz_seconds s however many
# parsers there are (each gets its share of the cores; the counts of runs are in the logs).
fuzz_start=$SECONDS
fuzz_logs=$(mktemp -d)
fuzz_targets=()
pids=()
for corpus in "$root"/tests/fuzz/corpus/*/; do
  name=$(basename "$corpus")
  fuzz_targets+=("$name")
  run_fuzzer "$name" "$fuzz_logs/$name.log" &
  pids+=($!)
done
fuzz_failed=()
for k in "${!pids[@]}"; do
  name=${fuzz_targets[k]}
  if wait "${pids[k]}"; then
    echo "$name: $(grep -o 'stat::number_of_executed_units: [0-9]*' "$fuzz_logs/$name.log")"
  else
    tail -n 40 "$fuzz_logs/$name.log"
    fuzz_failed+=("$name")
  fi
done
[ ${#fuzz_failed[@]} -eq 0 ] || { echo "fuzz: ${fuzz_failed[*]} failed (logs above)"; exit 1; }
rm -rf "$fuzz_logs"
echo "-- fuzz runs: $((SECONDS - fuzz_start)) s"
echo "fuzz: all targets ran without a crash (total $SECONDS s)"
