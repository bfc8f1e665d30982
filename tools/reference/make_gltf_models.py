#!/usr/bin/env python3
"""Writes the glTF models of `core/tests/gltf_models.rs` into `core/tests/data/gltf-models/`,
as exporters write them (one binary .glb each, textures embedded as PNG, no camera and no
lights: a viewer frames them and lights them with its environment):

- `crate.glb`: a box with a base-colour texture of 4 × 4 coloured blocks under
  KHR_texture_transform (offset, a quarter turn), a colour per face (COLOR_0);
- `helmet.glb`: a box with all five core textures: base colour, metallic-roughness (blocks of
  metal and dielectric, two roughnesses), a normal map (blocks tilted four ways and flat),
  occlusion (which a path tracer does not use), emission (two glowing blocks) × factor ×
  KHR_materials_emissive_strength;
- `coated.glb`: a box in KHR_materials_clearcoat and KHR_materials_specular;
- `leaf.glb`: a double-sided quad whose base colour's alpha is an ellipse, alpha mode MASK;
- `bottle.glb`: a closed, faceted 16-sided bottle (a prism, a shoulder, caps) of glass:
  KHR_materials_transmission, _ior and _volume.

Every texture is made of blocks 16 texels wide, so that bilinear filtering leaves a block's
inside constant and the test's oracle can name each block's parameters from (u, v) alone.
The numbers the test checks against are in `BLOCKS` below and repeated in the test.
Standard library only:

    python3 tools/reference/make_gltf_models.py core/tests/data/gltf-models
"""
import json
import math
import os
import struct
import sys
import zlib

out = sys.argv[1] if len(sys.argv) > 1 else "core/tests/data/gltf-models"
os.makedirs(out, exist_ok=True)

N = 4  # blocks per side
B = 16  # texels per block


