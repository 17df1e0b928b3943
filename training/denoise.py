#!/usr/bin/env python3
"""Denoises one image with the trainer's own PyTorch model (himalaya_train.model.UNet) loaded from
TZA weights, runtime-style (autoexposure of the colour unless --input-scale, PU, pad to 16,
max(0, .), inverse PU, / exposure): the PyTorch side of a C++ `unet` equality test.

    /usr/bin/python3 training/denoise.py --weights w.tza --color c.exr [--albedo a.exr] [--normal n.exr] \
        --output out.exr [--pu-output out_pu.f32] [--exposure-out e.txt]
    /usr/bin/python3 training/denoise.py --weights w.tza --width W --height H --color c.f32 ... --output out.f32

Inputs and outputs are EXR, or raw little-endian float32 H x W x 3 (row-major, as
tests/unet_reference/unet_reference.py uses) when the name ends in .f32 (then give --width and
--height). --pu-output writes the network output itself (encoded domain, after max(0, .)), which
is where the issue's 1e-3 tolerance applies."""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402
import torch  # noqa: E402

from himalaya_train import exr, infer, weights  # noqa: E402


def read(path, w, h):
    if path.endswith(".f32"):
        if not (w and h):
            sys.exit("%s: raw float32 input needs --width and --height" % path)
        return np.fromfile(path, dtype="<f4").reshape(h, w, 3)
    return exr.read_rgb(path)


def write(path, img):
    if path.endswith(".f32"):
        np.ascontiguousarray(img, dtype="<f4").tofile(path)
    else:
        exr.write_exr(path, img, half=False)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--weights", required=True)
    ap.add_argument("--color", required=True)
    ap.add_argument("--albedo")
    ap.add_argument("--normal")
    ap.add_argument("--width", type=int)
    ap.add_argument("--height", type=int)
    ap.add_argument("--input-scale", type=float, help="exposure to use instead of the autoexposure")
    ap.add_argument("--output", required=True)
    ap.add_argument("--pu-output", help="the network output in the encoded domain")
    ap.add_argument("--exposure-out")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--device", default="cpu")
    a = ap.parse_args(argv)
    torch.set_num_threads(a.threads)
    torch.backends.cudnn.allow_tf32 = False  # full fp32 convolutions on a GPU too: metrics, not speed
    model = weights.load_tza_model(a.weights)
    rgb = read(a.color, a.width, a.height)
    alb = read(a.albedo, a.width, a.height) if a.albedo else None
    nrm = read(a.normal, a.width, a.height) if a.normal else None
    need = {3: (), 6: ("albedo",), 9: ("albedo", "normal")}[model.in_channels]
    if ("albedo" in need) != (alb is not None) or ("normal" in need) != (nrm is not None):
        sys.exit("%s has %d inputs: give %s" % (a.weights, model.in_channels,
                                                 "colour only" if not need else "colour, " + " and ".join(need)))
    out, pu, exposure = infer.denoise(model, rgb, alb, nrm, exposure=a.input_scale, device=a.device)
    write(a.output, out)
    if a.pu_output:
        write(a.pu_output, pu)
    if a.exposure_out:
        with open(a.exposure_out, "w") as f:
            f.write(repr(float(exposure)) + "\n")
    print("%s: %dx%d, %s, %d inputs, exposure %.6g -> %s" % (
        a.color, rgb.shape[1], rgb.shape[0], model.variant, model.in_channels, exposure, a.output))
    return 0


if __name__ == "__main__":
    sys.exit(main())
