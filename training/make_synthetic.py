#!/usr/bin/env python3
"""Writes a small synthetic dataset in the `himalaya dataset` layout (smoke tests only).

    python3 training/make_synthetic.py DIR [--train 8] [--valid 2] [--size 256] [--spp 1,4,16]"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from himalaya_train import synthetic  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("dir")
ap.add_argument("--train", type=int, default=8)
ap.add_argument("--valid", type=int, default=2)
ap.add_argument("--size", type=int, default=256)
ap.add_argument("--spp", default="1,4,16")
ap.add_argument("--seed", type=int, default=0)
a = ap.parse_args()
made = synthetic.write_dataset(a.dir, a.train, a.valid, (a.size, a.size), [int(s) for s in a.spp.split(",")], a.seed)
print("wrote %d train and %d valid scenes to %s" % (len(made["train"]), len(made["valid"]), a.dir))
