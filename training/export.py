#!/usr/bin/env python3
"""Exports a training checkpoint to fp16 TZA weights for Himalaya's C++ `unet` (and OIDN).

    python3 training/export.py --checkpoint results/rt_hdr_alb_nrm [-o weights/rt_hdr_alb_nrm.tza]
    python3 training/export.py --random-init --model unet --features hdr,alb,nrm --seed 1 -o w.tza

--checkpoint takes a .pth file, a checkpoints/ 'latest' file or a run directory (its latest
checkpoint). The default output is <run dir>/<name>.tza. Tensors keep the state_dict order and
names (oidn-compat.md §2); 4-D weights get layout oihw, biases x; TZA version 2.0.
--random-init writes PyTorch's default initialization (seeded), for loader tests."""
import argparse
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import torch  # noqa: E402

from himalaya_train import model as model_lib  # noqa: E402
from himalaya_train import weights  # noqa: E402


def git_commit():
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], cwd=os.path.dirname(os.path.abspath(__file__)),
                              capture_output=True, text=True, timeout=10).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", help="checkpoint .pth, 'latest' file or run directory")
    ap.add_argument("--random-init", action="store_true")
    ap.add_argument("--model", default="unet", choices=["unet", "unet_small"])
    ap.add_argument("--features", default="hdr,alb,nrm")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--fp32", action="store_true", help="float32 tensors (OIDN 2.x itself wants fp16)")
    ap.add_argument("--provenance", help="also write this JSON file: run config, step, GPU seconds, commit")
    ap.add_argument("-o", "--output")
    a = ap.parse_args(argv)
    info = {}
    if a.random_init:
        torch.manual_seed(a.seed)
        features = a.features.split(",")
        net = model_lib.UNet(model_lib.feature_channels(features), 3, a.model)
        state = net.state_dict()
        out = a.output or "random_%s_%d.tza" % (a.model, net.in_channels)
        info = {"random_init": True, "model": a.model, "features": features, "seed": a.seed}
    elif a.checkpoint:
        from train import load_checkpoint, resolve_resume
        path = resolve_resume(a.checkpoint)
        ckpt = load_checkpoint(path)
        state = ckpt["model_state"]
        cfg = ckpt["config"]
        run_dir = os.path.dirname(os.path.dirname(os.path.abspath(path)))
        out = a.output or os.path.join(run_dir, cfg["name"] + ".tza")
        info = {"checkpoint": os.path.abspath(path), "step": ckpt["step"], "epoch": ckpt.get("epoch"),
                "train_seconds": ckpt.get("train_seconds"), "config": cfg, "torch": ckpt.get("torch"),
                "finished": ckpt["step"] >= cfg.get("total_steps", 0)}
        if not info["finished"]:
            print("note: step %d of %d, the schedule has not finished" % (ckpt["step"], cfg.get("total_steps", 0)))
    else:
        ap.error("give --checkpoint or --random-init")
    if os.path.dirname(out):
        os.makedirs(os.path.dirname(out), exist_ok=True)
    weights.state_to_tza(state, out, dtype="f" if a.fp32 else "h")
    info.update({"output": os.path.abspath(out), "bytes": os.path.getsize(out), "export_commit": git_commit()})
    if a.provenance:
        with open(a.provenance, "w") as f:
            json.dump(info, f, indent=1)
    print("wrote %s (%d tensors, %d bytes)" % (out, len(state), os.path.getsize(out)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
