#!/usr/bin/env bash
# Simulates every shipped scenario and every held-out one (scenarios/held_out/), evaluates each
# with every method and writes the tables of all figures to docs/accuracy.md.
#   tools/accuracy.sh [--short] [--keep-runs] [OUTPUT_DIR]     (default run/accuracy)
# --short runs the CI scenario tests' short versions (tests/scenario/thresholds.hpp) of the
# shipped scenarios instead, and no held-out one. OUTPUT_DIR/NAME/ gets each scenario's maps and
# report; its simulated run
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
# The held-out scenes simulated from a file in another format, as a user's mesh would be: the
# scenario's generated scene written by `zenea scene generate --scenario`, read back by the loader.
declare -A mesh_format=([hills_other]=obj [open_field_sparse]=obj [plaza_large]=dae
                        [tunnel_long]=dae [interchange_high]=gltf [open_field_other]=gltf
                        [tunnel_dashed_other]=gltf)
# The held-out stop-and-go drives score the paper's named variants too.
methods[plaza_other_stops]=${methods[paper_zenea]}
methods[canyon_stops]=${methods[paper_zenea]}

# simulate_and_evaluate SCENARIO [SIMULATE_OPTIONS...]: OUTPUT_DIR/NAME/report/report.json
simulate_and_evaluate() {
  local scenario=$1 name
  shift
  name=$(basename "$scenario" .yaml)
  rm -rf "${out:?}/$name"
  "$zenea" simulate "$scenario" -o "$out/$name/run" "$@"
  local method_options=()
  read -r -a method_options <<<"${methods[$name]:-}"
  "$zenea" eval "$out/$name/run" -o "$out/$name" "${method_options[@]}"
  $keep_runs || rm -rf "${out:?}/$name/run"
}

reports=()
for scenario in "$root"/scenarios/*.yaml; do
  name=$(basename "$scenario" .yaml)
  options=()
  $short && read -r -a options <<<"${short_run[$name]}"
  simulate_and_evaluate "$scenario" "${options[@]}"
  reports+=("$out/$name/report/report.json")
done
held_out=()
$short || for scenario in "$root"/scenarios/held_out/*.yaml; do
  name=$(basename "$scenario" .yaml)
  options=()
  if [ -n "${mesh_format[$name]:-}" ]; then
    scene_dir="$out/$name.scene"
    rm -rf "$scene_dir" && mkdir -p "$scene_dir"
    "$zenea" scene generate --scenario "$scenario" -o "$scene_dir/$name.${mesh_format[$name]}" \
      --route "$scene_dir/route.yaml" >/dev/null
    options=(--scene "$scene_dir/$name.${mesh_format[$name]}" --route "$scene_dir/route.yaml")
  fi
  simulate_and_evaluate "$scenario" "${options[@]}"
  $keep_runs || rm -rf "${out:?}/$name.scene"
  held_out+=("$out/$name/report/report.json")
done
command="tools/accuracy.sh"
$short && command="tools/accuracy.sh --short"
"$zenea" accuracy "${reports[@]}" ${held_out[@]:+--held-out "${held_out[@]}"} \
  -o "$root/docs/accuracy.md" --command "$command"
echo "wrote docs/accuracy.md"
