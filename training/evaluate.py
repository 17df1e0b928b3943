#!/usr/bin/env python3
"""Denoises a dataset split with exported weights (or a checkpoint) in PyTorch, the way the C++
`unet` does at runtime (exposure = autoexposure of the noisy colour, PU, pad to 16, max(0, .)),
and reports PSNR / SSIM after exposure + ACES (Narkowicz) + sRGB per scene and spp, as
`himalaya denoise --ref` measures them (base/src/image_metrics.cpp).

    python3 training/evaluate.py --weights weights/rt_hdr_alb_nrm.tza --data DIR --split valid \
        --spp 0004,0016,0064 [--csv eval.csv] [--output-dir denoised/]

Several --weights may be given (compared side by side). With --himalaya BIN it also runs the
CLI's denoisers on the same files (`--cli atrous,unet:w.tza`; albedo and normal passed with
--noisy-aux) and compares every model with atrous: mean and worst-scene PSNR gain per spp and
the count of scenes with a higher SSIM (the issue's quality goals). The features come from each model's input
channels (3: hdr, 6: + alb, 9: + alb + nrm). The metric exposure of a scene is its <base>.json
"exposure" if present, else the autoexposure of the reference (--metric-exposure overrides: a
number, 'json' or 'auto')."""
import argparse
import csv
import os
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402
import torch  # noqa: E402

from himalaya_train import color, data, exr, infer, weights  # noqa: E402
from himalaya_train.model import from_state_dict  # noqa: E402


def load_model(path):
    if path.endswith(".tza"):
        return weights.load_tza_model(path)
    from train import load_checkpoint, resolve_resume
    ckpt = load_checkpoint(resolve_resume(path))
    return from_state_dict(ckpt["model_state"])


def metrics(test, ref, exposure):
    """(PSNR, SSIM) of H x W x 3 HDR images after the display transform, in float64."""
    a = color.display_transform(torch.from_numpy(test).double(), exposure).permute(2, 0, 1)[None]
    b = color.display_transform(torch.from_numpy(ref).double(), exposure).permute(2, 0, 1)[None]
    return float(color.psnr(a, b)[0]), float(color.ssim(a, b)[0])


