"""Runtime-style denoising of whole images with a PyTorch UNet, as Himalaya's C++ `unet` and OIDN
do it (oidn-compat.md §4, §6.6): exposure from the noisy colour's autoexposure (or given), encode,
pad to 16, run, max(0, ·), decode."""
import numpy as np
import torch

from . import color
from .model import infer


def encode_input(rgb, albedo=None, normal=None, exposure=None):
    """(1 x C x H x W float32 tensor, exposure) from H x W x 3 arrays."""
    if exposure is None:
        exposure = color.autoexposure(rgb)
    parts = [color.encode_hdr(torch.from_numpy(np.ascontiguousarray(rgb, np.float32)), exposure, clamp_one=False)]
    if albedo is not None:
        parts.append(color.encode_albedo(torch.from_numpy(np.ascontiguousarray(albedo, np.float32))))
    if normal is not None:
        parts.append(color.encode_normal(torch.from_numpy(np.ascontiguousarray(normal, np.float32))))
    return torch.cat(parts, 2).permute(2, 0, 1)[None].contiguous(), exposure


def denoise(model, rgb, albedo=None, normal=None, exposure=None, device="cpu"):
    """Denoised H x W x 3 float32 array and the network output in the encoded (PU) domain."""
    x, exposure = encode_input(rgb, albedo, normal, exposure)
    with torch.no_grad():
        y = infer(model.to(device).eval(), x.to(device)).float().cpu()
    out = color.decode_hdr(y, exposure)
    return out[0].permute(1, 2, 0).contiguous().numpy(), y[0].permute(1, 2, 0).contiguous().numpy(), exposure
