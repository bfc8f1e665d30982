#!/usr/bin/env bash
# The subsurface pass's accuracy against time on scenes/subsurface.json (docs/ACCURACY.md §7):
# irradiance points × hierarchy error ε, each render against a dense reference (300k points,
# ε = 0.01) with the same photons and seed, so the error is the point cloud's and the
# hierarchy's alone. Wall and CPU seconds per render (2 threads).
#   bash tools/sweeps/subsurface_sweep.sh [OUT_DIR]
set -euo pipefail
bin=${PF:-target/release/photonfarm}
out=${1:-/tmp/subsurface-sweep}
mkdir -p "$out"
common=(scenes/subsurface.json --width 160 --height 100 --spp 16 -q)
"$bin" render "${common[@]}" --subsurface-points 300000 --subsurface-error 0.01 -o "$out/ref.exr" \
  --stats-json "$out/ref.json"
echo "points,epsilon,wall_s,cpu_s,subsurface_s,rmse,relmse"
for n in 10000 30000 100000; do
  for e in 0.01 0.05 0.2; do
    t=$( { /usr/bin/time -f "%e %U %S" "$bin" render "${common[@]}" --subsurface-points $n \
      --subsurface-error $e -o "$out/r-$n-$e.exr" --stats-json "$out/r-$n-$e.json" ; } 2>&1 | tail -1)
    read -r wall user sys <<<"$t"
    ss=$(python3 -c "import json,sys; j=json.load(open('$out/r-$n-$e.json')); print(round(j['photons']['subsurface_seconds'],3))" 2>/dev/null || echo "?")
    cmp=$("$bin" compare "$out/r-$n-$e.exr" "$out/ref.exr")
    rmse=$(sed -E 's/.*^rmse ([0-9.]+).*/\1/;s/^rmse ([0-9.]+).*/\1/' <<<"$cmp" | head -1)
    rel=$(sed -E 's/.*relmse ([0-9.e-]+).*/\1/' <<<"$cmp" | head -1)
    echo "$n,$e,$wall,$(python3 -c "print(round($user+$sys,2))"),$ss,$rmse,$rel"
  done
done
