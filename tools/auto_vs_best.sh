#!/usr/bin/env bash
# auto against each candidate rendered alone for the same budget (docs/PERFORMANCE.md):
#   tools/auto_vs_best.sh BIN SECONDS scene-name...
# prints, per scene, each run's RMSE and RMSE[0,1] against the scene's 256² reference
# (core/tests/data/S/: mitsuba-256.exr, else vcm-256.exr, else pm-256.exr) and auto's choice.
set -euo pipefail
bin=$1 secs=$2
shift 2
out=$(mktemp -d)
for s in "$@"; do
  d=core/tests/data/$s
  ref=$d/mitsuba-256.exr
  [ -f "$ref" ] || ref=$d/vcm-256.exr
  [ -f "$ref" ] || ref=$d/pm-256.exr
  for i in auto pm vcm bpt pt ppm; do
    extra=()
    case $i in vcm | bpt | ppm) extra=(--spp 1) ;; esac
    "$bin" render "scenes/$s.json" --integrator "$i" "${extra[@]}" --time "$secs" \
      --width 256 --height 256 -o "$out/$i.exr" --stats-json "$out/$i.json" --quiet >/dev/null 2>&1
    m=$("$bin" compare "$out/$i.exr" "$ref" | awk '{print $2, $4}')
    chose=""
    [ "$i" = auto ] && chose=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['auto']['winner'])" "$out/$i.json")
    echo "$s $i $m $chose"
  done
done
rm -rf "$out"
