#!/usr/bin/env python3
"""Encodes a dataset directory (what `himalaya dataset` writes) into the trainer's fp16 cache.

    python3 training/preprocess.py DIR OUT [--splits train,valid] [--jobs 8]

For every group: exposure = OIDN autoexposure of the reference; colour -> min(PU(colour * exposure)
* 0.318967, 1), albedo clamped to [0,1], normal clamped to [-1,1] then * 0.5 + 0.5, NaN -> 0, fp16
(oidn-compat.md §6.2). Writes OUT/<split>/images.tza (one hwc fp16 tensor per image, channels
hdr, alb, nrm) and OUT/<split>/index.json. The trainer then never decodes an EXR."""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from himalaya_train import data  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("out")
    ap.add_argument("--splits", default="train,valid")
    ap.add_argument("--jobs", type=int, default=max(1, min(8, (os.cpu_count() or 2) // 2)))
    ap.add_argument("--ref-features", default="hdr", help="features the reference must have (hdr; "
                                                          "hdr,alb,nrm for --clean-aux training)")
    a = ap.parse_args(argv)
    for split in a.splits.split(","):
        src = os.path.join(a.dir, split)
        if not os.path.isdir(src):
            print("%s: no such split, skipped" % src, flush=True)
            continue
        try:
            index = data.preprocess_split(src, os.path.join(a.out, split), a.jobs,
                                          ref_features=a.ref_features.split(","),
                                          log=lambda *m: print(*m, flush=True))
        except data.DatasetError as e:
            print("error: %s" % e, file=sys.stderr)
            return 1
        n = sum(len(g["inputs"]) for g in index["groups"])
        print("%s: %d groups, %d noisy samples -> %s" % (split, len(index["groups"]), n,
                                                         os.path.join(a.out, split)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
