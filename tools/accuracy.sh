#!/usr/bin/env bash
# Simulates every shipped scenario in full, evaluates each with every method and writes the
# table of all figures to docs/accuracy.md.   tools/accuracy.sh [OUTPUT_DIR]  (default run/accuracy)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=${1:-$root/run/accuracy}
jobs=${ZENEA_JOBS:-2}
"$root/tools/install-deps.sh"
cmake -S "$root" -B "$root/build-release" -DCMAKE_BUILD_TYPE=Release -DZENEA_BUILD_TESTS=OFF \
  -DZENEA_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$root/build-release" -j "$jobs" --target zenea
zenea="$root/build-release/tools/zenea"
reports=()
for scenario in "$root"/scenarios/*.yaml; do
  name=$(basename "$scenario" .yaml)
  rm -rf "${out:?}/$name"
  "$zenea" simulate "$scenario" -o "$out/$name"
  "$zenea" eval "$out/$name"
  reports+=("$out/$name/report/report.json")
done
"$zenea" accuracy "${reports[@]}" -o "$root/docs/accuracy.md" --command "tools/accuracy.sh"
echo "wrote docs/accuracy.md"
