"""A tiny synthetic dataset in the `himalaya dataset` layout (oidn-compat.md §6.1), written with
our EXR writer: for tests and smoke runs, not for training real weights.

Each scene: a few axis-aligned boxes with their own albedo, normal and emitted-ish radiance over a
gradient background; noisy colour = reference * (1 + noise / sqrt(spp)), noisy aux = clean aux
plus a little noise."""
import json
import os

import numpy as np

from . import exr


def scene(rng, h, w):
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    alb = np.empty((h, w, 3), np.float32)
    alb[:] = rng.uniform(0.2, 0.8, 3)
    nrm = np.zeros((h, w, 3), np.float32)
    nrm[..., 2] = 1.0
    light = 0.2 + 0.8 * (xx / w)[..., None] * rng.uniform(0.5, 2.0, 3)
    for _ in range(rng.integers(3, 7)):
        y0, x0 = rng.integers(0, h - 8), rng.integers(0, w - 8)
        y1, x1 = y0 + rng.integers(6, h // 2), x0 + rng.integers(6, w // 2)
        alb[y0:y1, x0:x1] = rng.uniform(0.05, 0.95, 3)
        n = rng.normal(size=3).astype(np.float32)
        nrm[y0:y1, x0:x1] = n / np.linalg.norm(n)
        light[y0:y1, x0:x1] *= rng.uniform(0.3, 3.0)
    shade = np.clip(0.3 + 0.7 * nrm[..., 2:3], 0.05, 1.0)
    return (alb * light * shade).astype(np.float32), alb, nrm


def write_dataset(root, train=2, valid=1, size=(64, 64), spp=(1, 4), seed=0, exposure_json=True):
    """Writes root/train and root/valid; returns {split: [base, ...]}."""
    rng = np.random.default_rng(seed)
    h, w = size
    made = {}
    for split, count in (("train", train), ("valid", valid)):
        d = os.path.join(root, split)
        os.makedirs(d, exist_ok=True)
        made[split] = []
        for k in range(count):
            s = seed * 1000 + (0 if split == "train" else 500) + k
            base = "scene_%06d" % s
            made[split].append(base)
            ref, alb, nrm = scene(rng, h, w)
            exr.write_exr(os.path.join(d, base + "_ref.hdr.exr"), ref)
            exr.write_exr(os.path.join(d, base + "_ref.alb.exr"), alb)
            exr.write_exr(os.path.join(d, base + "_ref.nrm.exr"), nrm)
            for n in spp:
                tag = "%04d" % n
                noisy = ref * np.maximum(0.0, 1.0 + rng.normal(size=ref.shape) * (1.5 / np.sqrt(n)))
                a = np.clip(alb + rng.normal(size=alb.shape) * 0.05 / np.sqrt(n), 0, 1)
                nn = np.clip(nrm + rng.normal(size=nrm.shape) * 0.05 / np.sqrt(n), -1, 1)
                exr.write_exr(os.path.join(d, "%s_%s.hdr.exr" % (base, tag)), noisy)
                exr.write_exr(os.path.join(d, "%s_%s.alb.exr" % (base, tag)), a)
                exr.write_exr(os.path.join(d, "%s_%s.nrm.exr" % (base, tag)), nn)
            if exposure_json:
                with open(os.path.join(d, base + ".json"), "w") as f:
                    json.dump({"exposure": 1.0, "seed": s}, f)
    return made
