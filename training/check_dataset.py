#!/usr/bin/env python3
"""Checks a `himalaya dataset` directory against the layout the trainer reads (oidn-compat.md §6.1)
and prints its groups. Exit status 0 when every group is complete, 1 otherwise.

    /usr/bin/python3 training/check_dataset.py DIR [--splits train,valid] [--decode]

Each split DIR/<split>/ must hold groups <base>_<tag>.<feature>.exr: every noisy tag (zero-padded
spp) with hdr, alb and nrm, and the reference tag (`ref`, sorting last) with hdr, alb and nrm. All
images of a group must have one size. --decode also reads every pixel and reports non-finite
values."""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402

from himalaya_train import data, exr  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("--splits", default="train,valid")
    ap.add_argument("--features", default="hdr,alb,nrm", help="features every noisy tag needs")
    ap.add_argument("--ref-features", default="hdr,alb,nrm", help="features the reference needs")
    ap.add_argument("--decode", action="store_true", help="decode every file and check its pixels")
    ap.add_argument("--quiet", action="store_true", help="print only problems and the summary")
    a = ap.parse_args(argv)
    features = a.features.split(",")
    ref_features = a.ref_features.split(",")
    bad = 0
    for split in a.splits.split(","):
        split_dir = os.path.join(a.dir, split)
        if not os.path.isdir(split_dir):
            print("%s: missing split directory" % split_dir)
            bad += 1
            continue
        groups = data.discover(split_dir)
        problems = data.check_groups(groups, features, ref_features)
        if a.decode:
            for g in groups:
                for (tag, feat), path in sorted(g.files.items()):
                    try:
                        img = exr.read_rgb(path)
                    except (OSError, exr.ExrError) as e:
                        problems.append(str(e))
                        continue
                    nonfinite = int((~np.isfinite(img)).sum())
                    if nonfinite:
                        problems.append("%s: %d non-finite values" % (path, nonfinite))
        samples = sum(len(g.inputs) for g in groups)
        for g in groups if not a.quiet else []:
            h, w = exr.read_size(g.files[(g.reference, "hdr")]) if (g.reference, "hdr") in g.files else (0, 0)
            meta = " exposure %s" % g.meta["exposure"] if isinstance(g.meta, dict) and "exposure" in g.meta else ""
            print("%s/%s: %dx%d inputs %s reference %s features %s%s" % (
                split, g.key, w, h, ",".join(g.inputs), g.reference,
                ",".join(sorted({f for _, f in g.files})), meta))
        for p in problems:
            print("%s: PROBLEM: %s" % (split, p))
        print("%s: %d groups, %d noisy samples, %d files, %d problems" % (
            split, len(groups), samples, sum(len(g.files) for g in groups), len(problems)))
        bad += len(problems)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
