#!/usr/bin/env python3
"""Plots a run's training loss and validation PSNR over steps to a PNG.

    python3 training/plot.py results/rt_hdr_alb_nrm [-o docs/training-rt_hdr_alb_nrm.png]
    python3 training/plot.py round1/rt_hdr_alb_nrm round2/rt_hdr_alb_nrm -o chain.png

Several runs are a chain of warm starts (train.py --init): each one's steps continue the x axis
after the last step of the run before it.

Uses matplotlib when it is installed; otherwise draws the two panels itself with NumPy and writes
the PNG with zlib (a built-in 5x7 pixel font labels the axes), so it runs where only torch and
numpy exist."""
import argparse
import csv
import math
import os
import struct
import sys
import zlib

import numpy as np


def read_csv(path):
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return list(csv.DictReader(f))


def series(rows, x, y):
    pts = [(float(r[x]), float(r[y])) for r in rows if r.get(y) not in (None, "", "nan")]
    pts = [(a, b) for a, b in pts if math.isfinite(b)]
    return np.array([p[0] for p in pts]), np.array([p[1] for p in pts])


# --------------------------------------------------------------------------------------------------
# Fallback renderer

# 5x7 glyphs: 7 rows of 5 columns, '#' = ink.
_FONT_SRC = {
    "0": ".###. #...# #..## #.#.# ##..# #...# .###.", "1": "..#.. .##.. ..#.. ..#.. ..#.. ..#.. .###.",
    "2": ".###. #...# ....# ...#. ..#.. .#... #####", "3": "##### ...#. ..#.. ...#. ....# #...# .###.",
    "4": "...#. ..##. .#.#. #..#. ##### ...#. ...#.", "5": "##### #.... ####. ....# ....# #...# .###.",
    "6": "..##. .#... #.... ####. #...# #...# .###.", "7": "##### ....# ...#. ..#.. .#... .#... .#...",
    "8": ".###. #...# #...# .###. #...# #...# .###.", "9": ".###. #...# #...# .#### ....# ...#. .##..",
    ".": "..... ..... ..... ..... ..... .##.. .##..", "-": "..... ..... ..... .###. ..... ..... .....",
    "+": "..... ..#.. ..#.. ##### ..#.. ..#.. .....", " ": "..... ..... ..... ..... ..... ..... .....",
    "(": "...#. ..#.. .#... .#... .#... ..#.. ...#.", ")": ".#... ..#.. ...#. ...#. ...#. ..#.. .#...",
    ",": "..... ..... ..... ..... .##.. ..#.. .#...", "/": "....# ...#. ...#. ..#.. .#... .#... #....",
    ":": "..... .##.. .##.. ..... .##.. .##.. .....", "_": "..... ..... ..... ..... ..... ..... #####",
    "a": "..... ..... .###. ....# .#### #...# .####", "b": "#.... #.... #.##. ##..# #...# #...# ####.",
    "c": "..... ..... .###. #.... #.... #...# .###.", "d": "....# ....# .##.# #..## #...# #...# .####",
    "e": "..... ..... .###. #...# ##### #.... .###.", "g": "..... .#### #...# #...# .#### ....# .###.",
    "h": "#.... #.... #.##. ##..# #...# #...# #...#", "i": "..#.. ..... .##.. ..#.. ..#.. ..#.. .###.",
    "k": "#.... #.... #..#. #.#.. ##... #.#.. #..#.", "l": ".##.. ..#.. ..#.. ..#.. ..#.. ..#.. .###.",
    "m": "..... ..... ##.#. #.#.# #.#.# #...# #...#", "n": "..... ..... #.##. ##..# #...# #...# #...#",
    "o": "..... ..... .###. #...# #...# #...# .###.", "p": "..... ..... ####. #...# ####. #.... #....",
    "r": "..... ..... #.##. ##..# #.... #.... #....", "s": "..... ..... .###. #.... .###. ....# ####.",
    "t": ".#... .#... ###.. .#... .#... .#..# ..##.", "u": "..... ..... #...# #...# #...# #..## .##.#",
    "v": "..... ..... #...# #...# #...# .#.#. ..#..", "y": "..... ..... #...# #...# .#### ....# .###.",
    "x": "..... ..... #...# .#.#. ..#.. .#.#. #...#", "w": "..... ..... #...# #...# #.#.# #.#.# .#.#.",
    "f": "..##. .#..# .#... ###.. .#... .#... .#...", "L": "#.... #.... #.... #.... #.... #.... #####",
    "A": ".###. #...# #...# ##### #...# #...# #...#", "B": "####. #...# #...# ####. #...# #...# ####.",
    "C": ".###. #...# #.... #.... #.... #...# .###.", "E": "##### #.... #.... ####. #.... #.... #####",
    "G": ".###. #...# #.... #.### #...# #...# .####", "I": ".###. ..#.. ..#.. ..#.. ..#.. ..#.. .###.",
    "M": "#...# ##.## #.#.# #.#.# #...# #...# #...#", "N": "#...# #...# ##..# #.#.# #..## #...# #...#",
    "P": "####. #...# #...# ####. #.... #.... #....", "R": "####. #...# #...# ####. #.#.. #..#. #...#",
    "S": ".#### #.... #.... .###. ....# ....# ####.", "T": "##### ..#.. ..#.. ..#.. ..#.. ..#.. ..#..",
    "U": "#...# #...# #...# #...# #...# #...# .###.",
}
_FONT = {k: np.array([[c == "#" for c in row[:5]] for row in v.split()]) for k, v in _FONT_SRC.items()}


