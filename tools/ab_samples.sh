#!/usr/bin/env bash
# Camera samples per CPU-second of two builds, alternated run by run (the machine's speed
# drifts over a session: only alternated runs compare). docs/PERFORMANCE.md, issue #29.
#   tools/ab_samples.sh OLD_BIN NEW_BIN [runs] [scene ...]
# Renders each scene at 256², 1 spp × 16 iterations with vcm and bpt; CPU-s = user + sys; ends with
# the old/new ratios of the mean and of the median CPU-s per scene and integrator.
set -eu
old=$1; new=$2; runs=${3:-3}; shift $(( $# < 3 ? $# : 3 ))
scenes=("$@"); [ ${#scenes[@]} -gt 0 ] || scenes=(scenes/cornell-box.json scenes/cornell-spheres.json)
cd "$(dirname "$0")/.."
out=$(mktemp -d)
for s in "${scenes[@]}"; do
  for i in $(seq "$runs"); do
    for which in old new; do
      bin=${!which}
      for integ in vcm bpt; do
        /usr/bin/time -f "%e %U %S" -o "$out/t" "$bin" render "$s" --integrator "$integ" \
          --width 256 --height 256 --spp 1 --iterations 16 -o "$out/x.exr" --quiet > /dev/null
        read -r wall user sys < "$out/t"
        awk -v s="$(basename "$s" .json)" -v b="$which" -v i="$integ" -v w="$wall" -v u="$user" -v y="$sys" \
          'BEGIN { c = u + y; printf "%s %s %s wall %.2f cpu %.2f samples/cpu-s %.0fk\n", s, b, i, w, c, 1048576 / c / 1000 }' |
          tee -a "$out/runs"
      done
    done
  done
done
# Per scene and integrator: the old build's mean CPU-s over the new's (the ratio of samples per
# CPU-second), and the same of the medians.
echo "summary (old/new CPU-s: means, medians)"
sort -k1,1 -k3,3 -k2,2 -k7,7n "$out/runs" | awk '
  { k = $1 " " $3; v[k, $2, ++n[k, $2]] = $7; sum[k, $2] += $7; keys[k] = 1 }
  function median(k, b,   m) { m = n[k, b]; return m % 2 ? v[k, b, (m + 1) / 2] : (v[k, b, m / 2] + v[k, b, m / 2 + 1]) / 2 }
  END { for (k in keys) printf "%s: %.2f× on the means, %.2f× on the medians\n", k,
        (sum[k, "old"] / n[k, "old"]) / (sum[k, "new"] / n[k, "new"]), median(k, "old") / median(k, "new") }' | sort
rm -rf "$out"
