#!/usr/bin/env bash
# clang-tidy with the checks of .clang-tidy on the four libraries (sensor_model, scenes, sim,
# mapping); exit 1 on any finding. It lints the unity build's units, so that each library's
# headers (Eigen, Embree, ...) are parsed once per unit instead of once per file: about six
# times less CPU than file by file.
# usage: tools/lint.sh BUILD_DIR  (a unity build configured with CMAKE_EXPORT_COMPILE_COMMANDS=ON;
# tools/test.sh's build/ is one)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:?usage: tools/lint.sh BUILD_DIR}
jobs=${ZENEA_JOBS:-2}
database="$build/compile_commands.json"
[ -f "$database" ] || { echo "lint: $database: missing (configure with -DCMAKE_EXPORT_COMPILE_COMMANDS=ON)"; exit 1; }

# The units of the library targets (unity units and the files kept out of them).
mapfile -t units < <(python3 - "$database" <<'PY'
import json, re, sys
for entry in json.load(open(sys.argv[1])):
    if re.search(r"CMakeFiles/zenea_(sensor|scenes|sim|mapping)\.dir/", entry.get("output", "") + entry["command"]):
        print(entry["file"])
PY
)
[ ${#units[@]} -gt 0 ] || { echo "lint: no library units in $database"; exit 1; }

logs=$(mktemp -d)
trap 'rm -rf "$logs"' EXIT
printf '%s\n' "${units[@]}" |
  xargs -P "$jobs" -I{} sh -c 'clang-tidy -p "$1" --quiet "$2" >"$3/$(echo "$2" | tr / _).log" 2>&1 || true' \
    _ "$build" {} "$logs"
# A finding in a file included by several units is reported once.
findings=$(cat "$logs"/*.log | grep -E '^/.*: (warning|error): ' | sort -u || true)
if [ -n "$findings" ]; then
  echo "$findings"
  echo "lint: $(echo "$findings" | wc -l) finding(s) (checks: $root/.clang-tidy)"
  exit 1
fi
echo "lint: ${#units[@]} units of the four libraries clean"
