#!/usr/bin/env bash
# Renders the glTF test models (core/tests/data/gltf-models) for docs/scene-format.md:
#   tools/reference/render_gltf_models.sh target/release/photonfarm docs/images
# Each as a user would: no camera or lights in the file, so the framing camera and the
# default sky; a sun is added (--sun) so that the shapes read.
set -euo pipefail
bin=${1:?photonfarm binary}
out=${2:?output folder}
mkdir -p "$out"
models=core/tests/data/gltf-models
for m in crate helmet coated leaf bottle; do
  "$bin" render "$models/$m.glb" --width 320 --height 240 --spp 64 \
    --sun -0.5,-1,-0.3,1.5,1.4,1.3 -o "/tmp/gltf-$m.exr" --png "$out/gltf-$m.png" 2>/dev/null
  echo "$out/gltf-$m.png"
done
