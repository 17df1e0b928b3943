"""The transforms the C++ `unet` applies (oidn-compat.md §4) and the metric display transform
(exposure, ACES Narkowicz as shaders/common/tonemap.glsl, sRGB; PSNR and SSIM as
base/src/image_metrics.cpp). Torch versions work on any device and dtype float32."""
import numpy as np
import torch
import torch.nn.functional as F

FLT_MAX = float(np.finfo(np.float32).max)

PU_A, PU_B, PU_C, PU_D = 1.41283765e+03, 1.64593172e+00, 4.31384981e-01, -2.94139609e-03
PU_E, PU_F, PU_G = 1.92653254e-01, 6.26026094e-03, 9.98620152e-01
PU_Y0, PU_Y1 = 1.57945760e-06, 3.22087631e-02
PU_X0, PU_X1 = 2.23151711e-03, 3.70974749e-01


def pu_forward(y):
    """PU of linear y >= 0 (not normalized)."""
    return torch.where(y <= PU_Y0, PU_A * y,
                       torch.where(y <= PU_Y1, PU_B * torch.pow(y.clamp(min=0), PU_C) + PU_D,
                                   PU_E * torch.log(y + PU_F) + PU_G))


def pu_inverse(x):
    return torch.where(x <= PU_X0, x / PU_A,
                       torch.where(x <= PU_X1, torch.pow(((x - PU_D) / PU_B).clamp(min=0), 1.0 / PU_C),
                                   torch.exp((x - PU_G) / PU_E) - PU_F))


# 1 / PU(65504) in float32, like OIDN (0.31896716).
PU_NORM = float(np.float32(1.0) / np.float32(pu_forward(torch.tensor(65504.0, dtype=torch.float32)).item()))


def sanitize_hdr(x):
    """NaN -> 0, then clamp to [0, FLT_MAX] (so +Inf -> FLT_MAX)."""
    return torch.clamp(torch.nan_to_num(x, nan=0.0, posinf=FLT_MAX, neginf=0.0), 0.0, FLT_MAX)


def encode_hdr(x, exposure, clamp_one):
    """Network encoding of linear HDR colour: PU(sanitize(x * exposure)) * PU_NORM; training data
    additionally clamps to <= 1 (oidn-compat §4.10), the runtime does not."""
    v = pu_forward(sanitize_hdr(x * exposure)) * PU_NORM
    return v.clamp(max=1.0) if clamp_one else v


def decode_hdr(x, exposure):
    """Inverse of encode_hdr for a network output: max(0, nan->0), PU inverse, / exposure."""
    y = torch.clamp(torch.nan_to_num(x, nan=0.0), min=0.0)
    y = pu_inverse(y * (1.0 / PU_NORM))
    return y * (1.0 / exposure if exposure != 0 else 0.0)


def encode_albedo(x):
    return torch.clamp(torch.nan_to_num(x, nan=0.0, posinf=1.0, neginf=0.0), 0.0, 1.0)


def encode_normal(x):
    return torch.clamp(torch.nan_to_num(x, nan=0.0, posinf=1.0, neginf=-1.0), -1.0, 1.0) * 0.5 + 0.5


def autoexposure(color):
    """OIDN autoexposure (§4.3) of an H x W x 3 array: 0.18 / 2^mean(log2(bin mean luminance))
    over ~16 px bins with mean > 1e-8; 1 if none. Sums in float64; result rounded to float32."""
    c = np.asarray(color, dtype=np.float64)
    c = np.clip(np.nan_to_num(c, nan=0.0, posinf=FLT_MAX, neginf=0.0), 0.0, FLT_MAX)
    h, w = c.shape[:2]
    lum = 0.212671 * c[:, :, 0] + 0.715160 * c[:, :, 1] + 0.072169 * c[:, :, 2]
    nbh, nbw = (h + 15) // 16, (w + 15) // 16
    ys = np.arange(nbh + 1) * h // nbh
    xs = np.arange(nbw + 1) * w // nbw
    sums = np.add.reduceat(np.add.reduceat(lum, ys[:-1], axis=0), xs[:-1], axis=1)
    counts = np.outer(np.diff(ys), np.diff(xs))
    means = sums / counts
    means = means[means > 1e-8]
    if means.size == 0:
        return 1.0
    return float(np.float32(0.18 / 2.0 ** np.mean(np.log2(means))))


# --------------------------------------------------------------------------------------------------
# Metrics (the CLI's `denoise --ref`: display transform, then PSNR / SSIM on the 3 colour channels)

def aces_narkowicz(x):
    a, b, c, d, e = 2.51, 0.03, 2.43, 0.59, 0.14
    x = torch.where(torch.isnan(x), torch.zeros_like(x), x).clamp(0.0, 64.0)
    return torch.clamp((x * (a * x + b)) / (x * (c * x + d) + e), 0.0, 1.0)


def srgb_encode(x):
    return torch.where(x <= 0.0031308, 12.92 * x, 1.055 * torch.pow(x.clamp(min=0.0031308), 1.0 / 2.4) - 0.055)


def display_transform(hdr, exposure):
    """sRGB(ACES(hdr * exposure)), in [0, 1]. exposure: float or a tensor broadcastable to hdr."""
    return srgb_encode(aces_narkowicz(hdr * exposure))


def psnr(a, b):
    """PSNR in dB of images N x C x H x W (per image, shape N), peak 1."""
    mse = ((a - b) ** 2).flatten(1).mean(1)
    return 10.0 * torch.log10(1.0 / mse.clamp(min=1e-20))


_WINDOWS = {}


def _gaussian(size=11, sigma=1.5, dtype=torch.float32, device=None):
    # Cached per device and dtype: a fresh host-to-device copy every call would synchronize the
    # CUDA stream several times per training step.
    key = (size, sigma, dtype, str(device))
    g = _WINDOWS.get(key)
    if g is None:
        g = torch.exp(-((torch.arange(size, dtype=torch.float64) - size // 2) ** 2) / (2 * sigma * sigma))
        g = _WINDOWS[key] = (g / g.sum()).to(dtype=dtype, device=device)
    return g


def ssim_maps(x, y, data_range=1.0):
    """(ssim, cs) maps of N x C x H x W, Gaussian window 11 / sigma 1.5, 'valid' filtering."""
    c = x.shape[1]
    g = _gaussian(dtype=x.dtype, device=x.device)
    gh = g.view(1, 1, 1, -1).repeat(c, 1, 1, 1)
    gv = g.view(1, 1, -1, 1).repeat(c, 1, 1, 1)

    # The five moments in one separable depthwise blur (5C channels): fewer, larger kernels.
    gh = gh.repeat(5, 1, 1, 1)
    gv = gv.repeat(5, 1, 1, 1)
    m = F.conv2d(F.conv2d(torch.cat([x, y, x * x, y * y, x * y], 1), gh, groups=5 * c), gv, groups=5 * c)
    mx, my, mxx, myy, mxy = m.split(c, 1)
    c1, c2 = (0.01 * data_range) ** 2, (0.03 * data_range) ** 2
    vx = mxx - mx * mx
    vy = myy - my * my
    cxy = mxy - mx * my
    cs = (2 * cxy + c2) / (vx + vy + c2)
    ssim = ((2 * mx * my + c1) / (mx * mx + my * my + c1)) * cs
    return ssim, cs


def ssim(a, b):
    """Mean SSIM per image (N), averaged over channels, like base::ssim."""
    s, _ = ssim_maps(a, b)
    return s.mean(dim=(1, 2, 3))
