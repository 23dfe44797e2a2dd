#!/usr/bin/env python3
"""Writes the hand-made glTF files of the hostile corpus (tests/hostile/gltf/): one small,
valid triangle file and variants each broken in one way, as .gltf (base64 buffers) and .glb.
Their expectations are in tests/hostile/gltf/EXPECT. Run from the repository root."""

import base64
import copy
import json
import struct
from pathlib import Path

OUT = Path("tests/hostile/gltf")

POSITIONS = [0, 0, 0, 1, 0, 0, 0, 1, 0]
INDICES = [0, 1, 2]


def buffer_bytes():
    data = struct.pack("<9f", *POSITIONS) + struct.pack("<3H", *INDICES) + b"\0\0"
    return data


def base():
    data = buffer_bytes()
    return {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "translation": [0.0, 0.0, 0.0]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
        "materials": [{"name": "red", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.1, 0.1, 1.0],
                                                              "metallicFactor": 0.0}}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"},
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 6},
        ],
        "buffers": [{"byteLength": len(data),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()}],
    }


def with_indices(idx):
    g = base()
    data = struct.pack("<9f", *POSITIONS) + struct.pack("<3H", *idx) + b"\0\0"
    g["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(data).decode()
    return g


def write(name, g):
    (OUT / name).write_text(json.dumps(g, indent=1) + "\n")


def glb(g, bin_data, version=2, cut=None):
    g = copy.deepcopy(g)
    g["buffers"] = [{"byteLength": len(bin_data)}]
    js = json.dumps(g).encode()
    js += b" " * (-len(js) % 4)
    bin_data = bin_data + b"\0" * (-len(bin_data) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(bin_data), 0x004E4942) + bin_data
    out = b"glTF" + struct.pack("<II", version, 12 + len(body)) + body
    return out if cut is None else out[:cut]


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    write("valid_triangle.gltf", base())
    write("index_out_of_range.gltf", with_indices([0, 1, 9]))

    g = base()
    g["meshes"][0]["primitives"][0]["indices"] = 7
    write("accessor_index_out_of_range.gltf", g)

    g = base()
    g["bufferViews"][0]["byteLength"] = 400
    write("view_past_buffer.gltf", g)

    g = base()
    g["accessors"][0]["count"] = 30
    write("accessor_past_view.gltf", g)

    g = base()
    g["buffers"][0]["uri"] = "data:application/octet-stream;base64,AAAA*AAA"
    write("bad_base64.gltf", g)

    g = base()
    g["buffers"][0]["uri"] = "missing.bin"
    write("missing_bin.gltf", g)

    g = base()
    g["buffers"][0]["byteLength"] = 4000
    write("short_buffer.gltf", g)

    g = base()
    g["nodes"] = [{"children": [1]}, {"children": [0], "mesh": 0}]
    write("cyclic_nodes.gltf", g)

    g = base()
    g["scenes"] = [{"nodes": [2]}]
    g["nodes"] = [{"children": [1]}, {"children": [0]}, {"mesh": 0}]
    write("unreachable_cycle.gltf", g)

    g = base()
    g["scenes"] = [{"nodes": [0, 1]}]
    g["nodes"] = [{"children": [2]}, {"children": [2]}, {"mesh": 0}]
    write("two_parents.gltf", g)

    g = base()
    g["extensionsUsed"] = ["KHR_draco_mesh_compression"]
    g["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    write("draco_required.gltf", g)

    g = base()
    g["extensionsUsed"] = ["KHR_texture_transform", "KHR_materials_clearcoat"]
    write("unsupported_optional_extensions.gltf", g)

    g = base()
    g["accessors"][0]["count"] = 4000000000
    write("absurd_count.gltf", g)

    g = base()
    g["accessors"][0]["type"] = "VEC2"
    write("positions_vec2.gltf", g)

    g = base()
    g["nodes"][0] = {"mesh": 0, "matrix": [1e39, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}
    write("infinite_matrix.gltf", g)

    g = base()
    g["nodes"][0]["scale"] = [0.0, 0.0, 0.0]
    write("zero_scale.gltf", g)

    g = base()
    g["meshes"][0]["primitives"][0]["mode"] = 1
    write("lines_only.gltf", g)

    g = base()
    g["images"] = [{"uri": "data:image/png;base64,iVBORw0KGgoAAAAN"}]
    g["textures"] = [{"source": 0}]
    g["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    write("undecodable_image.gltf", g)

    # Inputs that panic inside the gltf crate unless Glint reads around it.
    g = base()
    g["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 5
    write("position_accessor_out_of_range.gltf", g)

    g = base()
    g["images"] = [{"bufferView": 1}, {}]
    g["textures"] = [{"source": 0}, {"source": 1}]
    g["materials"].append({"pbrMetallicRoughness": {"baseColorTexture": {"index": 1}}})
    g["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    write("image_without_mime_or_source.gltf", g)

    g = base()
    g["cameras"] = [{"type": "orthographic", "perspective": {"yfov": 0.7, "znear": 0.1}}]
    g["nodes"].append({"camera": 0})
    g["scenes"][0]["nodes"].append(1)
    write("camera_type_without_its_values.gltf", g)

    g = base()
    g["bufferViews"][0]["byteStride"] = 4
    write("stride_too_small.gltf", g)

    write("sparse_index_out_of_range.gltf", with_sparse_bad())

    (OUT / "not_json.gltf").write_bytes(b"{\"asset\": {\"version\": \"2.0\"}, \"meshes\": [ {\n")
    (OUT / "wrong_type.gltf").write_text(json.dumps(dict(base(), nodes=[{"mesh": "zero"}])) + "\n")

    data = buffer_bytes()
    (OUT / "valid_triangle.glb").write_bytes(glb(base(), data))
    full = glb(base(), data)
    (OUT / "truncated_bin.glb").write_bytes(full[:-8])
    (OUT / "glb_version_1.glb").write_bytes(glb(base(), data, version=1))
    long_chunk = bytearray(full)
    struct.pack_into("<I", long_chunk, 12, 100000)
    (OUT / "glb_chunk_too_long.glb").write_bytes(bytes(long_chunk))
    no_bin = copy.deepcopy(base())
    no_bin["buffers"] = [{"byteLength": len(data)}]
    js = json.dumps(no_bin).encode()
    js += b" " * (-len(js) % 4)
    (OUT / "glb_missing_bin_chunk.glb").write_bytes(
        b"glTF" + struct.pack("<II", 2, 20 + len(js)) + struct.pack("<II", len(js), 0x4E4F534A) + js)


def with_sparse_bad():
    # Sparse substitution at index 9 of a 3-element accessor.
    g = base()
    data = struct.pack("<9f", *POSITIONS) + struct.pack("<3H", *INDICES) + b"\0\0" + struct.pack("<H", 9) + b"\0\0"
    g["buffers"][0] = {"byteLength": len(data),
                       "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()}
    g["bufferViews"].append({"buffer": 0, "byteOffset": 44, "byteLength": 2})
    g["accessors"][0]["sparse"] = {"count": 1, "indices": {"bufferView": 2, "componentType": 5123},
                                   "values": {"bufferView": 0}}
    return g


if __name__ == "__main__":
    main()
