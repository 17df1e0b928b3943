#!/usr/bin/env python3
"""Train OIDN's `unet` / `unet_small` on a preprocessed Himalaya dataset (docs/training.md).

    python3 training/train.py --data preproc --name rt_hdr_alb_nrm --features hdr,alb,nrm \
        --epochs 200 --time-limit 540            # first piece; checkpoints and exits before 540 s
    python3 training/train.py --resume results/rt_hdr_alb_nrm/checkpoints/latest --time-limit 540

Recipe (oidn-compat.md §6.3-6.5): random 256 crops with the shrink+pad rule, RGB / normal
permutations, flips and transpose, blackout p=0.01; loss 0.16 L1 + 0.84 (1 - MS-SSIM) in PU space;
Adam (PyTorch defaults), OneCycleLR (pct_start 0.15, cosine, div 25, final div 1e4, beta1 cycling
0.95 -> 0.85) with max_lr 3.125e-6 * batch. The whole cache sits on the GPU as fp16 and batches are
cut and augmented there. Every random choice derives from (--seed, step), so a resumed run draws
the same crops as an uninterrupted one.
"""
import argparse
import csv
import glob
import json
import math
import os
import sys
import time

_START = time.time()
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import torch  # noqa: E402

from himalaya_train import color  # noqa: E402
from himalaya_train.data import CachedSplit, _rand_gen  # noqa: E402
from himalaya_train.loss import l1_msssim  # noqa: E402
from himalaya_train.model import UNet  # noqa: E402
from himalaya_train import weights  # noqa: E402


def log(*a):
    print(*a, flush=True)


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", help="preprocessed dataset root (holds train/ and valid/ from preprocess.py)")
    ap.add_argument("--train", help="preprocessed training split (default DATA/train)")
    ap.add_argument("--valid", help="preprocessed validation split (default DATA/valid; 'none' to skip)")
    ap.add_argument("--name", help="run name (default rt_<features>[_small])")
    ap.add_argument("--results-dir", default="results", help="runs live in RESULTS_DIR/<name> (default results)")
    ap.add_argument("--features", default="hdr,alb,nrm", help="hdr | hdr,alb | hdr,alb,nrm")
    ap.add_argument("--clean-aux", action="store_true", help="aux inputs from the reference (clean aux)")
    ap.add_argument("--runtime-exposure", action="store_true",
                    help="encode each sample at its noisy input's autoexposure, as the runtime does (OIDN: the "
                         "reference's); off by default, unmeasured")
    ap.add_argument("--exposure-jitter", type=float, default=0.0, metavar="EV",
                    help="scale training colour by 2^U(-EV, EV) per crop (default 0, unmeasured)")
    ap.add_argument("--model", default="unet", choices=["unet", "unet_small"])
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--crop", type=int, default=256)
    ap.add_argument("--valid-tile", type=int, help="validation tile size (default --crop)")
    ap.add_argument("--valid-batch", type=int, help="validation batch (default 2 * --batch)")
    ap.add_argument("--epochs", type=int, help="length in epochs (one crop per noisy sample each)")
    ap.add_argument("--steps", type=int, help="length in optimizer steps (instead of --epochs)")
    ap.add_argument("--lr", type=float, help="max learning rate (default 3.125e-6 * batch)")
    ap.add_argument("--pct-start", type=float, default=0.15)
    ap.add_argument("--div-factor", type=float, default=25.0)
    ap.add_argument("--final-div-factor", type=float, default=1e4)
    ap.add_argument("--lr-step", default="step", choices=["step", "epoch"],
                    help="OneCycle stepped every optimizer step (default) or once per epoch (OIDN)")
    ap.add_argument("--precision", default="auto", choices=["auto", "bf16", "fp16", "fp32"],
                    help="autocast dtype (auto: bf16 on CUDA, fp32 on CPU)")
    ap.add_argument("--compile", nargs="?", const="default", metavar="MODE",
                    help="torch.compile the training forward (off by default: minutes of compile time; "
                         "MODE default, reduce-overhead or max-autotune)")
    ap.add_argument("--no-channels-last", action="store_true")
    ap.add_argument("--time-limit", type=float, help="seconds of wall time for this process; checkpoints and "
                                                     "exits cleanly before it runs out")
    ap.add_argument("--stop-after", type=int, help="end this piece after this many steps (checkpoint, exit)")
    ap.add_argument("--checkpoint-every", type=float, default=300.0, help="seconds between checkpoints")
    ap.add_argument("--keep", type=int, default=3, help="checkpoints kept (older ones deleted)")
    ap.add_argument("--resume", help="checkpoint file, its directory's 'latest', or a run directory")
    ap.add_argument("--init", metavar="WEIGHTS",
                    help="start a new run from these weights (.tza, or a checkpoint / run directory) of the same "
                         "network with as many or more inputs: fewer inputs keep the slices of theirs (warm start)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--device", default="auto")
    ap.add_argument("--data-device", default="auto", help="where the cache lives: auto, cuda or cpu")
    ap.add_argument("--threads", type=int, help="CPU threads of torch")
    ap.add_argument("--valid-at-start", action="store_true", help="validate before the first step too (a baseline)")
    ap.add_argument("--log-every", type=int, default=100, help="steps between progress lines")
    ap.add_argument("--train-spp", help="comma-separated input tags to train on (default all)")
    ap.add_argument("--valid-spp", help="comma-separated input tags to validate on (default all)")
    return ap.parse_args(argv)


