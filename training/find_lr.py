#!/usr/bin/env python3
"""Learning-rate range test (as OIDN's find_lr.py): trains from scratch while the learning rate
grows exponentially from --min-lr to --max-lr, and records the smoothed loss (beta 0.98). Stops
when the smoothed loss exceeds 4x its minimum. Writes a CSV and prints two suggestions: the lr of
the steepest descent of the smoothed loss, and a tenth of the lr at its minimum. A guide for
--lr (the OneCycle max_lr) when the GPU budget is far below OIDN's 2000 epochs; a longer
training then decides (docs/training.md: deviations need a measured validation gain).

    python3 training/find_lr.py --data preproc/himalaya --features hdr,alb,nrm --model unet \
        --batch 16 --steps 400 -o results/find_lr_unet.csv"""
import argparse
import csv
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import torch  # noqa: E402

from himalaya_train.data import CachedSplit, _rand_gen  # noqa: E402
from himalaya_train.loss import l1_msssim  # noqa: E402
from himalaya_train.model import UNet  # noqa: E402
from train import autocast  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="preprocessed root (uses DATA/train)")
    ap.add_argument("--features", default="hdr,alb,nrm")
    ap.add_argument("--model", default="unet", choices=["unet", "unet_small"])
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--crop", type=int, default=256)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--min-lr", type=float, default=1e-7)
    ap.add_argument("--max-lr", type=float, default=1e-1)
    ap.add_argument("--precision", default="auto", choices=["auto", "bf16", "fp32"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--device", default="auto")
    ap.add_argument("--threads", type=int)
    ap.add_argument("-o", "--output", default="find_lr.csv")
    a = ap.parse_args(argv)
    if a.threads:
        torch.set_num_threads(a.threads)
    device = torch.device(("cuda" if torch.cuda.is_available() else "cpu") if a.device == "auto" else a.device)
    if device.type == "cuda":
        torch.backends.cudnn.benchmark = True
    precision = a.precision if a.precision != "auto" else ("bf16" if device.type == "cuda" else "fp32")
    amp_dtype = torch.bfloat16 if precision == "bf16" else None
    features = a.features.split(",")
    split = CachedSplit(os.path.join(a.data, "train"), device, features, log=lambda *m: print(*m, flush=True))
    torch.manual_seed(a.seed)
    model = UNet(split.in_channels, 3, a.model).to(device)
    channels_last = device.type == "cuda"
    if channels_last:
        model = model.to(memory_format=torch.channels_last)
    opt = torch.optim.Adam(model.parameters(), lr=a.min_lr)
    n = len(split.samples)
    rows, avg, best = [], 0.0, float("inf")
    perm, t0 = None, time.time()
    if n < a.batch:
        sys.exit("%d training samples but --batch %d" % (n, a.batch))
    for i in range(a.steps):
        lr = a.min_lr * (a.max_lr / a.min_lr) ** (i / max(1, a.steps - 1))
        for g in opt.param_groups:
            g["lr"] = lr
        spe = max(1, n // a.batch)
        if i % spe == 0:
            perm = torch.randperm(n, generator=_rand_gen(a.seed, 7, i // spe))
        ids = perm[(i % spe) * a.batch:(i % spe + 1) * a.batch]
        x, y = split.train_batch(ids, a.crop, a.seed, i, device)
        if channels_last:
            x = x.contiguous(memory_format=torch.channels_last)
        with autocast(device, amp_dtype):
            out = model(x if amp_dtype is not None else x.float())
        loss = l1_msssim(out, y)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        v = float(loss)
        if not math.isfinite(v):
            print("step %d lr %.3g: loss is not finite, stopping" % (i, lr))
            break
        avg = 0.98 * avg + 0.02 * v
        smooth = avg / (1 - 0.98 ** (i + 1))
        rows.append((i, lr, v, smooth))
        best = min(best, smooth)
        if i % 25 == 0:
            print("step %d lr %.3g loss %.5f smoothed %.5f (%.1f steps/s)" % (
                i, lr, v, smooth, (i + 1) / (time.time() - t0)), flush=True)
        if i > 20 and smooth > 4 * best:
            print("step %d lr %.3g: smoothed loss above 4x its minimum, stopping" % (i, lr))
            break
    with open(a.output, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["step", "lr", "loss", "smoothed"])
        w.writerows([(i, "%.6g" % lr, "%.6f" % v, "%.6f" % s) for i, lr, v, s in rows])
    if len(rows) > 10:
        k = min(range(len(rows)), key=lambda j: rows[j][3])
        slopes = [((rows[j + 5][3] - rows[j - 5][3]) / math.log(rows[j + 5][1] / rows[j - 5][1]), j)
                  for j in range(5, len(rows) - 5)]
        steep = min(slopes)[1] if slopes else k
        print("minimum smoothed loss %.5f at lr %.3g (a tenth: %.3g); steepest descent at lr %.3g" % (
            rows[k][3], rows[k][1], rows[k][1] / 10, rows[steep][1]))
    print("wrote %s" % a.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
