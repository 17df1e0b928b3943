"""Training loss (oidn-compat.md §6.4): 0.16 * L1 + 0.84 * (1 - MS-SSIM), in the encoded (PU)
space, always computed in float32 (autocast off).

MS-SSIM: Gaussian window 11 / sigma 1.5, 'valid' filtering, C1 = 0.01^2, C2 = 0.03^2, 2x2 average
pool between scales (padded when odd), cs at the first scales and full SSIM at the last, each
averaged over H and W, combined per image and channel as prod(relu(v_s)^w_s), then averaged.
RT weights 0.2 x 5. Deviation for small images only: OIDN needs the smaller side > 160; here, when a
scale would be smaller than the window, the scales stop there and the remaining weights are
renormalized to sum 1 (used by the CPU tests' 64 px crops; 256 px training crops use all 5).
"""
import torch
import torch.nn.functional as F

from .color import ssim_maps

RT_WEIGHTS = (0.2, 0.2, 0.2, 0.2, 0.2)
WINDOW = 11


def _autocast_off(device_type):
    try:
        return torch.autocast(device_type=device_type, enabled=False)
    except (AttributeError, RuntimeError):  # very old torch
        return torch.cuda.amp.autocast(enabled=False)


def msssim(x, y, weights=RT_WEIGHTS):
    scales = 1
    h, w = x.shape[-2:]
    while scales < len(weights):
        h, w = (h + 1) // 2, (w + 1) // 2
        if min(h, w) < WINDOW:
            break
        scales += 1
    if min(x.shape[-2:]) < WINDOW:
        raise ValueError("MS-SSIM needs images of at least %d px" % WINDOW)
    wts = list(weights[:scales])
    total = sum(wts)
    wts = [v / total for v in wts]
    ms = None
    for s, weight in enumerate(wts):
        ssim, cs = ssim_maps(x, y)
        v = (ssim if s == scales - 1 else cs).mean(dim=(2, 3))
        term = torch.clamp(v, min=1e-6) ** weight  # relu, floored so the gradient stays finite
        ms = term if ms is None else ms * term
        if s < scales - 1:
            pad = (x.shape[-2] % 2, x.shape[-1] % 2)
            x = F.avg_pool2d(x, 2, padding=pad)
            y = F.avg_pool2d(y, 2, padding=pad)
    return ms.mean()


def l1_msssim(output, target, weights=RT_WEIGHTS):
    with _autocast_off(output.device.type):
        o, t = output.float(), target.float()
        l1 = (o - t).abs().mean()
        return 0.16 * l1 + 0.84 * (1.0 - msssim(o, t, weights))
