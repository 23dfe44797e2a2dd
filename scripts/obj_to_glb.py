#!/usr/bin/env python3
"""Converts a triangle OBJ (positions and faces only; polygons fanned) into a binary glTF 2.0
file (.glb) with one mesh, one node and one metallic-roughness material, using only the
standard library. Deterministic: the same OBJ gives the same bytes. Used to make the shipped
glTF model (assets/teapot.glb) from assets/teapot.obj:

    python3 scripts/obj_to_glb.py assets/teapot.obj assets/teapot.glb --color 0.8 0.3 0.15 \\
        --metallic 0 --roughness 0.25
"""

import argparse
import json
import struct
from pathlib import Path


def read_obj(path):
    positions, triangles = [], []
    for line in Path(path).read_text().splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            positions.append(tuple(float(x) for x in parts[1:4]))
        elif parts[0] == "f":
            idx = []
            for p in parts[1:]:
                i = int(p.split("/")[0])
                idx.append(i - 1 if i > 0 else len(positions) + i)
            for k in range(1, len(idx) - 1):
                triangles.append((idx[0], idx[k], idx[k + 1]))
    return positions, triangles


def pad(data, fill):
    return data + fill * ((4 - len(data) % 4) % 4)


def glb(positions, triangles, name, color, metallic, roughness):
    pos_bytes = b"".join(struct.pack("<3f", *p) for p in positions)
    idx_bytes = b"".join(struct.pack("<3I", *t) for t in triangles)
    binary = pad(pos_bytes, b"\0") + idx_bytes
    lo = [min(p[k] for p in positions) for k in range(3)]
    hi = [max(p[k] for p in positions) for k in range(3)]
    doc = {
        "asset": {"version": "2.0", "generator": "Glint scripts/obj_to_glb.py"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": name, "mesh": 0}],
        "meshes": [{"name": name, "primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
        "materials": [{
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorFactor": list(color) + [1.0],
                "metallicFactor": metallic,
                "roughnessFactor": roughness,
            },
        }],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(positions), "type": "VEC3", "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5125, "count": 3 * len(triangles), "type": "SCALAR"},
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": len(pos_bytes), "target": 34962},
            {"buffer": 0, "byteOffset": len(pad(pos_bytes, b"\0")), "byteLength": len(idx_bytes), "target": 34963},
        ],
        "buffers": [{"byteLength": len(binary)}],
    }
    js = pad(json.dumps(doc, separators=(",", ":")).encode(), b" ")
    binary = pad(binary, b"\0")
    chunks = struct.pack("<I4s", len(js), b"JSON") + js + struct.pack("<I4s", len(binary), b"BIN\0") + binary
    return struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("obj")
    ap.add_argument("glb")
    ap.add_argument("--color", type=float, nargs=3, default=(0.8, 0.8, 0.8))
    ap.add_argument("--metallic", type=float, default=0.0)
    ap.add_argument("--roughness", type=float, default=0.5)
    a = ap.parse_args()
    positions, triangles = read_obj(a.obj)
    name = Path(a.obj).stem
    Path(a.glb).write_bytes(glb(positions, triangles, name, a.color, a.metallic, a.roughness))
    print(f"{a.glb}: {len(positions)} vertices, {len(triangles)} triangles")


if __name__ == "__main__":
    main()