def _text(img, x, y, s, rgb=(0, 0, 0), scale=1, vertical=False):
    for i, ch in enumerate(s):
        g = _FONT.get(ch, _FONT[" "])
        if scale > 1:
            g = np.kron(g, np.ones((scale, scale), bool))
        if vertical:
            g = np.rot90(g)
            gy, gx = y - (i + 1) * 6 * scale, x
        else:
            gy, gx = y, x + i * 6 * scale
        h, w = g.shape
        if gy < 0 or gx < 0 or gy + h > img.shape[0] or gx + w > img.shape[1]:
            continue
        img[gy:gy + h, gx:gx + w][g] = rgb


def _line(img, x0, y0, x1, y1, rgb):
    n = int(max(abs(x1 - x0), abs(y1 - y0))) + 1
    xs = np.linspace(x0, x1, n).round().astype(int)
    ys = np.linspace(y0, y1, n).round().astype(int)
    ok = (xs >= 0) & (ys >= 0) & (xs < img.shape[1]) & (ys < img.shape[0])
    img[ys[ok], xs[ok]] = rgb


def _fmt(v):
    if v == 0:
        return "0"
    if abs(v) >= 1e4 or abs(v) < 1e-2:
        return ("%.0e" % v).replace("e+0", "e").replace("e-0", "e-")
    return ("%.3g" % v)


def _nice_ticks(lo, hi, n=5):
    span = hi - lo if hi > lo else 1.0
    step = 10 ** math.floor(math.log10(span / n))
    for m in (1, 2, 5, 10):
        if span / (step * m) <= n:
            step *= m
            break
    return [t for t in np.arange(math.ceil(lo / step) * step, hi + step * 0.001, step)]


def _panel(img, ox, oy, w, h, xs_list, ys_list, colours, title, ylabel, log_y=False, x_range=None):
    img[oy:oy + h, ox:ox + w] = 255
    left, bottom, top, right = 60, 30, 20, 10
    px0, py0, px1, py1 = ox + left, oy + top, ox + w - right, oy + h - bottom
    _text(img, px0, oy + 4, title)
    allx = np.concatenate([x for x in xs_list if x.size] or [np.array([0.0, 1.0])])
    ally = np.concatenate([y for y in ys_list if y.size] or [np.array([0.0, 1.0])])
    if log_y:
        ally = np.log10(np.maximum(ally, 1e-12))
    x_lo, x_hi = (float(allx.min()), float(allx.max())) if x_range is None else x_range
    y_lo, y_hi = float(ally.min()), float(ally.max())
    if x_hi <= x_lo:
        x_hi = x_lo + 1
    if y_hi <= y_lo:
        y_lo, y_hi = y_lo - 0.5, y_hi + 0.5
    pad = 0.05 * (y_hi - y_lo)
    y_lo, y_hi = y_lo - pad, y_hi + pad

    def tx(v):
        return px0 + (v - x_lo) / (x_hi - x_lo) * (px1 - px0)

    def ty(v):
        return py1 - (v - y_lo) / (y_hi - y_lo) * (py1 - py0)

    for t in _nice_ticks(x_lo, x_hi):
        _line(img, tx(t), py0, tx(t), py1, (230, 230, 230))
        lbl = _fmt(t)
        _text(img, int(tx(t)) - 3 * len(lbl), py1 + 6, lbl)
    if log_y:  # 1, 2, 5 x 10^k inside the range, else plain ticks of the log values
        cands = [math.log10(m * 10.0 ** k) for k in range(int(math.floor(y_lo)) - 1, int(math.ceil(y_hi)) + 1)
                 for m in (1, 2, 5)]
        yticks = [t for t in cands if y_lo <= t <= y_hi]
        if len(yticks) < 2:
            yticks = [math.log10(v) for v in _nice_ticks(10 ** y_lo, 10 ** y_hi) if v > 0]
    else:
        yticks = _nice_ticks(y_lo, y_hi)
    for t in yticks:
        _line(img, px0, ty(t), px1, ty(t), (230, 230, 230))
        lbl = _fmt(10 ** t) if log_y else _fmt(t)
        _text(img, px0 - 6 * len(lbl) - 4, int(ty(t)) - 3, lbl)
    _line(img, px0, py1, px1, py1, (0, 0, 0))
    _line(img, px0, py0, px0, py1, (0, 0, 0))
    _text(img, (px0 + px1) // 2 - 12, py1 + 18, "step")
    _text(img, ox + 2, (py0 + py1) // 2 + 3 * len(ylabel), ylabel, vertical=True)
    for xs, ys, rgb in zip(xs_list, ys_list, colours):
        if not xs.size:
            continue
        yv = np.log10(np.maximum(ys, 1e-12)) if log_y else ys
        for i in range(1, len(xs)):
            _line(img, tx(xs[i - 1]), ty(yv[i - 1]), tx(xs[i]), ty(yv[i]), rgb)
        if len(xs) < 40:
            for x, y in zip(xs, yv):
                cx, cy = int(round(tx(x))), int(round(ty(y)))
                img[max(cy - 1, 0):cy + 2, max(cx - 1, 0):cx + 2] = rgb


def write_png(path, rgb):
    h, w, _ = rgb.shape
    raw = b"".join(b"\0" + rgb[y].astype(np.uint8).tobytes() for y in range(h))

    def chunk(tag, payload):
        return struct.pack(">I", len(payload)) + tag + payload + struct.pack(">I", zlib.crc32(tag + payload) & 0xFFFFFFFF)

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(raw, 9)))
        f.write(chunk(b"IEND", b""))


