#!/usr/bin/env python3
"""Writes the glTF test scene and its photonfarm JSON twin into `core/tests/data/gltf/`:

- `scene.gltf` + `scene.bin` + `checker.png`: external buffer and image;
- `scene.glb`: the same scene in one binary file, the texture embedded in a bufferView;
- `embedded.gltf`: the same again with the buffer and the image as base64 `data:` URIs;
- `twin.json` + `*.obj`: the same scene written by hand in photonfarm's own format, with the
  meshes as OBJ files, the materials as the importer's documented mapping gives them, and the
  lights and camera in photonfarm's units.

The scene: a small room (textured floor, walls, ceiling), an emissive ceiling panel, a metal
cube under a two-level node hierarchy (parent translation, child rotation and scale), a thin
glass pane, a KHR point light and a spot light. Every number is exact in binary (or computed
with f32 rounding, as the importer computes it), so the two files must render the same image
bit for bit. Standard library only:

    python3 tools/reference/make_gltf.py core/tests/data/gltf
"""
import base64
import json
import os
import shutil
import struct
import sys

out = sys.argv[1] if len(sys.argv) > 1 else "core/tests/data/gltf"
os.makedirs(out, exist_ok=True)
here = os.path.dirname(os.path.abspath(__file__))
checker = os.path.join(here, "..", "..", "core", "tests", "data", "sky", "checker.png")
shutil.copyfile(checker, os.path.join(out, "checker.png"))
png = open(checker, "rb").read()


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def f32_degrees(rad):
    # Rust's f32::to_degrees: x * (180 / π as f32), rounded to f32. The product of two f32
    # values is exact in a double, so rounding it once gives the f32 product.
    return f32(f32(rad) * f32(57.2957795130823208767981548141051703))


def quad(p0, p1, p2, p3, uv=((0, 0), (1, 0), (1, 1), (0, 1))):
    """Corners counter-clockwise seen from the front; glTF uv (v down)."""
    return {"pos": [p0, p1, p2, p3], "uv": list(uv), "idx": [0, 1, 2, 0, 2, 3]}


def cube():
    pos, nrm, idx = [], [], []
    for axis in range(3):
        for sign in (1, -1):
            n = [0, 0, 0]
            n[axis] = sign
            u = [0, 0, 0]
            v = [0, 0, 0]
            u[(axis + 1) % 3] = 1
            v[(axis + 2) % 3] = 1
            if sign < 0:
                u, v = v, u
            base = len(pos)
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                pos.append([n[k] + a * u[k] + b * v[k] for k in range(3)])
                nrm.append(n)
            idx += [base, base + 1, base + 2, base, base + 2, base + 3]
    return {"pos": pos, "nrm": nrm, "idx": idx}


meshes = [
    ("floor", quad([-1, 0, 1], [1, 0, 1], [1, 0, -1], [-1, 0, -1], ((0, 2), (2, 2), (2, 0), (0, 0))), "floor"),
    ("back", quad([-1, 0, -1], [1, 0, -1], [1, 2, -1], [-1, 2, -1]), "wall"),
    ("left", quad([-1, 0, 1], [-1, 0, -1], [-1, 2, -1], [-1, 2, 1]), "red"),
    ("ceiling", quad([-1, 2, -1], [1, 2, -1], [1, 2, 1], [-1, 2, 1]), "wall"),
    ("lamp", quad([-0.25, 1.9921875, -0.25], [0.25, 1.9921875, -0.25], [0.25, 1.9921875, 0.25], [-0.25, 1.9921875, 0.25]), "lamp"),
    ("pane", quad([-0.75, 0, 0.25], [-0.25, 0, 0.25], [-0.25, 1, 0.25], [-0.75, 1, 0.25]), "glass"),
    ("cube", cube(), "metal"),
]
materials = {
    "floor": {
        "name": "floor",
        "pbrMetallicRoughness": {"baseColorFactor": [0.75, 0.75, 0.75, 1], "baseColorTexture": {"index": 0},
                                 "metallicFactor": 0, "roughnessFactor": 0.625},
    },
    "wall": {"name": "wall", "pbrMetallicRoughness": {"baseColorFactor": [0.625, 0.5, 0.375, 1], "metallicFactor": 0, "roughnessFactor": 1}},
    "red": {"name": "red", "pbrMetallicRoughness": {"baseColorFactor": [0.625, 0.125, 0.125, 1], "metallicFactor": 0, "roughnessFactor": 1}},
    "lamp": {
        "name": "lamp",
        "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0, "roughnessFactor": 1},
        "emissiveFactor": [1, 0.875, 0.75],
        "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 12}},
    },
    "glass": {
        "name": "glass",
        "doubleSided": True,
        "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0, "roughnessFactor": 0},
        "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1}, "KHR_materials_ior": {"ior": 1.5}},
    },
    "metal": {"name": "metal", "pbrMetallicRoughness": {"baseColorFactor": [0.875, 0.75, 0.5, 1], "metallicFactor": 1, "roughnessFactor": 0.375}},
}
mat_names = list(materials)

