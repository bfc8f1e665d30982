#!/usr/bin/env bash
# auto's rows in the sweep (docs/ACCURACY.md, issue #29): per scene, auto's candidates at fixed
# effort (1, 4, 16 iterations × 4 spp, 256²) for the Pareto front, then auto at each budget.
#   tools/sweeps/auto_sweep.sh BIN OUT "4,15" scene-name...
# Each scene's sweep goes to OUT/<scene>/; the auto sections of their sweep.md are printed.
set -euo pipefail
bin=$1 out=$2 budgets=$3
shift 3
cd "$(dirname "$0")/../.."
for s in "$@"; do
  d=core/tests/data/$s
  ref=$d/mitsuba-256.exr
  [ -f "$ref" ] || ref=$d/vcm-256.exr
  "$bin" sweep "scenes/$s.json" --reference "$ref" -o "$out/$s" --no-terms \
    --integrator pm,pt,ppm,bpt,vcm,auto --iterations 1,4,16 --spp 4 --time "$budgets" 2>&1 |
    grep -E "auto for|wrote" || true
  echo "## $s"
  sed -n '/^## auto against/,$p' "$out/$s/sweep.md" | grep -E '^\| [0-9]'
done