def png(pixels, w, h):
    """RGBA8 PNG of rows of (r, g, b, a) tuples, top row first."""
    raw = b"".join(b"\x00" + bytes(c for px in row for c in px) for row in pixels)

    def chunk(kind, data):
        c = kind + data
        return struct.pack(">I", len(data)) + c + struct.pack(">I", zlib.crc32(c) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def blocks(fn):
    """A 64 × 64 image whose block (i, j) (i across, j down the image) has colour fn(i, j)."""
    return png([[fn(x // B, y // B) for x in range(N * B)] for y in range(N * B)], N * B, N * B)


def box_faces():
    """A unit cube centred at the origin: per face 4 corners (counter-clockwise seen from
    outside), its normal, and glTF uv (0,0) top-left … (1,1) bottom-right."""
    faces = []
    for axis in range(3):
        for sign in (1, -1):
            n = [0.0, 0.0, 0.0]
            n[axis] = float(sign)
            u = [0.0, 0.0, 0.0]
            v = [0.0, 0.0, 0.0]
            u[(axis + 1) % 3] = 1.0
            v[(axis + 2) % 3] = 1.0
            if sign < 0:
                u, v = v, u
            c = [0.5 * x for x in n]
            corner = lambda a, b: [c[k] + 0.5 * (a * u[k] + b * v[k]) for k in range(3)]
            faces.append(([corner(-1, -1), corner(1, -1), corner(1, 1), corner(-1, 1)], n))
    return faces


class Glb:
    def __init__(self):
        self.bin = bytearray()
        self.views, self.accessors = [], []

    def view(self, data, target=None):
        while len(self.bin) % 4:
            self.bin.append(0)
        v = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data)}
        if target:
            v["target"] = target
        self.bin += data
        self.views.append(v)
        return len(self.views) - 1

    def accessor(self, values, kind, comp=5126):
        flat = [x for v in values for x in (v if isinstance(v, (list, tuple)) else [v])]
        fmt = {5126: "f", 5125: "I"}[comp]
        data = struct.pack("<%d%s" % (len(flat), fmt), *flat)
        a = {"bufferView": self.view(data, 34963 if comp == 5125 else 34962), "componentType": comp,
             "count": len(values), "type": kind}
        if kind == "VEC3" and comp == 5126:
            a["min"] = [min(v[k] for v in values) for k in range(3)]
            a["max"] = [max(v[k] for v in values) for k in range(3)]
        self.accessors.append(a)
        return len(self.accessors) - 1

    def write(self, path, doc):
        doc["asset"] = {"version": "2.0", "generator": "photonfarm make_gltf_models.py"}
        doc["bufferViews"] = self.views
        doc["accessors"] = self.accessors
        while len(self.bin) % 4:
            self.bin.append(0)
        doc["buffers"] = [{"byteLength": len(self.bin)}]
        js = json.dumps(doc, separators=(",", ":")).encode()
        js += b" " * (-len(js) % 4)
        body = (struct.pack("<II", len(js), 0x4E4F534A) + js
                + struct.pack("<II", len(self.bin), 0x004E4942) + bytes(self.bin))
        with open(path, "wb") as f:
            f.write(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)


def mesh_doc(g, prims, materials, images, textures, extensions=()):
    doc = {"scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0, "name": "model"}],
           "meshes": [{"primitives": prims}], "materials": materials}
    if images:
        doc["images"] = [{"bufferView": g.view(p), "mimeType": "image/png"} for p in images]
        doc["samplers"] = [{"magFilter": 9729, "minFilter": 9729}]
        doc["textures"] = [{"source": i, "sampler": 0} for i in textures]
    if extensions:
        doc["extensionsUsed"] = list(extensions)
    return doc


def box_primitive(g, colours=None):
    pos, nrm, uv, col, idx = [], [], [], [], []
    for k, (corners, n) in enumerate(box_faces()):
        base = len(pos)
        pos += corners
        nrm += [n] * 4
        uv += [[0, 1], [1, 1], [1, 0], [0, 0]]
        if colours:
            col += [colours[k]] * 4
        idx += [base, base + 1, base + 2, base, base + 2, base + 3]
    attrs = {"POSITION": g.accessor(pos, "VEC3"), "NORMAL": g.accessor(nrm, "VEC3"),
             "TEXCOORD_0": g.accessor(uv, "VEC2")}
    if colours:
        attrs["COLOR_0"] = g.accessor(col, "VEC3")
    return {"attributes": attrs, "indices": g.accessor(idx, "SCALAR", 5125), "material": 0}


def srgb8(linear):
    s = linear * 12.92 if linear <= 0.0031308 else 1.055 * linear ** (1 / 2.4) - 0.055
    return max(0, min(255, round(s * 255)))


# The blocks' parameters (linear), indexed [j][i] (j down the image). The test holds a copy.
CRATE_COLOURS = [[(0.8, 0.2, 0.1), (0.1, 0.6, 0.2), (0.2, 0.3, 0.9), (0.9, 0.8, 0.1)],
                 [(0.5, 0.5, 0.5), (0.9, 0.4, 0.7), (0.1, 0.8, 0.8), (0.6, 0.3, 0.1)],
                 [(0.3, 0.9, 0.4), (0.7, 0.7, 0.2), (0.2, 0.1, 0.5), (0.95, 0.95, 0.95)],
                 [(0.4, 0.2, 0.6), (0.05, 0.05, 0.05), (0.8, 0.5, 0.3), (0.3, 0.5, 0.7)]]
FACE_COLOURS = [(1, 1, 1), (1, 0.5, 0.5), (0.5, 1, 0.5), (0.5, 0.5, 1), (1, 1, 0.25), (0.75, 0.75, 0.75)]


def crate():
    g = Glb()
    tex = blocks(lambda i, j: tuple(srgb8(c) for c in CRATE_COLOURS[j][i]) + (255,))
    mat = {"name": "crate", "pbrMetallicRoughness": {
        "baseColorTexture": {"index": 0, "extensions": {"KHR_texture_transform": {
            "offset": [0.25, 0.5], "rotation": math.pi / 2, "scale": [1, 1]}}},
        "metallicFactor": 0, "roughnessFactor": 0.6}}
    doc = mesh_doc(g, [box_primitive(g, FACE_COLOURS)], [mat], [tex], [0], ["KHR_texture_transform"])
    g.write(os.path.join(out, "crate.glb"), doc)


# helmet: metallic (blue) and roughness (green) per block; normal-map tilt per block.
METALLIC = [[0, 1, 0, 1], [1, 0, 1, 0], [0, 0, 1, 1], [1, 1, 0, 0]]
ROUGHNESS = [[0.5, 0.5, 0.8, 0.8], [0.8, 0.5, 0.5, 0.8], [0.5, 0.8, 0.8, 0.5], [0.8, 0.8, 0.5, 0.5]]
TILT = [[(0, 0), (0.4, 0), (0, 0.4), (-0.4, 0)], [(0, -0.4), (0, 0), (0.3, 0.3), (-0.3, 0.3)],
        [(0.4, 0), (0, 0), (0, -0.4), (0, 0.4)], [(-0.3, -0.3), (0.3, -0.3), (0, 0), (0.4, 0)]]
EMISSIVE = [[0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0.5, 0]]
HELMET_BASE = [[(0.9, 0.7, 0.3), (0.8, 0.8, 0.8), (0.3, 0.5, 0.8), (0.9, 0.3, 0.3)],
               [(0.6, 0.6, 0.6), (0.2, 0.2, 0.2), (0.95, 0.6, 0.4), (0.4, 0.8, 0.4)],
               [(0.7, 0.4, 0.9), (0.5, 0.7, 0.9), (0.8, 0.8, 0.3), (0.6, 0.4, 0.3)],
               [(0.9, 0.9, 0.9), (0.3, 0.3, 0.3), (0.5, 0.2, 0.2), (0.2, 0.6, 0.6)]]
EMISSIVE_FACTOR = [1.0, 0.75, 0.5]
EMISSIVE_STRENGTH = 2.0


def byte(x):
    return max(0, min(255, round(x * 255)))


def normal_texel(tx, ty):
    z = math.sqrt(max(0.0, 1 - tx * tx - ty * ty))
    return (byte(0.5 * tx + 0.5), byte(0.5 * ty + 0.5), byte(0.5 * z + 0.5), 255)


def helmet():
    g = Glb()
    base = blocks(lambda i, j: tuple(srgb8(c) for c in HELMET_BASE[j][i]) + (255,))
    mr = blocks(lambda i, j: (0, byte(ROUGHNESS[j][i]), byte(METALLIC[j][i]), 255))
    normal = blocks(lambda i, j: normal_texel(*TILT[j][i]))
    occlusion = blocks(lambda i, j: (byte(0.3 + 0.2 * ((i + j) % 3)), 0, 0, 255))
    emissive = blocks(lambda i, j: tuple(srgb8(EMISSIVE[j][i]) for _ in range(3)) + (255,))
    mat = {"name": "helmet", "pbrMetallicRoughness": {
        "baseColorTexture": {"index": 0}, "metallicRoughnessTexture": {"index": 1},
        "metallicFactor": 1, "roughnessFactor": 1},
        "normalTexture": {"index": 2, "scale": 1}, "occlusionTexture": {"index": 3},
        "emissiveTexture": {"index": 4}, "emissiveFactor": EMISSIVE_FACTOR,
        "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": EMISSIVE_STRENGTH}}}
    doc = mesh_doc(g, [box_primitive(g)], [mat], [base, mr, normal, occlusion, emissive],
                   [0, 1, 2, 3, 4], ["KHR_materials_emissive_strength"])
    g.write(os.path.join(out, "helmet.glb"), doc)


def coated():
    g = Glb()
    mat = {"name": "coated", "pbrMetallicRoughness": {
        "baseColorFactor": [0.7, 0.2, 0.1, 1], "metallicFactor": 0, "roughnessFactor": 0.7},
        "extensions": {"KHR_materials_clearcoat": {"clearcoatFactor": 0.8, "clearcoatRoughnessFactor": 0.5},
                       "KHR_materials_specular": {"specularFactor": 0.6, "specularColorFactor": [1, 0.8, 0.6]}}}
    doc = mesh_doc(g, [box_primitive(g)], [mat], [], [],
                   ["KHR_materials_clearcoat", "KHR_materials_specular"])
    g.write(os.path.join(out, "coated.glb"), doc)


LEAF = (0.5, 0.5, 0.4, 0.25)  # ellipse centre (u, v) and half-axes, glTF uv
LEAF_COLOUR = (0.2, 0.6, 0.15)


def leaf():
    g = Glb()
    W = 128
    cu, cv, au, av = LEAF

    def texel(x, y):
        u, v = (x + 0.5) / W, (y + 0.5) / W
        inside = ((u - cu) / au) ** 2 + ((v - cv) / av) ** 2 < 1
        return tuple(srgb8(c) for c in LEAF_COLOUR) + (255 if inside else 0,)

    tex = png([[texel(x, y) for x in range(W)] for y in range(W)], W, W)
    # A unit quad in the plane facing (1, 1, 1), uv (0,0) top-left.
    n = [1 / math.sqrt(3)] * 3
    a = [1 / math.sqrt(2), -1 / math.sqrt(2), 0]
    b = [n[1] * a[2] - n[2] * a[1], n[2] * a[0] - n[0] * a[2], n[0] * a[1] - n[1] * a[0]]
    corner = lambda s, t: [0.5 * (s * a[k] + t * b[k]) for k in range(3)]
    pos = [corner(-1, -1), corner(1, -1), corner(1, 1), corner(-1, 1)]
    prim = {"attributes": {"POSITION": g.accessor(pos, "VEC3"), "NORMAL": g.accessor([n] * 4, "VEC3"),
                           "TEXCOORD_0": g.accessor([[0, 1], [1, 1], [1, 0], [0, 0]], "VEC2")},
            "indices": g.accessor([0, 1, 2, 0, 2, 3], "SCALAR", 5125), "material": 0}
    mat = {"name": "leaf", "doubleSided": True, "alphaMode": "MASK", "alphaCutoff": 0.5,
           "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0,
                                    "roughnessFactor": 0.9}}
    g.write(os.path.join(out, "leaf.glb"), mesh_doc(g, [prim], [mat], [tex], [0]))


