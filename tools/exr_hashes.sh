#!/usr/bin/env bash
# Renders the bundled scenes under several settings and prints each EXR's SHA-256 prefix, to
# check that a change keeps images bit-identical: run with the old and the new binary, diff.
#   tools/exr_hashes.sh target/release/photonfarm /tmp/hashes-new > new.txt
# Covers pm's settings at full size, every integrator on every bundled scene at 48², the
# farm (two in-process workers, pm and a progressive vcm) and the XML and glTF importers.
set -u
B=$1; O=$2; mkdir -p "$O"; cd "$(dirname "$0")/.."
run() {
  name=$1; shift
  if "$B" render "$@" -o "$O/$name.exr" -q > "$O/$name.log" 2>&1; then
    echo "$name $(sha256sum < "$O/$name.exr" | cut -c1-16)"
  else echo "$name failed: $(tail -n 1 "$O/$name.log")"; fi
}
for s in cornell-box cornell-spheres thin-wall; do run "$s" "scenes/$s.json"; done
run spheres-pre-off scenes/cornell-spheres.json --precomputed off --spp 4
run spheres-nophotons scenes/cornell-spheres.json --no-photons
run spheres-caustic scenes/cornell-spheres.json --term caustic --spp 4
run spheres-indirect scenes/cornell-spheres.json --term indirect --spp 4
run box-g1 scenes/cornell-box.json --spp 8 --gather-rays 1 --k 20 --threads 1
run spheres-proj-off scenes/cornell-spheres.json --projection off --spp 4
run thin-farm scenes/thin-wall.json --spp 4 --workers 2
run thin-local4 scenes/thin-wall.json --spp 4
small="--width 48 --height 48 --spp 2"
for s in scenes/*.json; do
  n=$(basename "$s" .json)
  for i in pm pt lt ppm bpt bpm vcm; do run "$n-$i" "$s" $small --integrator "$i" --iterations 2; done
done
run spheres-vcm-farm scenes/cornell-spheres.json $small --integrator vcm --iterations 3 --workers 2
run spheres-pm-farm scenes/cornell-spheres.json $small --workers 2
for f in core/tests/data/xml/*.xml core/tests/data/gltf/*.gl*; do
  n=$(basename "$f"); run "import-$n" "$f" $small
done
