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


def load_tza_model(path):
    """The UNet of a TZA weights file (fp16 widened to fp32 exactly)."""
    state = {name: torch.from_numpy(arr.astype("float32")) for name, (arr, _) in tza.read_tza(path).items()}
    return model_lib.from_state_dict(state)


def fp16_rounded(state):
    """The state with every tensor rounded to fp16 and back: what an fp16 export holds."""
    return {k: v.detach().cpu().half().float() for k, v in state.items()}