# Binary buffer: per mesh POSITION, [NORMAL], TEXCOORD_0 (when it has uv), indices (u16).
blob = bytearray()
views, accessors, gltf_meshes = [], [], []


def add_view(data, target):
    while len(blob) % 4:
        blob.append(0)
    views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data), "target": target})
    blob.extend(data)
    return len(views) - 1


def add_accessor(values, kind, comp=5126, target=34962):
    if comp == 5126:
        data = b"".join(struct.pack("<" + "f" * len(v), *v) for v in values)
    else:
        data = struct.pack("<" + "H" * len(values), *values)
    acc = {"bufferView": add_view(data, target), "componentType": comp, "count": len(values), "type": kind}
    if kind == "VEC3":
        acc["min"] = [min(v[k] for v in values) for k in range(3)]
        acc["max"] = [max(v[k] for v in values) for k in range(3)]
    accessors.append(acc)
    return len(accessors) - 1


for name, m, mat in meshes:
    attrs = {"POSITION": add_accessor(m["pos"], "VEC3")}
    if "nrm" in m:
        attrs["NORMAL"] = add_accessor(m["nrm"], "VEC3")
    if "uv" in m:
        attrs["TEXCOORD_0"] = add_accessor(m["uv"], "VEC2")
    ind = add_accessor(m["idx"], "SCALAR", comp=5123, target=34963)
    gltf_meshes.append({"name": name, "primitives": [{"attributes": attrs, "indices": ind, "material": mat_names.index(mat)}]})
geometry_end = len(blob)

# Nodes: the room's meshes at the root; the cube under parent (translation) → child (a 90°
# turn about y with scale ½, as an exact matrix); the camera; the lights.
nodes = [{"name": name, "mesh": i} for i, (name, _, _) in enumerate(meshes) if name != "cube"]
cube_index = [n for n, _, _ in meshes].index("cube")
nodes.append({"name": "cube-parent", "translation": [0.375, 0.5, -0.375], "children": [len(nodes) + 1]})
nodes.append({"name": "cube", "mesh": cube_index, "matrix": [0, 0, -0.5, 0, 0, 0.5, 0, 0, 0.5, 0, 0, 0, 0, 0, 0, 1]})
nodes.append({"name": "camera", "camera": 0, "translation": [0, 1, 3.375]})
nodes.append({"name": "bulb", "translation": [0.5, 1.5, 0.5], "extensions": {"KHR_lights_punctual": {"light": 0}}})
# Local −z turned to −y by an exact matrix: columns x → x, y → −z, z → y.
nodes.append({"name": "spot", "matrix": [1, 0, 0, 0, 0, 0, -1, 0, 0, 1, 0, 0, -0.5, 1.75, 0.5, 1],
              "extensions": {"KHR_lights_punctual": {"light": 1}}})

yfov, aspect = 0.75, 1.5
lights = [
    {"type": "point", "color": [1, 0.875, 0.75], "intensity": 0.5},
    {"type": "spot", "color": [0.5, 0.75, 1], "intensity": 2, "spot": {"innerConeAngle": 0.25, "outerConeAngle": 0.5}},
]


def document(buffer, image):
    doc = {
        "asset": {"version": "2.0", "generator": "photonfarm tools/reference/make_gltf.py"},
        "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_emissive_strength", "KHR_materials_transmission", "KHR_materials_ior"],
        "scene": 0,
        "scenes": [{"nodes": list(range(len(nodes)))[: len(nodes)]}],
        "nodes": nodes,
        "meshes": gltf_meshes,
        "materials": [materials[k] for k in mat_names],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"wrapS": 10497, "wrapT": 10497}],
        "images": [image],
        "accessors": accessors,
        "bufferViews": list(views),
        "buffers": [buffer],
        "cameras": [{"type": "perspective", "perspective": {"yfov": yfov, "aspectRatio": aspect, "znear": 0.01}}],
        "extensions": {"KHR_lights_punctual": {"lights": lights}},
    }
    # The cube's child node is reached through its parent, not listed at the root.
    child = [i for i, n in enumerate(nodes) if n["name"] == "cube"][0]
    doc["scenes"][0]["nodes"] = [i for i in range(len(nodes)) if i != child]
    return doc


geometry = bytes(blob[:geometry_end])
with open(os.path.join(out, "scene.bin"), "wb") as f:
    f.write(geometry)
with open(os.path.join(out, "scene.gltf"), "w") as f:
    json.dump(document({"uri": "scene.bin", "byteLength": len(geometry)}, {"uri": "checker.png"}), f, indent=1)
