#!/usr/bin/env bash
# Renders the glTF test models (core/tests/data/gltf-models) for docs/scene-format.md:
#   tools/reference/render_gltf_models.sh target/release/photonfarm docs/images
# Each as a user would: no camera or lights in the file, so the framing camera and the
# default sky, dimmed (--sky) under a sun (--sun) so that the shapes read.
set -euo pipefail
bin=${1:?photonfarm binary}
out=${2:?output folder}
mkdir -p "$out"
models=core/tests/data/gltf-models
for m in crate helmet coated leaf bottle; do
  sky=0.2,0.22,0.25
  # Glass in a uniform sky is invisible (the test's white furnace): a sky map shows it.
  [ "$m" = bottle ] && sky=$PWD/core/tests/data/sky/sky.exr
  "$bin" render "$models/$m.glb" --width 320 --height 240 --spp 64 --sky "$sky" \
    --sun -0.5,-1,-0.3,2.2,2.1,2 -o "/tmp/gltf-$m.exr" --png "$out/gltf-$m.png" >/dev/null 2>&1
  echo "$out/gltf-$m.png"
done
