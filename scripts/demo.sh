#!/usr/bin/env bash
# The demo: installs the dependencies, builds, simulates an Env 1 power-line flight with arc
# noise (pcd_simulate), filters it (pcd_filter: filtered clouds, OctoMap, metrics, before/after
# picture) and scores the result against the simulator's labels (pcd_evaluate).
# Outputs go to ${ARCFILTER_DEMO_DIR:-out/demo}. Needs no ../shared data.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${ARCFILTER_BUILD_DIR:-$root/build}
out=${ARCFILTER_DEMO_DIR:-$root/out/demo}
"$root/scripts/install_deps.sh"
ARCFILTER_TARGETS="pcd_simulate pcd_filter pcd_evaluate pcd_snapshot" "$root/scripts/build.sh"
rm -rf "$out"
mkdir -p "$out"
echo "== pcd_simulate: Env 1 flight, seed 1 (1,160 scans at 10 Hz)"
"$build/apps/pcd_simulate" --env 1 --seed 1 --output-dir "$out/raw"
echo "== pcd_filter: the default filter, ratf (range-aware temporal; --filter tprf for the paper's)"
"$build/apps/pcd_filter" "$out/raw" --output-dir "$out/filtered" --map "$out/map.bt" \
  --metrics "$out/metrics.json" --snapshot "$out/before_after.png"
echo "== pcd_evaluate: against the simulator's arc labels, voxels at 1 m"
"$build/apps/pcd_evaluate" --raw "$out/raw" --filtered "$out/filtered" --map "$out/map.bt" | tee "$out/evaluation.txt"
"$build/apps/pcd_evaluate" --raw "$out/raw" --filtered "$out/filtered" --map "$out/map.bt" --json > "$out/evaluation.json"
cat <<MSG
== outputs
raw scans:        $out/raw (manifest.json beside them)
filtered scans:   $out/filtered
map:              $out/map.bt
metrics:          $out/metrics.json
before/after:     $out/before_after.png
evaluation:       $out/evaluation.txt, $out/evaluation.json
MSG