# Settings a resumed run takes from its checkpoint (they define the model, data and schedule).
FIXED = ["features", "clean_aux", "model", "batch", "crop", "valid_tile", "total_steps", "steps_per_epoch",
         "lr", "pct_start", "div_factor", "final_div_factor", "lr_step", "seed", "train_spp", "precision"]


def resolve_resume(path):
    if os.path.isdir(path):
        cand = os.path.join(path, "checkpoints", "latest")
        path = cand if os.path.exists(cand) else os.path.join(path, "latest")
    if os.path.basename(path) == "latest":
        with open(path) as f:
            path = os.path.join(os.path.dirname(path), f.read().strip())
    return path


def load_checkpoint(path):
    """Our own checkpoints (trusted): torch >= 2.6 defaults torch.load to weights_only."""
    try:
        return torch.load(path, map_location="cpu", weights_only=False)
    except TypeError:  # torch < 1.13 has no weights_only
        return torch.load(path, map_location="cpu")


def scheduler_state(sched):
    # Without the bound annealing function some torch versions keep in it: the scheduler built
    # from the config supplies it, and a checkpoint then loads under any torch version.
    return {k: v for k, v in sched.state_dict().items() if k != "anneal_func"}


def autocast(device, dtype):
    if dtype is None:
        return torch.autocast(device_type=device.type, enabled=False) if hasattr(torch, "autocast") \
            else torch.cuda.amp.autocast(enabled=False)
    return torch.autocast(device_type=device.type, dtype=dtype)


class Csv:
    def __init__(self, path, fields):
        self.path, self.fields = path, fields
        if not os.path.exists(path):
            with open(path, "w", newline="") as f:
                csv.writer(f).writerow(fields)

    def add(self, row):
        with open(self.path, "a", newline="") as f:
            csv.writer(f).writerow([row.get(k, "") for k in self.fields])


