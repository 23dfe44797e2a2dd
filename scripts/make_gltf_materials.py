#!/usr/bin/env python3
"""Writes assets/gltf_materials.glb, a Khronos-style material test model for Glint's glTF
import, using only the standard library (deterministic: the same bytes every run):

- a 5 x 5 grid of spheres in the manner of Khronos' MetalRoughSpheres: metallicFactor
  0, 0.25, 0.5, 0.75, 1 from the bottom row up, roughnessFactor 0 to 1 from left to right;
- a sphere whose metallicRoughnessTexture runs in bands (blue = metallic, green = roughness),
  sampled with mirrored repeat;
- an alpha-tested leaf screen (alphaMode MASK, doubleSided): a grid of round holes cut out of
  a plane by the base colour texture's alpha;
- an emissive panel whose emissiveTexture (sRGB) writes a striped pattern, with
  KHR_materials_emissive_strength;
- a single-sided (doubleSided false) card facing the camera, a back face turned away.

    python3 scripts/make_gltf_materials.py assets/gltf_materials.glb
"""

import json
import math
import struct
import sys
import zlib
from pathlib import Path


def png_rgba(width, height, pixel):
    """An 8-bit RGBA PNG; pixel(x, y) gives (r, g, b, a) with row 0 at the top."""
    rows = bytearray()
    for y in range(height):
        rows.append(0)
        for x in range(width):
            rows.extend(pixel(x, y))

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n"
    png += chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(bytes(rows), 9))
    png += chunk(b"IEND", b"")
    return png


def uv_sphere(rings, segments):
    """Unit sphere: positions, normals, texture coordinates and counter-clockwise triangles."""
    pos, nrm, uv, tris = [], [], [], []
    for r in range(rings + 1):
        theta = math.pi * r / rings
        for s in range(segments + 1):
            phi = 2.0 * math.pi * s / segments
            p = (math.sin(theta) * math.sin(phi), math.cos(theta), math.sin(theta) * math.cos(phi))
            pos.append(p)
            nrm.append(p)
            uv.append((s / segments, r / rings))
    for r in range(rings):
        for s in range(segments):
            a = r * (segments + 1) + s
            b = a + segments + 1
            if r > 0:
                tris.append((a, b, a + 1))
            if r < rings - 1:
                tris.append((a + 1, b, b + 1))
    return pos, nrm, uv, tris


def quad(w, h):
    """A w x h quad in the xy plane facing +z, texture coordinates over the whole image."""
    x, y = w / 2, h / 2
    pos = [(-x, -y, 0.0), (x, -y, 0.0), (x, y, 0.0), (-x, y, 0.0)]
    nrm = [(0.0, 0.0, 1.0)] * 4
    uv = [(0.0, 1.0), (1.0, 1.0), (1.0, 0.0), (0.0, 0.0)]
    return pos, nrm, uv, [(0, 1, 2), (0, 2, 3)]


