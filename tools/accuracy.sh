#!/usr/bin/env bash
# Simulates every shipped scenario, evaluates each with every method and writes the table of all
# figures to docs/accuracy.md.
#   tools/accuracy.sh [--short] [--keep-runs] [OUTPUT_DIR]     (default run/accuracy)
# --short runs the CI scenario tests' short versions (tests/scenario/thresholds.hpp) instead of
# the full scenarios. OUTPUT_DIR/NAME/ gets each scenario's maps and report; its simulated run
# (OUTPUT_DIR/NAME/run/, 1-6 GB for a full scenario, mostly ground truth) is removed once
# evaluated unless --keep-runs. ZENEA_BIN=path/to/zenea skips the build.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
short=false
keep_runs=false
while [ $# -gt 0 ]; do
  case $1 in
    --short) short=true; shift ;;
    --keep-runs) keep_runs=true; shift ;;
    *) break ;;
  esac
done
out=${1:-$root/run/accuracy}
zenea=${ZENEA_BIN:-}
if [ -z "$zenea" ]; then
  "$root/tools/install-deps.sh"
  cmake -S "$root" -B "$root/build-release" -DCMAKE_BUILD_TYPE=Release -DZENEA_UNITY_BUILD=ON -DZENEA_BUILD_TESTS=OFF \
    -DZENEA_BUILD_BENCHMARKS=OFF >/dev/null
  cmake --build "$root/build-release" -j "${ZENEA_JOBS:-2}" --target zenea
  zenea="$root/build-release/tools/zenea"
fi
declare -A short_run=([plaza_loop]="--duration 4" [paper_zenea]="--acquisitions 4"
                      [street_canyon]="--duration 4")
# The paper's own field test also scores the paper's named variants (docs/mapping.md).
declare -A methods=([paper_zenea]="--method paper --method paper-rotation --method paper-rotation-window --method refined")
reports=()
for scenario in "$root"/scenarios/*.yaml; do
  name=$(basename "$scenario" .yaml)
  options=()
  $short && read -r -a options <<<"${short_run[$name]}"
  rm -rf "${out:?}/$name"
  "$zenea" simulate "$scenario" -o "$out/$name/run" "${options[@]}"
  method_options=()
  read -r -a method_options <<<"${methods[$name]:-}"
  "$zenea" eval "$out/$name/run" -o "$out/$name" "${method_options[@]}"
  $keep_runs || rm -rf "${out:?}/$name/run"
  reports+=("$out/$name/report/report.json")
done
command="tools/accuracy.sh"
$short && command="tools/accuracy.sh --short"
"$zenea" accuracy "${reports[@]}" -o "$root/docs/accuracy.md" --command "$command"
echo "wrote docs/accuracy.md"