def validate(model, split, cfg, device, amp_dtype, channels_last):
    """(loss, mean PSNR, mean SSIM, {tag: (psnr, ssim)}) over centred tiles of every sample,
    metrics after exposure + ACES + sRGB, PSNR per sample over all its tiles."""
    tiles = split.valid_tiles(cfg["valid_tile"])
    tiles.sort(key=lambda t: t[3])
    vb = cfg["valid_batch"]
    n = len(split.samples)
    sse = torch.zeros(n, dtype=torch.float64)
    count = torch.zeros(n, dtype=torch.float64)
    ssim_sum = torch.zeros(n, dtype=torch.float64)
    ntiles = torch.zeros(n, dtype=torch.float64)
    loss_sum, loss_n = 0.0, 0
    model.eval()
    with torch.no_grad():
        i = 0
        while i < len(tiles):
            j = i
            while j < len(tiles) and j - i < vb and tiles[j][3] == tiles[i][3]:
                j += 1
            chunk = tiles[i:j]
            i = j
            x, y = split.valid_batch(chunk, device)
            if channels_last:
                x = x.contiguous(memory_format=torch.channels_last)
            with autocast(device, amp_dtype):
                out = model(x.float() if amp_dtype is None else x)
            out = out.float()
            yf = y.float()
            if min(out.shape[-2:]) >= 11:
                loss_sum += float(l1_msssim(out, yf)) * len(chunk)
                loss_n += len(chunk)
            sids = torch.tensor([t[0] for t in chunk])
            ratio = torch.tensor([split.exposure_ratio(int(s)) for s in sids], dtype=torch.float32,
                                 device=device)[:, None, None, None]
            a = color.display_transform(color.decode_hdr(out, 1.0), ratio)
            b = color.display_transform(color.decode_hdr(yf, 1.0), ratio)
            d = ((a - b) ** 2).flatten(1).sum(1).double().cpu()
            s = color.ssim(a, b).double().cpu()
            sse.index_add_(0, sids, d)
            count.index_add_(0, sids, torch.full_like(d, float(a[0].numel())))
            ssim_sum.index_add_(0, sids, s)
            ntiles.index_add_(0, sids, torch.ones_like(d))
    model.train()
    has = count > 0
    psnr = 10.0 * torch.log10(count[has] / sse[has].clamp(min=1e-20))
    ssim = ssim_sum[has] / ntiles[has]
    per_tag = {}
    tags = [split.samples[k][0].rsplit("_", 1)[1] for k in range(n)]
    idx = torch.nonzero(has).flatten().tolist()
    for k, sid in enumerate(idx):
        per_tag.setdefault(tags[sid], []).append((float(psnr[k]), float(ssim[k])))
    per_tag = {t: (sum(p for p, _ in v) / len(v), sum(s for _, s in v) / len(v)) for t, v in sorted(per_tag.items())}
    loss = loss_sum / loss_n if loss_n else float("nan")
    return loss, float(psnr.mean()), float(ssim.mean()), per_tag


