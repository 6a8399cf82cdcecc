#!/usr/bin/env bash
# The main job: set up, build, simulate the default plaza drive, map it with every method,
# evaluate it against the ground truth and write the report and pictures.
#   tools/demo.sh [SCENARIO.yaml] [OUTPUT_DIR]      (defaults: scenarios/plaza_loop.yaml, run/demo)
# The default drive is the first 30 s of the plaza lap (150 m, 300 revolutions, ~2 GB of ground
# truth), a few minutes on 2 cores; ZENEA_DEMO_DURATION_S=0 drives the whole lap.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
scenario=${1:-$root/scenarios/plaza_loop.yaml}
out=${2:-$root/run/demo}
jobs=${ZENEA_JOBS:-2}

"$root/tools/install-deps.sh"
echo "== build"
cmake -S "$root" -B "$root/build-release" -DCMAKE_BUILD_TYPE=Release -DZENEA_UNITY_BUILD=ON -DZENEA_BUILD_TESTS=OFF \
  -DZENEA_BUILD_BENCHMARKS=OFF >"$root/build-release.configure.log" 2>&1 || { cat "$root/build-release.configure.log"; exit 1; }
cmake --build "$root/build-release" -j "$jobs" --target zenea
zenea="$root/build-release/tools/zenea"

echo "== simulate $(basename "$scenario") -> $out"
duration=${ZENEA_DEMO_DURATION_S:-30}
duration_option=()
[ "$duration" != "0" ] && duration_option=(--duration "$duration")
# --force: the previous demo's run directory is replaced as a whole (docs/run-directories.md)
"$zenea" simulate "$scenario" -o "$out" --force "${duration_option[@]}"
echo "== map and evaluate"
"$zenea" eval "$out"
echo "maps: $out/map-*/   pictures: $out/report/*.png   capture: $out/capture.pcap"