def bottle():
    g = Glb()
    k, r, h, neck = 16, 0.3, 1.0, 0.12
    pos, nrm, idx = [], [], []
    rings = [(-h / 2, r), (h / 4, r), (h / 2, neck)]
    for y, rad in rings:
        for s in range(k):
            t = 2 * math.pi * s / k
            pos.append([rad * math.cos(t), y, rad * math.sin(t)])
            nrm.append([math.cos(t), 0.0, math.sin(t)])
    for ring in range(len(rings) - 1):
        for s in range(k):
            a, b = ring * k + s, ring * k + (s + 1) % k
            idx += [a, b + k, b, a, a + k, b + k]
    for y, sign, ring in ((-h / 2, -1, 0), (h / 2, 1, len(rings) - 1)):
        c = len(pos)
        pos.append([0.0, y, 0.0])
        nrm.append([0.0, float(sign), 0.0])
        cap = []
        for s in range(k):
            cap.append(len(pos))
            pos.append(list(pos[ring * k + s]))
            nrm.append([0.0, float(sign), 0.0])
        for s in range(k):
            a, b = cap[s], cap[(s + 1) % k]
            idx += [c, b, a] if sign > 0 else [c, a, b]
    # No NORMAL: glTF then asks for flat normals, the faceted bottle a viewer shows.
    prim = {"attributes": {"POSITION": g.accessor(pos, "VEC3")},
            "indices": g.accessor(idx, "SCALAR", 5125), "material": 0}
    mat = {"name": "glass", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0,
                                                     "roughnessFactor": 0},
           "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1},
                          "KHR_materials_ior": {"ior": 1.5},
                          "KHR_materials_volume": {"thicknessFactor": 0.3}}}
    doc = mesh_doc(g, [prim], [mat], [], [],
                   ["KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_volume"])
    g.write(os.path.join(out, "bottle.glb"), doc)


crate()
helmet()
coated()
leaf()
bottle()
print(f"wrote {out}: crate.glb, helmet.glb, coated.glb, leaf.glb, bottle.glb")
