#!/usr/bin/env bash
# Simulates every shipped scenario, evaluates each with every method and writes the table of all
# figures to docs/accuracy.md.
#   tools/accuracy.sh [--short] [OUTPUT_DIR]     (default run/accuracy)
# --short runs the CI scenario tests' short versions (tests/scenario/thresholds.hpp) instead of
# the full scenarios. ZENEA_BIN=path/to/zenea skips the build.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
short=false
if [ "${1:-}" = "--short" ]; then short=true; shift; fi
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
reports=()
for scenario in "$root"/scenarios/*.yaml; do
  name=$(basename "$scenario" .yaml)
  options=()
  $short && read -r -a options <<<"${short_run[$name]}"
  rm -rf "${out:?}/$name"
  "$zenea" simulate "$scenario" -o "$out/$name" "${options[@]}"
  "$zenea" eval "$out/$name"
  reports+=("$out/$name/report/report.json")
done
command="tools/accuracy.sh"
$short && command="tools/accuracy.sh --short"
"$zenea" accuracy "${reports[@]}" -o "$root/docs/accuracy.md" --command "$command"
echo "wrote docs/accuracy.md"
