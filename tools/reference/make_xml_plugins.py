#!/usr/bin/env python3
"""Writes the meshes of the Mitsuba plugin scenes in core/tests/data/xml-plugins/ (the XML
files themselves are written by hand, as users write them):

- `meshes/sphere.obj`: a 24 × 12 UV sphere of radius 0.5 with positions and faces only (no
  `vn`, no `vt`): Mitsuba computes smooth vertex normals for it;
- `meshes/coloured.ply`: a 9 × 9 height field with float `r g b` per vertex, for the
  `mesh_attribute` texture;
- `meshes/faces.ply`: a 6 × 6 grid of quads (two triangle faces each) with a float `r g b`
  per face, for the `face_color` mesh attribute;
- `mask.png`: a black-and-white opacity mask (an ellipse with two holes) for `mask`;
- `normals.png`: a tangent-space normal map (8-bit RGB, n = 2c − 1) of four pyramids, each
  face tilted 25°, for `normalmap`; `height.png`: an 8-bit grey height map of smooth bumps
  (½ + ½ sin 2πku sin 2πkv, k = 3) for `bumpmap`;
- `meshes/two.serialized`: Mitsuba's serialized format (version 4, zlib-compressed) holding
  two meshes: a triangle (shape 0) and a 32 × 16 torus with normals and texture coordinates in
  double precision (shape 1), with the offset table that `shape_index` reads.

    python3 tools/reference/make_xml_plugins.py core/tests/data/xml-plugins
"""
import math, os, struct, sys, zlib

out = sys.argv[1] if len(sys.argv) > 1 else "core/tests/data/xml-plugins"
os.makedirs(os.path.join(out, "meshes"), exist_ok=True)
nu, nv, r = 24, 12, 0.5
lines = ["# UV sphere without normals (make_xml_plugins.py)"]
lines.append(f"v 0 {r} 0")
for j in range(1, nv):
    th = math.pi * j / nv
    for i in range(nu):
        ph = 2 * math.pi * i / nu
        lines.append(f"v {r * math.sin(th) * math.cos(ph):.6f} {r * math.cos(th):.6f} {r * math.sin(th) * math.sin(ph):.6f}")
lines.append(f"v 0 {-r} 0")
ring = lambda j, i: 2 + (j - 1) * nu + (i % nu)
bottom = 2 + (nv - 1) * nu
for i in range(nu):
    lines.append(f"f 1 {ring(1, i + 1)} {ring(1, i)}")
for j in range(1, nv - 1):
    for i in range(nu):
        a, b, c, d = ring(j, i), ring(j, i + 1), ring(j + 1, i + 1), ring(j + 1, i)
        lines.append(f"f {a} {b} {c}")
        lines.append(f"f {a} {c} {d}")
for i in range(nu):
    lines.append(f"f {ring(nv - 1, i)} {ring(nv - 1, i + 1)} {bottom}")
open(os.path.join(out, "meshes", "sphere.obj"), "w").write("\n".join(lines) + "\n")

# A 9 × 9 height field with a colour per vertex (float r g b, as scanners write them).
n = 9
verts, faces = [], []
for j in range(n):
    for i in range(n):
        u, v = i / (n - 1), j / (n - 1)
        x, z = 2 * u - 1, 2 * v - 1
        y = 0.15 * math.sin(3 * x) * math.cos(2 * z)
        verts.append(f"{x:.6f} {y:.6f} {z:.6f} {0.1 + 0.8 * u:.4f} {0.2 + 0.6 * v:.4f} {0.9 - 0.7 * u * v:.4f}")
for j in range(n - 1):
    for i in range(n - 1):
        a, b, c, d = j * n + i, j * n + i + 1, (j + 1) * n + i + 1, (j + 1) * n + i
        faces += [f"3 {a} {d} {c}", f"3 {a} {c} {b}"]
ply = ["ply", "format ascii 1.0", f"element vertex {len(verts)}", "property float x", "property float y",
       "property float z", "property float r", "property float g", "property float b",
       f"element face {len(faces)}", "property list uchar int vertex_indices", "end_header"] + verts + faces
open(os.path.join(out, "meshes", "coloured.ply"), "w").write("\n".join(ply) + "\n")

# A 6 × 6 grid of quad faces, each with its own colour (float r g b on the face element).
n = 7
verts = [f"{2 * i / (n - 1) - 1:.6f} 0 {2 * j / (n - 1) - 1:.6f}" for j in range(n) for i in range(n)]
faces = []
for j in range(n - 1):
    for i in range(n - 1):
        a, b, c, d = j * n + i, j * n + i + 1, (j + 1) * n + i + 1, (j + 1) * n + i
        r, g, bl = 0.15 + 0.7 * i / (n - 2), 0.15 + 0.7 * j / (n - 2), 0.8 - 0.6 * ((i + j) % 2)
        # Mitsuba's PLY reader takes triangles only: a quad is two faces of one colour.
        faces += [f"3 {a} {d} {c} {r:.4f} {g:.4f} {bl:.4f}", f"3 {a} {c} {b} {r:.4f} {g:.4f} {bl:.4f}"]