def main(argv=None):
    start = _START if argv is None else time.time()
    a = parse_args(argv)
    if a.threads:
        torch.set_num_threads(a.threads)
    device = torch.device(("cuda" if torch.cuda.is_available() else "cpu") if a.device == "auto" else a.device)
    if device.type == "cuda":
        torch.backends.cudnn.benchmark = True
        torch.backends.cuda.matmul.allow_tf32 = True
        torch.backends.cudnn.allow_tf32 = True

    ckpt = None
    if a.resume:
        path = resolve_resume(a.resume)
        ckpt = load_checkpoint(path)
        cfg = dict(ckpt["config"])
        run_dir = os.path.dirname(os.path.dirname(os.path.abspath(path)))
        log("resuming %s from %s (step %d of %d)" % (cfg["name"], path, ckpt["step"], cfg["total_steps"]))
        defaults = vars(parse_args([]))
        keys = {"features": "features", "model": "model", "batch": "batch", "crop": "crop", "lr": "lr",
                "precision": "precision", "seed": "seed", "clean_aux": "clean_aux", "lr_step": "lr_step",
                "runtime_exposure": "runtime_exposure", "exposure_jitter": "exposure_jitter",
                "steps": "total_steps", "epochs": None, "name": "name"}
        for arg, key in keys.items():
            v = getattr(a, arg)
            if v != defaults[arg]:
                log("note: --%s is ignored on resume (the run's setting: %s)" % (
                    arg.replace("_", "-"), cfg.get(key, "from the checkpoint") if key else "total_steps %d" % cfg["total_steps"]))
        for k in ("train", "valid", "data"):  # data may have moved
            if getattr(a, k):
                cfg[k] = getattr(a, k)
        for k, v in (("valid_batch", a.valid_batch), ("log_every", a.log_every)):
            if v:
                cfg[k] = v
    else:
        features = [f.strip() for f in a.features.split(",") if f.strip()]
        if features not in (["hdr"], ["hdr", "alb"], ["hdr", "alb", "nrm"]):
            sys.exit("--features must be hdr, hdr,alb or hdr,alb,nrm")
        name = a.name or "rt_" + "_".join(features) + ("_small" if a.model == "unet_small" else "")
        precision = a.precision if a.precision != "auto" else ("bf16" if device.type == "cuda" else "fp32")
        cfg = {"name": name, "features": features, "clean_aux": a.clean_aux, "model": a.model, "batch": a.batch,
               "crop": a.crop, "valid_tile": a.valid_tile or a.crop, "valid_batch": a.valid_batch or 2 * a.batch,
               "lr": a.lr or 3.125e-6 * a.batch, "pct_start": a.pct_start, "div_factor": a.div_factor,
               "final_div_factor": a.final_div_factor, "lr_step": a.lr_step, "seed": a.seed,
               "train_spp": a.train_spp, "valid_spp": a.valid_spp, "precision": precision,
               "data": a.data, "train": a.train, "valid": a.valid, "log_every": a.log_every,
               "runtime_exposure": a.runtime_exposure, "exposure_jitter": a.exposure_jitter}
        run_dir = os.path.join(a.results_dir, name)
    train_dir = cfg.get("train") or (os.path.join(cfg["data"], "train") if cfg.get("data") else None)
    valid_dir = cfg.get("valid") or (os.path.join(cfg["data"], "valid") if cfg.get("data") else None)
    if valid_dir == "none":
        valid_dir = None
    if not train_dir:
        sys.exit("give --data (or --train)")
    if valid_dir and not os.path.exists(os.path.join(valid_dir, "index.json")):
        log("no validation cache at %s: validation skipped" % valid_dir)
        valid_dir = None

    data_device = device
    if a.data_device != "auto":
        data_device = torch.device(a.data_device)
    elif device.type == "cuda":
        size = sum(os.path.getsize(os.path.join(d, "images.tza")) for d in (train_dir, valid_dir) if d)
        free = torch.cuda.mem_get_info()[0] if hasattr(torch.cuda, "mem_get_info") else 0
        if size > 0.75 * free:
            data_device = torch.device("cpu")
            log("cache %.1f GB does not fit the GPU's %.1f GB free: kept in pinned host memory" % (size / 1e9, free / 1e9))

    tspp = set(cfg["train_spp"].split(",")) if cfg.get("train_spp") else None
    vspp = set(cfg["valid_spp"].split(",")) if cfg.get("valid_spp") else None
    rt, jit = cfg.get("runtime_exposure", False), cfg.get("exposure_jitter", 0.0)
    train = CachedSplit(train_dir, data_device, cfg["features"], cfg["clean_aux"], tspp, log=log,
                        runtime_exposure=rt, exposure_jitter=jit)
    valid = CachedSplit(valid_dir, data_device, cfg["features"], cfg["clean_aux"], vspp, log=log,
                        runtime_exposure=rt) if valid_dir else None
    if valid is not None and not valid.samples:
        valid = None
    batch = cfg["batch"]
    n = len(train.samples)
    if n < batch:
        sys.exit("%d training samples but --batch %d: lower --batch or add scenes" % (n, batch))
    spe = n // batch  # drop_last
    if ckpt is None:
        if a.steps:
            total = a.steps
        elif a.epochs:
            total = a.epochs * spe
        else:
            sys.exit("give --epochs or --steps")
        cfg["total_steps"], cfg["steps_per_epoch"] = total, spe
    elif cfg["steps_per_epoch"] != spe:
        sys.exit("the training cache has changed: %d steps per epoch, the checkpoint had %d" % (spe, cfg["steps_per_epoch"]))
    if ckpt is not None and cfg.get("train_fingerprint") not in (None, train.fingerprint):
        log("warning: the training cache differs from the one this run started on (groups, tags or "
            "exposures; fingerprint %s, was %s): the batches will not be those of an uninterrupted run" % (
                train.fingerprint, cfg["train_fingerprint"]))
    cfg.setdefault("train_fingerprint", train.fingerprint)
    total = cfg["total_steps"]

    torch.manual_seed(cfg["seed"])
    model = UNet(train.in_channels, 3, cfg["model"]).to(device)
    channels_last = device.type == "cuda" and not a.no_channels_last
    if channels_last:
        model = model.to(memory_format=torch.channels_last)
    opt = torch.optim.Adam(model.parameters(), lr=cfg["lr"] / cfg["div_factor"])
    sched_total = total if cfg["lr_step"] == "step" else max(1, math.ceil(total / spe))
    sched = torch.optim.lr_scheduler.OneCycleLR(
        opt, max_lr=cfg["lr"], total_steps=sched_total, pct_start=cfg["pct_start"], anneal_strategy="cos",
        div_factor=cfg["div_factor"], final_div_factor=cfg["final_div_factor"])
    amp_dtype = {"bf16": torch.bfloat16, "fp16": torch.float16, "fp32": None}[cfg["precision"]]
    if device.type == "cpu" and amp_dtype is torch.float16:
        sys.exit("fp16 autocast is CUDA only")
    if hasattr(torch, "amp") and hasattr(torch.amp, "GradScaler"):  # torch >= 2.3
        scaler = torch.amp.GradScaler(device.type, enabled=amp_dtype is torch.float16)
    else:
        scaler = torch.cuda.amp.GradScaler(enabled=amp_dtype is torch.float16)
    step, trained_s = 0, 0.0
    if ckpt is not None:
        model.load_state_dict(ckpt["model_state"])
        opt.load_state_dict(ckpt["optimizer_state"])
        sched.load_state_dict(ckpt["scheduler_state"])
        if "scaler_state" in ckpt and scaler.is_enabled():
            scaler.load_state_dict(ckpt["scaler_state"])
        step, trained_s = ckpt["step"], ckpt.get("train_seconds", 0.0)
    elif a.init:
        if not os.path.exists(a.init):
            sys.exit("--init %s: no such file or directory" % a.init)
        try:
            if a.init.endswith(".tza"):
                source = weights.tza_state(a.init)
            else:
                source = load_checkpoint(resolve_resume(a.init))["model_state"]
            model.load_state_dict(weights.warm_start_state(source, model.state_dict()))
        except (OSError, ValueError, KeyError, RuntimeError) as e:
            sys.exit("--init %s: %s" % (a.init, e))
        cfg["init"] = os.path.abspath(a.init)
        log("initialized from %s" % a.init)
    fwd = model
    if a.compile:
        if hasattr(torch, "compile"):
            fwd = torch.compile(model, mode=a.compile)
        else:
            log("torch.compile is not available in torch %s: running eagerly" % torch.__version__)

    ckpt_dir = os.path.join(run_dir, "checkpoints")
    os.makedirs(ckpt_dir, exist_ok=True)
    with open(os.path.join(run_dir, "config.json"), "w") as f:
        json.dump(cfg, f, indent=1)
    train_csv = Csv(os.path.join(run_dir, "train.csv"),
                    ["step", "epoch", "loss", "lr", "steps_per_s", "train_seconds"])
    valid_csv = Csv(os.path.join(run_dir, "valid.csv"),
                    ["step", "epoch", "train_seconds", "loss", "psnr", "ssim"])
    valid_tag_csv = Csv(os.path.join(run_dir, "valid_spp.csv"), ["step", "tag", "psnr", "ssim"])

    log("%s: %s, %d inputs, %d params, batch %d, crop %d, %d steps/epoch, steps %d..%d, max_lr %.3g, "
        "precision %s, device %s%s" % (
            cfg["name"], cfg["model"], train.in_channels, sum(p.numel() for p in model.parameters()), batch,
            cfg["crop"], spe, step, total, cfg["lr"], cfg["precision"], device, ", compiled" if fwd is not model else ""))

    def sync():
        if device.type == "cuda":
            torch.cuda.synchronize()

    def save(step):
        t0 = time.time()
        state = {"epoch": step // spe, "step": step, "model_state": model.state_dict(),
                 "optimizer_state": opt.state_dict(), "scheduler_state": scheduler_state(sched),
                 "config": cfg, "train_seconds": trained_s + (time.time() - run_t0), "torch": torch.__version__}
        if scaler.is_enabled():
            state["scaler_state"] = scaler.state_dict()
        name = "checkpoint_%08d.pth" % step
        tmp = os.path.join(ckpt_dir, name + ".tmp")
        torch.save(state, tmp)
        os.replace(tmp, os.path.join(ckpt_dir, name))
        with open(os.path.join(ckpt_dir, "latest.tmp"), "w") as f:
            f.write(name + "\n")
        os.replace(os.path.join(ckpt_dir, "latest.tmp"), os.path.join(ckpt_dir, "latest"))
        old = sorted(glob.glob(os.path.join(ckpt_dir, "checkpoint_*.pth")))
        for p in old[:-a.keep] if a.keep > 0 else []:
            os.remove(p)
        return time.time() - t0

    val_s = None
    val_tiles = len(valid.valid_tiles(cfg["valid_tile"])) if valid is not None else 0

    def run_validation(step):
        nonlocal val_s
        if valid is None:
            return
        t0 = time.time()
        vl, vp, vs, per_tag = validate(model, valid, cfg, device, amp_dtype, channels_last)
        val_s = time.time() - t0
        train_s = trained_s + (time.time() - run_t0)
        valid_csv.add({"step": step, "epoch": "%.3f" % (step / spe), "train_seconds": "%.1f" % train_s,
                       "loss": "%.6f" % vl, "psnr": "%.4f" % vp, "ssim": "%.5f" % vs})
        for tag, (p, s) in per_tag.items():
            valid_tag_csv.add({"step": step, "tag": tag, "psnr": "%.4f" % p, "ssim": "%.5f" % s})
        log("valid step %d: loss %.5f PSNR %.3f dB SSIM %.4f (%s) [%d tiles, %.1f s]" % (
            step, vl, vp, vs, ", ".join("%s %.2f" % (t, p) for t, (p, _) in per_tag.items()), val_tiles, val_s))

    run_t0 = time.time()
    deadline = start + a.time_limit if a.time_limit else None
    last_ckpt = time.time()
    ckpt_s = 1.0
    step_s = None
    loss_acc, loss_n, t_log, steps_log = torch.zeros((), device=device), 0, time.time(), 0
    perm_epoch, perm = -1, None
    stopped_early = False
    if step == 0 and a.valid_at_start:
        run_validation(0)
    model.train()
    stop_at = min(total, step + a.stop_after) if a.stop_after else total
    while step < stop_at:
        if deadline is not None:
            # Everything the exit needs: a step, validation, a checkpoint, margin.
            est_val = val_s if val_s is not None else (
                (val_tiles / max(1, cfg["valid_batch"])) * (step_s or 0.0) + 1.0 if valid is not None else 0.0)
            reserve = 2.0 * (step_s or 0.0) + est_val + 2.0 * ckpt_s + 2.0
            if time.time() + reserve > deadline:
                stopped_early = True
                break
        epoch = step // spe
        if epoch != perm_epoch:
            perm = torch.randperm(n, generator=_rand_gen(cfg["seed"], 7, epoch))
            perm_epoch = epoch
        pos = step % spe
        ids = perm[pos * batch:(pos + 1) * batch]
        t_step = time.time()
        x, y = train.train_batch(ids, cfg["crop"], cfg["seed"], step, device)
        if channels_last:
            x = x.contiguous(memory_format=torch.channels_last)
        with autocast(device, amp_dtype):
            out = fwd(x if amp_dtype is not None else x.float())
        loss = l1_msssim(out, y)
        opt.zero_grad(set_to_none=True)
        scaler.scale(loss).backward()
        scaler.step(opt)
        scaler.update()
        step += 1
        if cfg["lr_step"] == "step" or step % spe == 0:
            if sched.last_epoch + 1 < sched.total_steps:
                sched.step()
        loss_acc += loss.detach()
        loss_n += 1
        steps_log += 1
        if step <= 2 or step % cfg["log_every"] == 0 or step == total:
            sync()
            now = time.time()
            if step <= 2:
                step_s = now - t_step  # first steps: include the CUDA / cudnn warm-up in the estimate
            rate = steps_log / max(now - t_log, 1e-9)
            if step > 2:
                step_s = 1.0 / rate
            lv = float(loss_acc) / loss_n
            train_csv.add({"step": step, "epoch": "%.3f" % (step / spe), "loss": "%.6f" % lv,
                           "lr": "%.4g" % opt.param_groups[0]["lr"], "steps_per_s": "%.3f" % rate,
                           "train_seconds": "%.1f" % (trained_s + now - run_t0)})
            log("step %d/%d epoch %.2f loss %.5f lr %.3g %.2f steps/s (%.1f img/s) elapsed %.0f s, %.0f s to go" % (
                step, total, step / spe, lv, opt.param_groups[0]["lr"], rate, rate * batch, now - start,
                (total - step) / max(rate, 1e-9)))
            loss_acc, loss_n, t_log, steps_log = torch.zeros((), device=device), 0, now, 0
        if time.time() - last_ckpt >= a.checkpoint_every and step < total:
            run_validation(step)
            ckpt_s = save(step)
            last_ckpt = time.time()
    if step > 0 and not os.path.exists(os.path.join(ckpt_dir, "checkpoint_%08d.pth" % step)):
        run_validation(step)
        ckpt_s = save(step)
    if step < total and not stopped_early:
        log("--stop-after: stopped at step %d of %d; resume with --resume %s" % (
            step, total, os.path.join(ckpt_dir, "latest")))
    elif stopped_early:
        log("time limit: stopped at step %d of %d; resume with --resume %s" % (
            step, total, os.path.join(ckpt_dir, "latest")))
    else:
        log("done: %d steps" % step)
    log("wall %.1f s" % (time.time() - start))
    return 0


if __name__ == "__main__":
    sys.exit(main())