def smooth(y, n):
    if y.size < 3 or n <= 1:
        return y
    k = min(n, y.size)
    c = np.cumsum(np.insert(y, 0, 0.0))
    head = c[1:k] / np.arange(1, k)
    return np.concatenate([head, (c[k:] - c[:-k]) / k])


def chain(run_dirs):
    """(train rows, valid rows) of every run in order, each file read once; a run's steps are
    offset by the last step of the runs before it."""
    train_all, valid_all, offset = [], [], 0.0
    for run_dir in run_dirs:
        train = read_csv(os.path.join(run_dir, "train.csv"))
        valid = read_csv(os.path.join(run_dir, "valid.csv"))
        for rows, out in ((train, train_all), (valid, valid_all)):
            out.extend(dict(r, step=str(float(r["step"]) + offset)) for r in rows)
        offset += max([0.0] + [float(r["step"]) for r in train + valid])
    return train_all, valid_all


def plot(run_dir, out, title=None):
    runs = [run_dir] if isinstance(run_dir, str) else list(run_dir)
    train, valid = chain(runs)
    sx, sl = series(train, "step", "loss")
    vx, vl = series(valid, "step", "loss")
    px, pp = series(valid, "step", "psnr")
    title = title or " + ".join(os.path.basename(os.path.normpath(r)) for r in runs)
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, (a0, a1) = plt.subplots(1, 2, figsize=(11, 4))
        a0.plot(sx, sl, lw=0.8, label="train (mean per log interval)")
        if vx.size:
            a0.plot(vx, vl, "o-", label="validation")
        a0.set_yscale("log")
        a0.set_xlabel("step")
        a0.set_ylabel("loss (0.16 L1 + 0.84 (1 - MS-SSIM), PU)")
        a0.legend()
        a1.plot(px, pp, "o-", color="C2")
        a1.set_xlim(a0.get_xlim())
        a1.set_xlabel("step")
        a1.set_ylabel("validation PSNR (dB, exposure + ACES + sRGB)")
        fig.suptitle(title)
        fig.tight_layout()
        fig.savefig(out, dpi=100)
        return "matplotlib"
    except ImportError:
        pass
    w, h = 1100, 420
    img = np.full((h, w, 3), 245, np.uint8)
    _text(img, 10, 6, title, scale=2)
    xs = [v for v in (sx, vx, px) if v.size]
    x_range = (min(float(v.min()) for v in xs), max(float(v.max()) for v in xs)) if xs else None
    _panel(img, 10, 30, w // 2 - 15, h - 40, [sx, vx], [sl, vl], [(31, 119, 180), (214, 39, 40)],
           "loss: train (blue), validation (red)", "loss", log_y=True, x_range=x_range)
    _panel(img, w // 2 + 5, 30, w // 2 - 15, h - 40, [px], [pp], [(44, 160, 44)],
           "validation PSNR (dB), exposure + ACES + sRGB", "PSNR dB", x_range=x_range)
    write_png(out, img)
    return "numpy"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", nargs="+", help="results/<name> (with train.csv and valid.csv); several: a chain")
    ap.add_argument("-o", "--output", help="PNG (default <first run>/<name>.png)")
    ap.add_argument("--title")
    a = ap.parse_args(argv)
    for r in a.run:
        if not os.path.exists(os.path.join(r, "train.csv")):
            print("plot.py: %s has no train.csv" % r, file=sys.stderr)
            return 1
    out = a.output or os.path.join(a.run[0], os.path.basename(os.path.normpath(a.run[0])) + ".png")
    how = plot(a.run, out, a.title)
    print("wrote %s (%s)" % (out, how))
    return 0


if __name__ == "__main__":
    sys.exit(main())
