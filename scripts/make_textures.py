#!/usr/bin/env python3
"""Writes the procedural textures shipped in assets/ (no dependencies beyond the standard
library): uv_grid.png, a colour-coded grid that shows how texture coordinates run over a
surface, and tiles.png, a two-tone tile for floors. Deterministic: rerunning gives the same
bytes. Public domain (CC0), like everything written for Glint."""

import colorsys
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


def main(out_dir):
    out = Path(out_dir)
    write_png(out / "uv_grid.png", 512, 512, uv_grid)
    write_png(out / "tiles.png", 128, 128, tiles)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "assets")