def run_cli(binary, args, group, tag, tmp, threads):
    """Denoises one image with `himalaya denoise` and returns its output."""
    out = os.path.join(tmp, "cli.exr")
    cmd = [binary, "denoise", "-c", group.files[(tag, "hdr")], "-o", out] + args
    if (tag, "alb") in group.files:
        cmd += ["-a", group.files[(tag, "alb")], "--noisy-aux"]
        if (tag, "nrm") in group.files:
            cmd += ["-n", group.files[(tag, "nrm")]]
    if threads:
        cmd += ["--threads", str(threads)]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit("%s failed:\n%s%s" % (" ".join(cmd), r.stdout, r.stderr))
    return exr.read_rgb(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--weights", action="append", default=[], help=".tza, checkpoint .pth or run directory")
    ap.add_argument("--data", required=True, help="dataset root (as written by `himalaya dataset`)")
    ap.add_argument("--split", default="valid")
    ap.add_argument("--spp", help="comma-separated input tags (default all)")
    ap.add_argument("--metric-exposure", default="json", help="json (else auto), auto, or a number")
    ap.add_argument("--csv", help="write one row per scene, spp and model")
    ap.add_argument("--output-dir", help="write denoised EXRs <base>_<tag>.<model>.exr here")
    ap.add_argument("--device", default="auto")
    ap.add_argument("--threads", type=int)
    ap.add_argument("--limit", type=int, help="first N scenes only")
    ap.add_argument("--himalaya", help="the himalaya binary: also run its CLI denoisers on every image")
    ap.add_argument("--cli", default="atrous", help="comma-separated CLI runs with --himalaya: atrous, and "
                                                   "unet:<weights.tza> for the C++ unet (default atrous)")
    ap.add_argument("--baseline", help="label the others are compared with (default cli-atrous if run)")
    a = ap.parse_args(argv)
    if a.threads:
        torch.set_num_threads(a.threads)
    device = ("cuda" if torch.cuda.is_available() else "cpu") if a.device == "auto" else a.device
    torch.backends.cudnn.allow_tf32 = False  # full fp32 convolutions on a GPU too: metrics, not speed
    models = []
    for path in a.weights:
        m = load_model(path).to(device).eval()
        label = os.path.splitext(os.path.basename(path.rstrip("/")))[0]
        models.append((label, m))
        print("%s: %s, %d inputs" % (label, m.variant, m.in_channels), flush=True)
    cli = []
    if a.himalaya:
        for item in a.cli.split(","):
            kind, _, w = item.partition(":")
            if kind == "atrous":
                cli.append(("cli-atrous", ["--denoiser", "atrous"]))
            elif kind == "unet" and w:
                cli.append(("cli-unet-" + os.path.splitext(os.path.basename(w))[0],
                            ["--denoiser", "unet", "--weights", w]))
            else:
                ap.error("--cli: atrous or unet:<weights.tza>, not %r" % item)
    if not models and not cli:
        ap.error("give --weights and/or --himalaya")
    tmp = tempfile.TemporaryDirectory()
    groups = data.discover(os.path.join(a.data, a.split))
    if a.limit:
        groups = groups[:a.limit]
    tags = set(a.spp.split(",")) if a.spp else None
    if a.output_dir:
        os.makedirs(a.output_dir, exist_ok=True)
    rows = []
    scene_tags = {}  # the scene's <base>.json "tags" (glass, caustics, ...), when present
    t0 = time.time()
    for g in groups:
        ref = exr.read_rgb(g.files[(g.reference, "hdr")])
        if a.metric_exposure in ("json", "auto"):
            auto = color.autoexposure(ref)
            mexp = data.metric_exposure(g, auto) if a.metric_exposure == "json" else auto
        else:
            mexp = float(a.metric_exposure)
        for tag in g.inputs:
            if tags is not None and tag not in tags:
                continue
            rgb = exr.read_rgb(g.files[(tag, "hdr")])
            alb = exr.read_rgb(g.files[(tag, "alb")]) if (tag, "alb") in g.files else None
            nrm = exr.read_rgb(g.files[(tag, "nrm")]) if (tag, "nrm") in g.files else None
            p, s = metrics(rgb, ref, mexp)
            hard = g.meta.get("tags", []) if isinstance(g.meta, dict) else []
            scene_tags[g.key] = [t for t in hard if isinstance(t, str)]
            rows.append({"scene": g.key, "spp": tag, "model": "noisy", "psnr": p, "ssim": s})
            line = ["%s %s: noisy %.2f dB %.4f" % (g.key, tag, p, s)]
            for label, m in models:
                need = {3: (None, None), 6: (alb, None), 9: (alb, nrm)}[m.in_channels]
                if m.in_channels >= 6 and alb is None or m.in_channels == 9 and nrm is None:
                    raise SystemExit("%s %s: %s needs albedo%s" % (g.key, tag, label, " and normal" * (m.in_channels == 9)))
                out, _, _ = infer.denoise(m, rgb, need[0], need[1], device=device)
                p, s = metrics(out, ref, mexp)
                rows.append({"scene": g.key, "spp": tag, "model": label, "psnr": p, "ssim": s})
                line.append("%s %.2f dB %.4f" % (label, p, s))
                if a.output_dir:
                    exr.write_exr(os.path.join(a.output_dir, "%s_%s.%s.exr" % (g.key.replace("/", "_"), tag, label)), out)
            for label, cmd in cli:
                out = run_cli(a.himalaya, cmd, g, tag, tmp.name, a.threads)
                p, s = metrics(out, ref, mexp)
                rows.append({"scene": g.key, "spp": tag, "model": label, "psnr": p, "ssim": s})
                line.append("%s %.2f dB %.4f" % (label, p, s))
            print("  ".join(line), flush=True)
    print("\nmean over %d scenes (%.0f s):" % (len(groups), time.time() - t0))
    labels = ["noisy"] + [lbl for lbl, _ in models] + [lbl for lbl, _ in cli]
    for tag in sorted({r["spp"] for r in rows}):
        parts = []
        for lbl in labels:
            sel = [r for r in rows if r["spp"] == tag and r["model"] == lbl]
            parts.append("%s %.2f dB %.4f" % (lbl, np.mean([r["psnr"] for r in sel]), np.mean([r["ssim"] for r in sel])))
        print("  spp %s: %s" % (tag, "  ".join(parts)))
    hard_tags = sorted({t for v in scene_tags.values() for t in v})
    if hard_tags:
        print("\nmean over all spp, by scene tag (scenes):")
        for ht in hard_tags:
            parts = []
            for lbl in labels:
                sel = [r for r in rows if r["model"] == lbl and ht in scene_tags.get(r["scene"], [])]
                parts.append("%s %.2f dB %.4f" % (lbl, np.mean([r["psnr"] for r in sel]), np.mean([r["ssim"] for r in sel])))
            print("  %s (%d): %s" % (ht, sum(ht in v for v in scene_tags.values()), "  ".join(parts)))
    baseline = a.baseline or ("cli-atrous" if any(lbl == "cli-atrous" for lbl, _ in cli) else None)
    if baseline:
        print("\nagainst %s, per spp: mean PSNR gain, worst scene's gain, scenes with higher SSIM:" % baseline)
        base = {(r["scene"], r["spp"]): r for r in rows if r["model"] == baseline}
        for lbl in labels:
            if lbl in ("noisy", baseline):
                continue
            for tag in sorted({r["spp"] for r in rows}):
                sel = [r for r in rows if r["model"] == lbl and r["spp"] == tag]
                gains = [r["psnr"] - base[(r["scene"], tag)]["psnr"] for r in sel]
                better = sum(r["ssim"] > base[(r["scene"], tag)]["ssim"] for r in sel)
                worst = min(range(len(sel)), key=lambda k: gains[k])
                print("  %s spp %s: %+.2f dB mean, worst %+.2f dB (%s), SSIM higher on %d/%d" % (
                    lbl, tag, np.mean(gains), gains[worst], sel[worst]["scene"], better, len(sel)))
    tmp.cleanup()
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=["scene", "spp", "model", "psnr", "ssim"])
            w.writeheader()
            for r in rows:
                w.writerow(dict(r, psnr="%.4f" % r["psnr"], ssim="%.5f" % r["ssim"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
