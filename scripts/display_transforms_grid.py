#!/usr/bin/env python3
"""Renders docs/display-transforms.png: one HDR test chart through every display transform of the
real `himalaya tonemap` binary, side by side. Standard library only (PFM in, PNG decode/encode).

Usage: scripts/display_transforms_grid.py HIMALAYA_BINARY OUTPUT.png [OCIO_CONFIG]
"""
import os
import struct
import subprocess
import sys
import tempfile
import zlib

W, H = 320, 150  # one tile

# The chart: a grey ramp from -10 to +6 EV around 0.18, then six saturated hues over the same
# range, then a blue-to-orange "sunset" with a tiny very bright sun (exposure headroom).
def chart():
    px = []
    hues = [(1, 0.05, 0.02), (0.05, 1, 0.05), (0.03, 0.08, 1), (1, 0.9, 0.05), (0.05, 0.9, 1), (1, 0.05, 0.9)]
    for y in range(H):
        row = []
        for x in range(W):
            ev = -10.0 + 16.0 * x / (W - 1)
            v = 0.18 * 2.0 ** ev
            band = y // 18
            if band == 0:
                c = (v, v, v)
            elif band <= 6:
                h = hues[band - 1]
                c = (v * h[0], v * h[1], v * h[2])
            else:
                t = (y - 126) / 23.0
                sky = (0.05 + 0.9 * (1 - t), 0.08 + 0.3 * (1 - t), 0.35 * t + 0.05)
                d2 = (x - 250) ** 2 + (y - 138) ** 2
                s = 400.0 if d2 < 25 else (4.0 / (1 + d2 / 60.0))
                c = tuple(k * (0.5 + 1.5 * x / W) + s * w for k, w in zip(sky, (1.0, 0.8, 0.5)))
            row.append(c)
        px.append(row)
    return px

def write_pfm(path, px):
    with open(path, "wb") as f:
        f.write(b"PF\n%d %d\n-1.0\n" % (W, H))
        for row in reversed(px):  # PFM rows run bottom to top
            f.write(b"".join(struct.pack("<fff", *c) for c in row))

def read_png(path):
    data = open(path, "rb").read()
    pos, idat, width, height, bitdepth, ctype = 8, b"", 0, 0, 0, 0
    while pos < len(data):
        length = struct.unpack(">I", data[pos:pos + 4])[0]
        kind = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, bitdepth, ctype = struct.unpack(">IIBB", body[:10])
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    assert bitdepth == 8 and ctype in (2, 6), (bitdepth, ctype)
    bpp = 3 if ctype == 2 else 4
    raw = zlib.decompress(idat)
    stride = width * bpp
    rows, prev = [], bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append([tuple(line[x * bpp:x * bpp + 3]) for x in range(width)])
        prev = line
    return rows

def write_png(path, rows):
    height, width = len(rows), len(rows[0])
    raw = b"".join(b"\x00" + bytes(v for p in row for v in p) for row in rows)
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xffffffff)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
    png += chunk(b"sRGB", b"\x00") + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    open(path, "wb").write(png)

# A 5x7 font for the labels (the characters they use).
FONT = {
    "a": "01110 00001 01111 10001 01111", "b": "10000 10000 11110 10001 10001 10001 11110",
    "c": "01110 10000 10000 10001 01110", "d": "00001 00001 01111 10001 10001 10001 01111",
    "e": "01110 10001 11111 10000 01110", "f": "00110 01000 11100 01000 01000 01000 01000",
    "g": "01111 10001 01111 00001 01110", "h": "10000 10000 11110 10001 10001 10001 10001",
    "i": "00100 00000 01100 00100 00100 00100 01110", "l": "01100 00100 00100 00100 00100 00100 01110",
    "m": "11010 10101 10101 10101 10001", "n": "11110 10001 10001 10001 10001",
    "o": "01110 10001 10001 10001 01110", "p": "11110 10001 11110 10000 10000",
    "r": "10110 11001 10000 10000 10000", "s": "01111 10000 01110 00001 11110",
    "t": "01000 01000 11100 01000 01000 01001 00110", "u": "10001 10001 10001 10011 01101",
    "x": "10001 01010 00100 01010 10001", "y": "10001 10001 01111 00001 01110",
    "k": "10000 10000 10010 10100 11000 10100 10010", "w": "10001 10001 10101 10101 01010",
    "-": "00000 00000 11111 00000 00000", " ": "00000 00000 00000 00000 00000",
    "+": "00000 00100 01110 00100 00000", "(": "00010 00100 01000 01000 01000 00100 00010",
    ")": "01000 00100 00010 00010 00010 00100 01000",
}

def label(text, width, height=14):
    rows = [[(24, 24, 24)] * width for _ in range(height)]
    x0 = 4
    for ch in text:
        glyph = FONT.get(ch, FONT[" "]).split()
        top = 3 + (7 - len(glyph))  # short glyphs sit on the baseline
        for gy, bits in enumerate(glyph):
            for gx, bit in enumerate(bits):
                if bit == "1" and x0 + gx < width:
                    rows[top + gy][x0 + gx] = (235, 235, 235)
        x0 += 6
    return rows

def main():
    binary, output = sys.argv[1], sys.argv[2]
    config = sys.argv[3] if len(sys.argv) > 3 else "/usr/share/blender/datafiles/colormanagement/config.ocio"
    tiles = [("aces (seed)", ["--tonemap", "aces"]), ("aces-hill", ["--tonemap", "aces-hill"]),
             ("agx", ["--tonemap", "agx"]), ("agx punchy", ["--tonemap", "agx", "--agx-look", "punchy"]),
             ("pbr-neutral", ["--tonemap", "pbr-neutral"]), ("reinhard", ["--tonemap", "reinhard"]),
             ("none (clip)", ["--tonemap", "none"]), ("ocio blender filmic", ["--ocio-config", config,
                                                                               "--ocio-view", "Filmic"])]
    with tempfile.TemporaryDirectory() as tmp:
        src = os.path.join(tmp, "chart.pfm")
        write_pfm(src, chart())
        images = []
        for name, flags in tiles:
            out = os.path.join(tmp, "tile.png")
            subprocess.run([binary, "tonemap", src, "-o", out] + flags, check=True)
            images.append(label(name, W) + read_png(out))
    cols, gap = 4, 4
    th = len(images[0])
    grid = [[(0, 0, 0)] * (cols * W + (cols - 1) * gap) for _ in range(2 * th + gap)]
    for i, img in enumerate(images):
        ox, oy = (i % cols) * (W + gap), (i // cols) * (th + gap)
        for y, row in enumerate(img):
            grid[oy + y][ox:ox + W] = row
    write_png(output, grid)

if __name__ == "__main__":
    main()