with open(os.path.join(out, "embedded.gltf"), "w") as f:
    uri = "data:application/octet-stream;base64," + base64.b64encode(geometry).decode()
    img = "data:image/png;base64," + base64.b64encode(png).decode()
    json.dump(document({"uri": uri, "byteLength": len(geometry)}, {"uri": img}), f, indent=1)

# GLB: the image appended to the binary chunk, read through a bufferView.
glb_blob = bytearray(geometry)
while len(glb_blob) % 4:
    glb_blob.append(0)
image_view = len(views)
views.append({"buffer": 0, "byteOffset": len(glb_blob), "byteLength": len(png)})
glb_blob.extend(png)
while len(glb_blob) % 4:
    glb_blob.append(0)
doc = document({"byteLength": len(glb_blob)}, {"bufferView": image_view, "mimeType": "image/png"})
js = json.dumps(doc).encode()
while len(js) % 4:
    js += b" "
glb = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(js) + 8 + len(glb_blob))
glb += struct.pack("<II", len(js), 0x4E4F534A) + js
glb += struct.pack("<II", len(glb_blob), 0x004E4942) + bytes(glb_blob)
with open(os.path.join(out, "scene.glb"), "wb") as f:
    f.write(glb)
views.pop()

# The twin, in photonfarm JSON: meshes as OBJ (v up: vt = 1 − v), and the materials,
# lights and camera as docs/scene-format.md's glTF table maps them.
for name, m, _ in meshes:
    with open(os.path.join(out, f"{name}.obj"), "w") as f:
        f.write(f"# {name}: the glTF test scene's mesh, written by make_gltf.py\n")
        for p in m["pos"]:
            f.write("v %r %r %r\n" % tuple(float(x) for x in p))
        for t in m.get("uv", []):
            f.write("vt %r %r\n" % (float(t[0]), 1.0 - float(t[1])))
        for n in m.get("nrm", []):
            f.write("vn %r %r %r\n" % tuple(float(x) for x in n))
        i = m["idx"]
        for k in range(0, len(i), 3):
            def corner(v):
                v += 1
                if "uv" in m and "nrm" in m:
                    return f"{v}/{v}/{v}"
                if "uv" in m:
                    return f"{v}/{v}"
                if "nrm" in m:
                    return f"{v}//{v}"
                return f"{v}"
            f.write("f %s %s %s\n" % (corner(i[k]), corner(i[k + 1]), corner(i[k + 2])))


def key(k):
    return f"{mat_names.index(k)}-{materials[k]['name']}"


twin_materials = {
    key("floor"): {"pbr": {"base_colour": {"texture": "checker.png", "scale": [0.75, 0.75, 0.75]}, "metallic": 0, "roughness": 0.625}},
    key("wall"): {"pbr": {"base_colour": [0.625, 0.5, 0.375], "metallic": 0, "roughness": 1}},
    key("red"): {"pbr": {"base_colour": [0.625, 0.125, 0.125], "metallic": 0, "roughness": 1}},
    key("lamp"): {"pbr": {"base_colour": [0, 0, 0], "metallic": 0, "roughness": 1}},
    key("glass"): {"thin_dielectric": {"ior": 1.5, "tint": [1, 1, 1]}},
    key("metal"): {"pbr": {"base_colour": [0.875, 0.75, 0.5], "metallic": 1, "roughness": 0.375}},
}
objects = []
for name, m, mat in meshes:
    if name == "cube":
        continue
    o = {"shape": {"mesh": {"file": f"{name}.obj"}}, "material": key(mat), "two_sided": mat == "glass"}
    if mat == "lamp":
        o["emission"] = [12, 10.5, 9]
    objects.append(o)
# parent · child, exact: rotation·scale columns with the parent's translation.
objects.append({"shape": {"mesh": {"file": "cube.obj"}}, "material": key("metal"), "two_sided": False,
                "transform": {"matrix": [[0, 0, 0.5, 0.375], [0, 0.5, 0, 0.5], [-0.5, 0, 0, -0.375], [0, 0, 0, 1]]}})
twin = {
    "camera": {"eye": [0, 1, 3.375], "target": [0, 1, 2.375], "up": [0, 1, 0], "fov_deg": f32_degrees(yfov),
               "width": 640, "height": round(640 / f32(aspect))},
    "materials": twin_materials,
    "objects": objects,
    "lights": [
        {"point": {"position": [0.5, 1.5, 0.5], "intensity": [0.5, 0.4375, 0.375]}},
        {"spot": {"position": [-0.5, 1.75, 0.5], "target": [-0.5, 0.75, 0.5], "intensity": [1, 1.5, 2],
                  "cone_deg": f32_degrees(0.5), "falloff_start_deg": f32_degrees(0.25)}},
    ],
}
with open(os.path.join(out, "twin.json"), "w") as f:
    json.dump(twin, f, indent=1)
print(f"wrote {out}: scene.gltf, scene.bin, scene.glb, embedded.gltf, twin.json and OBJs")
