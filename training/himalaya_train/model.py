"""OIDN's `unet` and `unet_small` (oidn-compat.md §2.2) with exactly OIDN's module names, so
`state_dict()` exports straight to TZA (export.py) and loads into Himalaya's C++ `unet` and
tests/unet_reference/unet_reference.py.

The last conv (dec_conv0) is linear during training, as in OIDN's PyTorch model; inference applies
max(0, ·) (the runtime's final ReLU, §2.4): use `infer`.
"""
import torch
import torch.nn as nn
import torch.nn.functional as F

# ec1..ec5, dc4, dc3, dc2a, dc2b, dc1a, dc1b
CHANNELS = {
    "unet": (32, 48, 64, 80, 96, 112, 96, 64, 64, 64, 32),
    "unet_small": (32, 32, 32, 32, 32, 64, 64, 64, 32, 32, 32),
}

FEATURE_CHANNELS = {"hdr": 3, "alb": 3, "nrm": 3}


def conv(ic, oc):
    return nn.Conv2d(ic, oc, 3, padding=1)


class UNet(nn.Module):
    def __init__(self, in_channels=9, out_channels=3, variant="unet"):
        super().__init__()
        if variant not in CHANNELS:
            raise ValueError("unknown model %r (unet or unet_small)" % variant)
        self.variant = variant
        self.in_channels = in_channels
        ec1, ec2, ec3, ec4, ec5, dc4, dc3, dc2a, dc2b, dc1a, dc1b = CHANNELS[variant]
        ic, oc = in_channels, out_channels
        self.enc_conv0 = conv(ic, ec1)
        self.enc_conv1 = conv(ec1, ec1)
        self.enc_conv2 = conv(ec1, ec2)
        self.enc_conv3 = conv(ec2, ec3)
        self.enc_conv4 = conv(ec3, ec4)
        self.enc_conv5a = conv(ec4, ec5)
        self.enc_conv5b = conv(ec5, ec5)
        self.dec_conv4a = conv(ec5 + ec3, dc4)
        self.dec_conv4b = conv(dc4, dc4)
        self.dec_conv3a = conv(dc4 + ec2, dc3)
        self.dec_conv3b = conv(dc3, dc3)
        self.dec_conv2a = conv(dc3 + ec1, dc2a)
        self.dec_conv2b = conv(dc2a, dc2b)
        self.dec_conv1a = conv(dc2b + ic, dc1a)
        self.dec_conv1b = conv(dc1a, dc1b)
        self.dec_conv0 = conv(dc1b, oc)

    def forward(self, input):
        relu, pool = F.relu, lambda t: F.max_pool2d(t, 2, 2)

        def up(t):
            return F.interpolate(t, scale_factor=2.0, mode="nearest")

        x = relu(self.enc_conv0(input))
        x = pool1 = pool(relu(self.enc_conv1(x)))
        x = pool2 = pool(relu(self.enc_conv2(x)))
        x = pool3 = pool(relu(self.enc_conv3(x)))
        x = pool(relu(self.enc_conv4(x)))
        x = relu(self.enc_conv5a(x))
        x = relu(self.enc_conv5b(x))
        x = torch.cat([up(x), pool3], 1)
        x = relu(self.dec_conv4a(x))
        x = relu(self.dec_conv4b(x))
        x = torch.cat([up(x), pool2], 1)
        x = relu(self.dec_conv3a(x))
        x = relu(self.dec_conv3b(x))
        x = torch.cat([up(x), pool1], 1)
        x = relu(self.dec_conv2a(x))
        x = relu(self.dec_conv2b(x))
        x = torch.cat([up(x), input], 1)
        x = relu(self.dec_conv1a(x))
        x = relu(self.dec_conv1b(x))
        return self.dec_conv0(x)


def infer(model, x):
    """Runtime-style forward of an encoded N x C x H x W input of any size: zero-pad to a multiple
    of 16 at the bottom/right, run, crop, clamp to >= 0."""
    h, w = x.shape[-2:]
    ph, pw = (h + 15) // 16 * 16, (w + 15) // 16 * 16
    y = model(F.pad(x, (0, pw - w, 0, ph - h)))[..., :h, :w]
    return torch.clamp(torch.nan_to_num(y, nan=0.0), min=0.0)


def from_state_dict(state):
    """A UNet built from tensor shapes (variant and input channels detected, as the C++ loader
    does), weights loaded. `state` maps names to tensors or arrays."""
    state = {k: torch.as_tensor(v).float() for k, v in state.items()}
    if "enc_conv1b.weight" in state:
        raise ValueError("UNetLarge weights are not supported by the trainer")
    ic = state["enc_conv0.weight"].shape[1]
    ec = tuple(state[n + ".weight"].shape[0] for n in ("enc_conv0", "enc_conv2", "enc_conv3", "enc_conv4",
                                                      "enc_conv5a", "dec_conv4a", "dec_conv3a", "dec_conv2a",
                                                      "dec_conv2b", "dec_conv1a", "dec_conv1b"))
    variant = next((v for v, c in CHANNELS.items() if c == ec), None)
    if variant is None:
        raise ValueError("channel counts %s match neither unet nor unet_small" % (ec,))
    model = UNet(ic, state["dec_conv0.weight"].shape[0], variant)
    model.load_state_dict(state)
    return model


def feature_channels(features):
    return sum(FEATURE_CHANNELS[f] for f in features)