class Builder:
    def __init__(self):
        self.bin = bytearray()
        self.views, self.accessors = [], []
        # Accessors by mesh: primitives of the same shape share them (one copy in the file).
        self.shared = {}

    def view(self, data):
        while len(self.bin) % 4:
            self.bin.append(0)
        self.views.append({"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data)})
        self.bin.extend(data)
        return len(self.views) - 1

    def floats(self, rows, kind):
        data = b"".join(struct.pack("<%df" % len(r), *r) for r in rows)
        acc = {"bufferView": self.view(data), "componentType": 5126, "count": len(rows), "type": kind}
        if kind == "VEC3":
            acc["min"] = [min(r[k] for r in rows) for k in range(3)]
            acc["max"] = [max(r[k] for r in rows) for k in range(3)]
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def indices(self, tris):
        data = b"".join(struct.pack("<3H", *t) for t in tris)
        self.accessors.append(
            {"bufferView": self.view(data), "componentType": 5123, "count": 3 * len(tris), "type": "SCALAR"}
        )
        return len(self.accessors) - 1

    def primitive(self, mesh, material):
        if id(mesh) not in self.shared:
            pos, nrm, uv, tris = mesh
            # The mesh itself is kept too, so its id cannot be reused by another.
            self.shared[id(mesh)] = (
                mesh,
                {
                    "POSITION": self.floats(pos, "VEC3"),
                    "NORMAL": self.floats(nrm, "VEC3"),
                    "TEXCOORD_0": self.floats(uv, "VEC2"),
                },
                self.indices(tris),
            )
        _, attributes, indices = self.shared[id(mesh)]
        return {"attributes": dict(attributes), "indices": indices, "material": material}


def main(out):
    b = Builder()
    materials, meshes, nodes = [], [], []
    sphere = uv_sphere(24, 48)
    # The grid: one mesh per material (a glTF mesh carries its material), spheres of radius 0.4.
    for row in range(5):
        for col in range(5):
            metallic, roughness = row / 4, col / 4
            materials.append({
                "name": "metallic %.2f roughness %.2f" % (metallic, roughness),
                "doubleSided": False,
                "pbrMetallicRoughness": {
                    "baseColorFactor": [0.95, 0.64, 0.34, 1.0],
                    "metallicFactor": metallic,
                    "roughnessFactor": roughness,
                },
            })
            meshes.append({"primitives": [b.primitive(sphere, len(materials) - 1)]})
            nodes.append({
                "name": "sphere m%d r%d" % (row, col),
                "mesh": len(meshes) - 1,
                "translation": [(col - 2) * 1.0, 0.5 + row * 1.0, 0.0],
                "scale": [0.4, 0.4, 0.4],
            })

    def image(png):
        return {"bufferView": b.view(png), "mimeType": "image/png"}

    # Bands in u: metallic (blue) alternates 0 / 1, roughness (green) ramps up in v.
    mr_png = png_rgba(64, 64, lambda x, y: (0, int(255 * (1 - y / 63)), 255 if (x // 8) % 2 else 0, 255))
    # The leaf screen: opaque green with round holes (alpha 0) on an 8 x 8 grid.
    def leaf(x, y):
        cx, cy = (x % 16) - 7.5, (y % 16) - 7.5
        hole = cx * cx + cy * cy < 25.0
        return (60, 140, 50, 0 if hole else 255)

    leaf_png = png_rgba(128, 128, leaf)
    # The panel's emission: warm stripes on black.
    panel_png = png_rgba(64, 16, lambda x, y: (255, 180, 90, 255) if (x // 4) % 2 == 0 and 3 <= y < 13 else (0, 0, 0, 255))
    images = [image(mr_png), image(leaf_png), image(panel_png)]
    samplers = [{"wrapS": 33648, "wrapT": 33648}, {"wrapS": 33071, "wrapT": 33071}]
    textures = [{"source": 0, "sampler": 0}, {"source": 1, "sampler": 1}, {"source": 2, "sampler": 1}]

    materials.append({
        "name": "banded metallic-roughness",
        "pbrMetallicRoughness": {
            "baseColorFactor": [0.9, 0.9, 0.92, 1.0],
            "metallicFactor": 1.0,
            "roughnessFactor": 1.0,
            "metallicRoughnessTexture": {"index": 0},
        },
    })
    meshes.append({"primitives": [b.primitive(sphere, len(materials) - 1)]})
    nodes.append({"name": "banded sphere", "mesh": len(meshes) - 1, "translation": [3.4, 1.2, 0.6], "scale": [0.7] * 3})

    materials.append({
        "name": "leaf screen",
        "alphaMode": "MASK",
        "alphaCutoff": 0.5,
        "doubleSided": True,
        "pbrMetallicRoughness": {"baseColorTexture": {"index": 1}, "metallicFactor": 0.0, "roughnessFactor": 0.8},
    })
    meshes.append({"primitives": [b.primitive(quad(2.4, 2.4), len(materials) - 1)]})
    nodes.append({"name": "leaf screen", "mesh": len(meshes) - 1, "translation": [-3.6, 1.4, 0.8], "rotation": [0.0, 0.2588190451, 0.0, 0.9659258263]})

    materials.append({
        "name": "emissive panel",
        "emissiveFactor": [1.0, 1.0, 1.0],
        "emissiveTexture": {"index": 2},
        "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4.0}},
        "pbrMetallicRoughness": {"baseColorFactor": [0.05, 0.05, 0.05, 1.0], "metallicFactor": 0.0},
    })
    meshes.append({"primitives": [b.primitive(quad(4.0, 1.0), len(materials) - 1)]})
    nodes.append({"name": "emissive panel", "mesh": len(meshes) - 1, "translation": [0.0, 5.6, -0.6]})

    materials.append({
        "name": "single-sided card",
        "doubleSided": False,
        "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.35, 0.8, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.5},
    })
    card = quad(1.2, 1.6)
    meshes.append({"primitives": [b.primitive(card, len(materials) - 1)]})
    # Two cards: one facing the camera, one turned away (invisible: only its back faces +z).
    nodes.append({"name": "card facing", "mesh": len(meshes) - 1, "translation": [3.4, 3.2, 0.6]})
    nodes.append({"name": "card turned away", "mesh": len(meshes) - 1, "translation": [-3.4, 3.6, 0.6], "rotation": [0.0, 1.0, 0.0, 0.0]})

    doc = {
        "asset": {"version": "2.0", "generator": "Glint scripts/make_gltf_materials.py"},
        "extensionsUsed": ["KHR_materials_emissive_strength"],
        "scene": 0,
        "scenes": [{"nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "images": images,
        "samplers": samplers,
        "textures": textures,
        "buffers": [{"byteLength": len(b.bin)}],
        "bufferViews": b.views,
        "accessors": b.accessors,
    }
    text = json.dumps(doc, separators=(",", ":"), sort_keys=True).encode()
    text += b" " * ((4 - len(text) % 4) % 4)
    binary = bytes(b.bin) + b"\0" * ((4 - len(b.bin) % 4) % 4)
    total = 12 + 8 + len(text) + 8 + len(binary)
    data = struct.pack("<4sII", b"glTF", 2, total)
    data += struct.pack("<I4s", len(text), b"JSON") + text
    data += struct.pack("<I4s", len(binary), b"BIN\0") + binary
    Path(out).write_bytes(data)
    print("wrote %s (%d bytes, %d materials, %d nodes)" % (out, len(data), len(materials), len(nodes)))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "assets/gltf_materials.glb")
