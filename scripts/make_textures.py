#!/usr/bin/env python3
"""Writes the procedural textures shipped in assets/ (no dependencies beyond the standard
library): uv_grid.png, a colour-coded grid that shows how texture coordinates run over a
surface, tiles.png, a two-tone tile for floors, and sky.exr, a latitude-longitude sky
(zenith-to-horizon gradient, darker ground, a small bright sun) for path-traced scenes.
Deterministic: rerunning gives the same bytes. Public domain (CC0), like everything written for Glint."""

import colorsys
import math
import struct
import sys
import zlib
from pathlib import Path


def write_png(path, width, height, pixel):
    rows = bytearray()
    for y in range(height):
        rows.append(0)  # filter: none
        for x in range(width):
            rows.extend(pixel(x, y))

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n"
    png += chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
    # sRGB chunk: the texels are sRGB-encoded, as Glint assumes for 8-bit images.
    png += chunk(b"sRGB", b"\x00")
    png += chunk(b"IDAT", zlib.compress(bytes(rows), 9))
    png += chunk(b"IEND", b"")
    Path(path).write_bytes(png)


def uv_grid(x, y, size=512, cells=8):
    cell = size // cells
    cx, cy = x // cell, y // cell
    # Hue runs with u, lightness with v (v up: the top row is v = 1).
    h = (cx + 0.5) / cells
    light = 0.35 + 0.4 * (cells - 1 - cy) / (cells - 1)
    r, g, b = colorsys.hls_to_rgb(h, light, 0.75)
    if (cx + cy) % 2:
        r, g, b = (0.85 * r, 0.85 * g, 0.85 * b)
    fx, fy = x % cell, y % cell
    if fx < 2 or fy < 2:
        return (20, 20, 20)
    # A small dot marks each cell's lower-left corner, so mirrored mappings show.
    if fx < 10 and cell - 10 < fy < cell - 2:
        return (245, 245, 245)
    return tuple(int(round(255 * c)) for c in (r, g, b))


def tiles(x, y, size=128):
    half = size // 2
    if x % half < 2 or y % half < 2:
        return (70, 66, 60)
    return (200, 190, 170) if ((x // half) + (y // half)) % 2 else (120, 100, 82)


def write_exr(path, width, height, pixel):
    """An uncompressed scanline OpenEXR file of 32-bit float R, G, B channels; pixel(x, y)
    gives linear RGB, row 0 on top."""

    def attr(name, kind, data):
        return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(data)) + data

    channels = b"".join(c + b"\0" + struct.pack("<iBBBBii", 2, 0, 0, 0, 0, 1, 1) for c in (b"B", b"G", b"R")) + b"\0"
    box = struct.pack("<iiii", 0, 0, width - 1, height - 1)
    header = b"".join([
        struct.pack("<ii", 20000630, 2),
        attr("channels", "chlist", channels),
        attr("compression", "compression", b"\0"),
        attr("dataWindow", "box2i", box),
        attr("displayWindow", "box2i", box),
        attr("lineOrder", "lineOrder", b"\0"),
        attr("pixelAspectRatio", "float", struct.pack("<f", 1.0)),
        attr("screenWindowCenter", "v2f", struct.pack("<ff", 0.0, 0.0)),
        attr("screenWindowWidth", "float", struct.pack("<f", 1.0)),
        b"\0",
    ])
    line_bytes = 3 * 4 * width
    first = len(header) + 8 * height
    offsets = b"".join(struct.pack("<Q", first + y * (8 + line_bytes)) for y in range(height))
    lines = bytearray()
    for y in range(height):
        row = [pixel(x, y) for x in range(width)]
        lines += struct.pack("<ii", y, line_bytes)
        for c in (2, 1, 0):  # channels in name order: B, G, R
            lines += struct.pack(f"<{width}f", *(p[c] for p in row))
    Path(path).write_bytes(header + offsets + bytes(lines))


SKY_W, SKY_H = 256, 128
SUN_ELEVATION_DEG, SUN_AZIMUTH_DEG = 35.0, 150.0  # azimuth atan2(x, -z), the map's u
SUN_RADIANCE, SUN_CORE_DEG, SUN_EDGE_DEG = 200.0, 2.0, 4.0


def smoothstep(t):
    t = min(max(t, 0.0), 1.0)
    return t * t * (3 - 2 * t)


def sky_radiance(d):
    """Zenith blue to horizon white, brighter toward the sun's azimuth, a darker ground below
    the horizon, and the sun: a disc of SUN_CORE_DEG fading to 0 at SUN_EDGE_DEG (smooth at
    the texel scale, so the map's importance sampling finds all of it)."""
    x, y, z = d
    el, az = math.radians(SUN_ELEVATION_DEG), math.radians(SUN_AZIMUTH_DEG)
    sun = (math.cos(el) * math.sin(az), math.sin(el), -math.cos(el) * math.cos(az))
    zenith, horizon = (0.15, 0.35, 0.9), (1.0, 1.0, 1.0)
    up = min(max(y, 0.0), 1.0)
    glow = 1 + 0.4 * math.cos(math.atan2(x, -z) - az)
    ground = 1 - 0.6 * smoothstep(-y / 0.3)
    cos_sun = min(max(x * sun[0] + y * sun[1] + z * sun[2], -1.0), 1.0)
    s = smoothstep((SUN_EDGE_DEG - math.degrees(math.acos(cos_sun))) / (SUN_EDGE_DEG - SUN_CORE_DEG))
    sun_rgb = (1.0, 0.95, 0.85)
    return tuple((h + (zt - h) * up) * glow * ground + SUN_RADIANCE * c * s for h, zt, c in zip(horizon, zenith, sun_rgb))


def sky(x, y):
    """Glint's (and Mitsuba's) latitude-longitude convention at texel centres: u = atan2(d.x,
    -d.z) / 2pi, v = acos(d.y) / pi, row 0 straight up."""
    phi = 2 * math.pi * (x + 0.5) / SKY_W
    theta = math.pi * (y + 0.5) / SKY_H
    return sky_radiance((math.sin(theta) * math.sin(phi), math.cos(theta), -math.sin(theta) * math.cos(phi)))


def main(out_dir):
    out = Path(out_dir)
    write_png(out / "uv_grid.png", 512, 512, uv_grid)
    write_png(out / "tiles.png", 128, 128, tiles)
    write_exr(out / "sky.exr", SKY_W, SKY_H, sky)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "assets")