ply = ["ply", "format ascii 1.0", f"element vertex {len(verts)}", "property float x", "property float y",
       "property float z", f"element face {len(faces)}", "property list uchar int vertex_indices",
       "property float r", "property float g", "property float b", "end_header"] + verts + faces
open(os.path.join(out, "meshes", "faces.ply"), "w").write("\n".join(ply) + "\n")

# A black-and-white opacity mask (8-bit grey PNG): a ring of holes in an opaque leaf.
W = 64
rows = []
for y in range(W):
    row = bytearray([0])
    for x in range(W):
        u, v = (x + 0.5) / W - 0.5, (y + 0.5) / W - 0.5
        inside = (u / 0.45) ** 2 + (v / 0.3) ** 2 < 1
        hole = math.hypot(u - 0.12, v) < 0.1 or math.hypot(u + 0.18, v + 0.05) < 0.07
        row.append(255 if inside and not hole else 0)
    rows.append(bytes(row))
chunk = lambda k, d: struct.pack(">I", len(d)) + k + d + struct.pack(">I", zlib.crc32(k + d) & 0xFFFFFFFF)
png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", W, W, 8, 0, 0, 0, 0))
       + chunk(b"IDAT", zlib.compress(b"".join(rows), 9)) + chunk(b"IEND", b""))
open(os.path.join(out, "mask.png"), "wb").write(png)


def write_png(name, w, h, colour_type, pixel):
    """An 8-bit PNG (colour type 0: grey, 2: RGB) from pixel(x, y) -> tuple of bytes."""
    raw = b"".join(b"\0" + b"".join(bytes(pixel(x, y)) for x in range(w)) for y in range(h))
    data = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, colour_type, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))
    open(os.path.join(out, name), "wb").write(data)


def pyramid_normal(x, y):
    """Four pyramids in a 2 × 2 grid: each face's normal tilted 25° toward its side."""
    u, v = ((x + 0.5) / 64 * 2) % 1 - 0.5, ((y + 0.5) / 64 * 2) % 1 - 0.5
    t = math.tan(math.radians(25))
    nx, ny = (t if u > 0 else -t, 0.0) if abs(u) > abs(v) else (0.0, t if v < 0 else -t)
    n = (nx, ny, 1.0)
    l = math.sqrt(sum(c * c for c in n))
    return tuple(round(255 * (c / l + 1) / 2) for c in n)


write_png("normals.png", 64, 64, 2, pyramid_normal)
k = 3
write_png("height.png", 64, 64, 0, lambda x, y: (round(255 * (0.5 + 0.5 * math.sin(2 * math.pi * k * (x + 0.5) / 64)
                                                                 * math.sin(2 * math.pi * k * (y + 0.5) / 64))),))

def serialized_mesh(name, positions, normals, uvs, triangles, double):
    """One mesh of Mitsuba's serialized format: header, then the zlib-compressed body."""
    flags = (0x0001 if normals else 0) | (0x0002 if uvs else 0) | (0x2000 if double else 0x1000)
    f = "d" if double else "f"
    body = struct.pack("<I", flags) + name.encode() + b"\0"
    body += struct.pack("<QQ", len(positions), len(triangles))
    for arr in (positions, normals, uvs):
        for v in arr or []:
            body += struct.pack("<" + f * len(v), *v)
    for t in triangles:
        body += struct.pack("<3I", *t)
    return struct.pack("<HH", 0x041C, 4) + zlib.compress(body, 9)


tri = serialized_mesh("tri", [(0, 0, 0), (1, 0, 0), (0, 1, 0)], None, None, [(0, 1, 2)], False)
nu, nv, R, r = 32, 16, 0.35, 0.14
pos, nor, uv, faces = [], [], [], []
for j in range(nv + 1):
    for i in range(nu + 1):
        a, b = 2 * math.pi * i / nu, 2 * math.pi * j / nv
        n = (math.cos(a) * math.cos(b), math.sin(b), math.sin(a) * math.cos(b))
        c = (R * math.cos(a), 0.0, R * math.sin(a))
        pos.append(tuple(c[k] + r * n[k] for k in range(3)))
        nor.append(n)
        uv.append((i / nu, j / nv))
for j in range(nv):
    for i in range(nu):
        k = j * (nu + 1) + i
        faces += [(k, k + nu + 1, k + 1), (k + 1, k + nu + 1, k + nu + 2)]
torus = serialized_mesh("torus", pos, nor, uv, faces, True)
data = tri + torus
data += struct.pack("<QQ", 0, len(tri)) + struct.pack("<I", 2)
open(os.path.join(out, "meshes", "two.serialized"), "wb").write(data)
print(f"wrote {out}/meshes/sphere.obj, meshes/coloured.ply, meshes/faces.ply, mask.png, normals.png, height.png, meshes/two.serialized")
