#!/usr/bin/env bash
# Checksums of what the simulator writes (capture.pcap, ground_truth.bin) for every shipped
# scenario (scenarios/*.yaml) in four sensor variants, at 1 and 2 threads, over a short run.
# Record them before a change to the simulator and check them after it, or record with one build
# and check another:
#
#   tools/simulation_bytes.sh > before.txt                     # build/tools/zenea
#   tools/simulation_bytes.sh --check before.txt               # exit 1 if any output differs
#   ZENEA_PULSE_ISA=portable tools/simulation_bytes.sh --check before.txt  # a forced copy
#
# The variants: as shipped (one sub-ray: the lane path), dual return, last return with 3 sub-rays
# (the general path), dual return with 4 sub-rays and 1 % dropouts (echoes merged and chosen).
# Only the two checked outputs are written: the occupancy grid and the top view (a quarter of a
# short run's CPU, and the same in every variant) are not, unless --every-output.
# Options: --zenea BIN (default build/tools/zenea), --duration S (continuous scenarios, default
# 0.3 s), --acquisitions N (stop-and-go scenarios, default 2), --threads "1 2", --variants "shipped
# dual ..." (default all four; --check then compares those lines of FILE only), --every-output
# (also the scenario's occupancy grid and top view, as in a user's run), --check FILE.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
zenea=$root/build/tools/zenea
duration=0.3
acquisitions=2
thread_counts="1 2"
only_variants=""
every_output=false
check=""
while [ $# -gt 0 ]; do
  case $1 in
    --zenea) zenea=$2; shift 2 ;;
    --duration) duration=$2; shift 2 ;;
    --acquisitions) acquisitions=$2; shift 2 ;;
    --threads) thread_counts=$2; shift 2 ;;
    --variants) only_variants=$2; shift 2 ;;
    --every-output) every_output=true; shift ;;
    --check) check=$2; shift 2 ;;
    *) echo "simulation_bytes.sh: unknown option '$1' (see the comment at its top)" >&2; exit 2 ;;
  esac
done
[ -x "$zenea" ] || { echo "simulation_bytes.sh: no zenea executable at $zenea" >&2; exit 2; }
[ -z "$check" ] || [ -r "$check" ] || { echo "simulation_bytes.sh: cannot read $check" >&2; exit 2; }

work=$(mktemp -d)
variant_files=()
cleanup() {
  rm -rf "$work"
  [ ${#variant_files[@]} -eq 0 ] || rm -f "${variant_files[@]}"
}
trap cleanup EXIT

# `scenario` with the top-level sections' keys set as given ("section.key=value" ...), printed:
# the keys replaced inside their section if it is there, else the section appended.
with_overrides() {
  local scenario=$1
  shift
  awk -v overrides="$*" '
    BEGIN {
      n = split(overrides, list, " ")
      for (i = 1; i <= n; ++i) {
        split(list[i], kv, "=")
        split(kv[1], sk, ".")
        value[sk[1], sk[2]] = kv[2]
        keys[sk[1]] = keys[sk[1]] " " sk[2]
      }
    }
    function flush(section,   k, m, names) {
      if (!(section in keys) || (section in done)) return
      m = split(keys[section], names, " ")
      for (k = 1; k <= m; ++k) print "  " names[k] ": " value[section, names[k]]
      done[section] = 1
    }
    /^[^ #][^:]*:/ { flush(current); current = substr($0, 1, index($0, ":") - 1) }
    {
      key = $1
      sub(/:$/, "", key)
      if (/^  [^ ]/ && ((current, key) in value)) next
      print
      if ($0 ~ "^" current ":") { flush(current) }
    }
    END {
      for (section in keys)
        if (!(section in done)) { print section ":"; flush(section) }
    }
  ' "$scenario"
}

variants=(
  "shipped|"
  "dual|sensor.return_mode=dual"
  "last-3-sub-rays|sensor.return_mode=last sensor.sub_rays=3"
  "dual-4-sub-rays-dropouts|sensor.return_mode=dual sensor.sub_rays=4 intensity.dropout_probability=0.01"
)
unchecked_outputs="outputs.occupancy=false outputs.top_view=false"
$every_output && unchecked_outputs=""
for wanted in $only_variants; do
  printf '%s\n' "${variants[@]}" | grep -q "^$wanted|" ||
    { echo "simulation_bytes.sh: no variant '$wanted' (${variants[*]%%|*})" >&2; exit 2; }
done

listing() {
  for scenario in "$root"/scenarios/*.yaml; do
    local name length
    name=$(basename "$scenario" .yaml)
    # A stop-and-go scenario captures only its acquisitions: limit those, not the drive's time.
    if grep -Eq '^[[:space:]]*capture:[[:space:]]*acquisitions' "$scenario"; then
      length=(--acquisitions "$acquisitions")
    else
      length=(--duration "$duration")
    fi
    for variant in "${variants[@]}"; do
      local label=${variant%%|*} overrides="${variant#*|} $unchecked_outputs" file=$scenario
      [ -z "$only_variants" ] || [[ " $only_variants " == *" $label "* ]] || continue
      if [ -n "${overrides// /}" ]; then
        # Beside the original: relative paths in it resolve against its folder.
        file=$(dirname "$scenario")/.simulation-bytes-$$-$name-$label.yaml
        variant_files+=("$file")
        with_overrides "$scenario" $overrides >"$file"
      fi
      for threads in $thread_counts; do
        local out=$work/$name-$label-$threads
        "$zenea" simulate "$file" -o "$out" "${length[@]}" --threads "$threads" >"$work/log" 2>&1 ||
          { cat "$work/log" >&2; echo "simulation_bytes.sh: $name ($label) failed" >&2; exit 1; }
        for output in capture.pcap ground_truth.bin; do
          echo "$name $label threads=$threads $output $(sha256sum <"$out/$output" | cut -d' ' -f1)"
        done
        rm -rf "$out"
      done
    done
  done
}

if [ -z "$check" ]; then
  listing
  exit 0
fi
listing >"$work/now.txt"
# The reference's lines of the variants listed (all of them without --variants).
awk -v only=" $only_variants " 'only == "  " || index(only, " " $2 " ")' "$check" >"$work/then.txt"
if diff -u "$work/then.txt" "$work/now.txt"; then
  echo "simulation_bytes.sh: the same bytes as $check ($(wc -l <"$work/then.txt") outputs)"
else
  echo "simulation_bytes.sh: the outputs above differ from $check" >&2
  exit 1
fi
