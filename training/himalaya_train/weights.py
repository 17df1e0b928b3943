"""state_dict <-> TZA weights (oidn-compat.md §1, §6.6): every 4-D `*.weight` gets layout `oihw`,
every 1-D tensor `x`, in state_dict order, fp16 by default; anything else is an error."""
import torch

from . import model as model_lib
from . import tza


def state_to_tza(state, path, dtype="h"):
    tensors = []
    for name, t in state.items():
        t = t.detach().cpu().float()
        if name.startswith("_orig_mod."):
            name = name[len("_orig_mod."):]
        if t.dim() == 4 and name.endswith(".weight"):
            layout = "oihw"
        elif t.dim() == 1:
            layout = "x"
        else:
            raise ValueError("tensor %s has shape %s: only 4-D weights and 1-D biases export" % (name, tuple(t.shape)))
        tensors.append((name, t.numpy(), layout))
    tza.write_tza(path, tensors, dtype=dtype)


def tza_state(path):
    """The state_dict of a TZA weights file (fp16 widened to fp32 exactly)."""
    return {name: torch.from_numpy(arr.astype("float32")) for name, (arr, _) in tza.read_tza(path).items()}


def load_tza_model(path):
    """The UNet of a TZA weights file (fp16 widened to fp32 exactly)."""
    return model_lib.from_state_dict(tza_state(path))


def fp16_rounded(state):
    """The state with every tensor rounded to fp16 and back: what an fp16 export holds."""
    return {k: v.detach().cpu().half().float() for k, v in state.items()}


def warm_start_state(source, target):
    """`target`'s state (a UNet's state_dict) filled from `source`, the state of the same network
    with as many or more inputs (9 -> 6 -> 3: hdr, alb, nrm in that order): every tensor is copied,
    and the two that see the inputs, enc_conv0 and dec_conv1a (whose input is [upsampled, input]),
    keep the slices of the inputs the target has. Shapes that do not fit raise ValueError."""
    out = {}
    ic_t, ic_s = target["enc_conv0.weight"].shape[1], source["enc_conv0.weight"].shape[1]
    if ic_s < ic_t:
        raise ValueError("warm start from %d inputs to %d: the source needs at least as many" % (ic_s, ic_t))
    for name, t in target.items():
        s = source.get(name)
        if s is None:
            raise ValueError("warm start: the source has no tensor %s" % name)
        s = s.detach().cpu().float()
        if name == "enc_conv0.weight":
            s = s[:, :ic_t]
        elif name == "dec_conv1a.weight":
            up = s.shape[1] - ic_s
            s = torch.cat([s[:, :up], s[:, up:up + ic_t]], 1)
        if tuple(s.shape) != tuple(t.shape):
            raise ValueError("warm start: %s is %s in the source, %s here" % (name, tuple(s.shape), tuple(t.shape)))
        out[name] = s.to(t.dtype).clone()
    return out
