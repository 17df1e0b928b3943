#!/usr/bin/env python3
"""Tiles 8-bit RGB/RGBA PNGs of one size into a contact sheet PNG (no dependencies: zlib only).

Usage: scripts/contact-sheet.py --columns 4 [--scale N] OUT.png IN1.png IN2.png ...
Used for docs/random-scenes.png (see docs/random-scenes.md) and docs/training-valid.png (--scale 3:
each pixel an N x N block, for small validation images). Also prints each image's mean value.
"""
import argparse
import struct
import sys
import zlib


def read_png(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        sys.exit(f"{path}: not a PNG file")
    pos, idat, header = 8, b"", None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    width, height, depth, color, _, _, interlace = header
    channels = {2: 3, 6: 4}.get(color)
    if depth != 8 or channels is None or interlace:
        sys.exit(f"{path}: only 8-bit RGB/RGBA non-interlaced PNGs are supported")
    raw = zlib.decompress(idat)
    stride = width * channels
    rows, prev = [], bytearray(stride)
    for y in range(height):
        kind = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - channels] if i >= channels else 0
            b = prev[i]
            c = prev[i - channels] if i >= channels else 0
            if kind == 1:
                line[i] = (line[i] + a) & 255
            elif kind == 2:
                line[i] = (line[i] + b) & 255
            elif kind == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line[x * channels + k] for x in range(width) for k in range(3)))
        prev = line
    return width, height, rows


def write_png(path, width, height, rows):
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    raw = b"".join(b"\x00" + row for row in rows)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(raw, 9)))
        f.write(chunk(b"IEND", b""))


def scaled(image, n):
    width, height, rows = image
    if n == 1:
        return image
    out = []
    for row in rows:
        wide = b"".join(row[x * 3:x * 3 + 3] * n for x in range(width))
        out.extend([wide] * n)
    return width * n, height * n, out


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--columns", type=int, default=4)
    parser.add_argument("--gap", type=int, default=2)
    parser.add_argument("--scale", type=int, default=1, help="integer nearest-neighbour magnification")
    parser.add_argument("out")
    parser.add_argument("inputs", nargs="+")
    args = parser.parse_args()
    if args.scale < 1:
        sys.exit("--scale must be at least 1")
    images = [scaled(read_png(p), args.scale) for p in args.inputs]
    w, h = images[0][0], images[0][1]
    if any(img[0] != w or img[1] != h for img in images):
        sys.exit("all images must have the same size")
    cols = min(args.columns, len(images))
    rows_n = (len(images) + cols - 1) // cols
    g = args.gap
    sheet_w, sheet_h = cols * w + (cols - 1) * g, rows_n * h + (rows_n - 1) * g
    sheet = [bytearray(b"\xff" * (sheet_w * 3)) for _ in range(sheet_h)]
    for i, (path, (_, _, rows)) in enumerate(zip(args.inputs, images)):
        x0, y0 = (i % cols) * (w + g), (i // cols) * (h + g)
        for y, row in enumerate(rows):
            sheet[y0 + y][x0 * 3:(x0 + w) * 3] = row
        mean = sum(sum(r) for r in rows) / (w * h * 3 * 255.0)
        print(f"{path}: mean {mean:.3f}")
    write_png(args.out, sheet_w, sheet_h, [bytes(r) for r in sheet])


if __name__ == "__main__":
    main()
