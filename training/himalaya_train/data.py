"""Dataset discovery (oidn-compat.md §6.1), preprocessing into one fp16 cache per split (§6.2),
and GPU-side sampling / augmentation (§6.3) and validation tiles.

Layout read (what `himalaya dataset` writes): DIR/<split>/.../<base>_<tag>.<feature>.exr with tag a
zero-padded spp (`0004`) or `ref`, feature hdr / alb / nrm; groups are (directory, base); tags sort
as strings and the last is the reference; an optional <base>.json may hold {"exposure": e}.

Cache (written by preprocess_split): OUT/<split>/images.tza with one `hwc` fp16 tensor per image
named "<group key>_<tag>", channels hdr(3) alb(3) nrm(3) already encoded (PU of hdr * exposure
clamped to 1; albedo clamped to [0,1]; normal clamped to [-1,1] then * 0.5 + 0.5), and
OUT/<split>/index.json describing groups and samples.
"""
import hashlib
import json
import os
import re
import time

import numpy as np
import torch

from . import color, exr, tza

NAME_RE = re.compile(r"^(?P<base>.+)_(?P<tag>[0-9]+(?:spp)?|ref|reference|gt|target)"
                     r"\.(?P<feature>hdr|ldr|sh1[xyz]|alb|nrm|z)\.exr$")
FEATURES = ("hdr", "alb", "nrm")  # cache channel order
FEATURE_SLICE = {"hdr": slice(0, 3), "alb": slice(3, 6), "nrm": slice(6, 9)}
CACHE_VERSION = 1


class DatasetError(ValueError):
    pass


class Group:
    """One image at several sample counts: tags sorted as strings, the last is the reference."""

    def __init__(self, key, directory, base):
        self.key = key  # "<dir relative to the split>/<base>" with '/' separators
        self.directory = directory
        self.base = base
        self.files = {}  # (tag, feature) -> path
        self.meta = {}

    @property
    def tags(self):
        return sorted({t for t, _ in self.files})

    @property
    def reference(self):
        return self.tags[-1]

    @property
    def inputs(self):
        return self.tags[:-1]

    def __repr__(self):
        return "Group(%s, inputs=%s, reference=%s)" % (self.key, self.inputs, self.reference)


def discover(split_dir):
    """Groups under split_dir (recursively), sorted by key. Files not matching the §6.1 pattern
    are ignored; <base>.json, if present and valid JSON, becomes Group.meta."""
    if not os.path.isdir(split_dir):
        raise DatasetError("%s is not a directory" % split_dir)
    groups = {}
    for root, dirs, files in os.walk(split_dir):
        dirs.sort()
        rel = os.path.relpath(root, split_dir).replace(os.sep, "/")
        for name in sorted(files):
            m = NAME_RE.match(name)
            if not m:
                continue
            base = m.group("base")
            key = base if rel == "." else rel + "/" + base
            g = groups.get(key)
            if g is None:
                g = groups[key] = Group(key, root, base)
                meta_path = os.path.join(root, base + ".json")
                if os.path.isfile(meta_path):
                    try:
                        with open(meta_path) as f:
                            g.meta = json.load(f)
                    except (OSError, ValueError):
                        g.meta = {}
            g.files[(m.group("tag"), m.group("feature"))] = os.path.join(root, name)
    return [groups[k] for k in sorted(groups)]


def check_groups(groups, features=FEATURES, ref_features=FEATURES, check_sizes=True):
    """Problems (strings) with the groups: too few images, missing features, sizes that differ."""
    problems = []
    if not groups:
        problems.append("no images named <base>_<tag>.<feature>.exr found")
    for g in groups:
        if len(g.tags) < 2:
            problems.append("%s: only %s, no noisy input and reference pair" % (g.key, g.tags))
            continue
        for tag in g.tags:
            need = ref_features if tag == g.reference else features
            for feat in need:
                if (tag, feat) not in g.files:
                    problems.append("%s: missing %s_%s.%s.exr" % (g.key, g.base, tag, feat))
        if check_sizes:
            sizes = {}
            for (tag, feat), path in sorted(g.files.items()):
                try:
                    sizes[path] = exr.read_size(path)
                except (OSError, exr.ExrError) as e:
                    problems.append("%s: %s" % (g.key, e))
            if len(set(sizes.values())) > 1:
                problems.append("%s: images differ in size: %s" % (
                    g.key, ", ".join("%s %dx%d" % (os.path.basename(p), s[1], s[0]) for p, s in sizes.items())))
    return problems


# --------------------------------------------------------------------------------------------------
# Preprocessing

def metric_exposure(group, auto):
    e = group.meta.get("exposure") if isinstance(group.meta, dict) else None
    try:
        e = float(e)
        if np.isfinite(e) and e > 0:
            return e
    except (TypeError, ValueError):
        pass
    return auto


def encode_image(files, tag, exposure):
    """(H x W x 9 float16: encoded hdr, alb, nrm of one tag (zeros for features not present),
    autoexposure of the tag's own colour)."""
    parts = []
    shape = None
    own = 1.0
    for feat in FEATURES:
        path = files.get((tag, feat))
        if path is None:
            parts.append(None)
            continue
        x = torch.from_numpy(exr.read_rgb(path))
        shape = x.shape
        if feat == "hdr":
            own = color.autoexposure(x.numpy())
            x = color.encode_hdr(x, exposure, clamp_one=True)
        elif feat == "alb":
            x = color.encode_albedo(x)
        else:
            x = color.encode_normal(x)
        parts.append(torch.nan_to_num(x, nan=0.0).numpy())
    parts = [p if p is not None else np.zeros(shape, np.float32) for p in parts]
    return np.concatenate(parts, axis=2).astype(np.float16), own


def _preprocess_group(args):
    key, files, tags, reference, meta = args
    torch.set_num_threads(1)
    ref_hdr = exr.read_rgb(files[(reference, "hdr")])
    exposure = color.autoexposure(ref_hdr)
    encoded = {tag: encode_image(files, tag, exposure) for tag in tags}
    images = {tag: v[0] for tag, v in encoded.items()}
    own = {tag: v[1] for tag, v in encoded.items()}
    h, w = ref_hdr.shape[:2]
    return key, (exposure, own), (h, w), images


def preprocess_split(split_dir, out_dir, jobs=1, features=FEATURES, ref_features=("hdr",), log=print):
    """Encodes every group of split_dir into out_dir/images.tza + out_dir/index.json."""
    groups = discover(split_dir)
    problems = check_groups(groups, features, ref_features, check_sizes=False)
    if problems:
        raise DatasetError("%s:\n  %s" % (split_dir, "\n  ".join(problems)))
    os.makedirs(out_dir, exist_ok=True)
    if os.path.exists(os.path.join(out_dir, "index.json")):  # no stale index beside a new images.tza
        os.remove(os.path.join(out_dir, "index.json"))
    work = [(g.key, dict(g.files), g.tags, g.reference, g.meta) for g in groups]
    by_key = {g.key: g for g in groups}
    index = {"version": CACHE_VERSION, "source": os.path.abspath(split_dir), "features": list(FEATURES),
             "groups": [], "encoding": "hdr: min(PU(max(hdr * exposure, 0)) * %.8f, 1); alb: clamp [0,1]; "
                                       "nrm: clamp [-1,1] * 0.5 + 0.5" % color.PU_NORM}
    t0 = time.time()

    def tensors():
        if jobs > 1:
            import multiprocessing as mp
            pool = mp.get_context("fork").Pool(jobs)
            results = pool.imap(_preprocess_group, work)
        else:
            pool, results = None, map(_preprocess_group, work)
        try:
            for i, (key, (exposure, own), (h, w), images) in enumerate(results):
                g = by_key[key]
                index["groups"].append({
                    "key": key, "inputs": g.inputs, "reference": g.reference, "height": h, "width": w,
                    "exposure": exposure, "metric_exposure": metric_exposure(g, exposure),
                    "input_exposure": {t: own[t] for t in g.inputs},
                    "aux_in_reference": [f for f in ("alb", "nrm") if (g.reference, f) in g.files]})
                for tag in g.tags:
                    yield key + "_" + tag, images[tag], "hwc"
                if (i + 1) % 10 == 0 or i + 1 == len(work):
                    log("preprocess %s: %d/%d groups, %.1f s" % (split_dir, i + 1, len(work), time.time() - t0))
        finally:
            if pool is not None:
                pool.close()
                pool.join()

    tmp = os.path.join(out_dir, "images.tza.tmp")
    tza.write_tza(tmp, tensors(), dtype="h")
    os.replace(tmp, os.path.join(out_dir, "images.tza"))
    size = os.path.getsize(os.path.join(out_dir, "images.tza"))
    src = sum(os.path.getsize(p) for g in groups for p in g.files.values())
    index["bytes"] = {"exr": src, "cache": size}
    log("%s: %.2f GB of EXR -> %.2f GB cache in %.0f s" % (split_dir, src / 1e9, size / 1e9, time.time() - t0))
    with open(os.path.join(out_dir, "index.json.tmp"), "w") as f:
        json.dump(index, f, indent=1)
    os.replace(os.path.join(out_dir, "index.json.tmp"), os.path.join(out_dir, "index.json"))
    return index


# --------------------------------------------------------------------------------------------------
# The cache in memory (GPU or CPU), sampling and augmentation

def _rand_gen(seed, *salt):
    g = torch.Generator()
    v = int(seed)
    for s in salt:
        v = (v * 1000003 + int(s) + 1) % (2 ** 63 - 1)
    g.manual_seed(v)
    return g


class CachedSplit:
    """A preprocessed split loaded onto `device` as fp16 C x H x W tensors.

    features: input features in order (subset of hdr, alb, nrm; hdr first). clean_aux takes the
    input's aux features from the reference. spp: optional set of input tags (e.g. {"0004"}) to
    keep."""

    def __init__(self, cache_dir, device, features=FEATURES, clean_aux=False, spp=None, log=print, stack=True,
                 runtime_exposure=False, exposure_jitter=0.0):
        with open(os.path.join(cache_dir, "index.json")) as f:
            self.index = json.load(f)
        if self.index.get("version") != CACHE_VERSION:
            raise DatasetError("%s: cache version %s, expected %d (re-run preprocess.py)" %
                               (cache_dir, self.index.get("version"), CACHE_VERSION))
        if list(features)[0] != "hdr":
            raise DatasetError("the first feature must be hdr")
        self.features = list(features)
        self.clean_aux = clean_aux
        self.device = torch.device(device)
        t0 = time.time()
        self.groups = self.index["groups"]
        self.samples = []  # (input image name, reference image name, group index)
        for gi, g in enumerate(self.groups):
            ref = g["key"] + "_" + g["reference"]
            for tag in g["inputs"]:
                if spp is None or tag in spp:
                    self.samples.append((g["key"] + "_" + tag, ref, gi))
        arrays = tza.read_tza(os.path.join(cache_dir, "images.tza"))
        needed = {n for s in self.samples for n in s[:2]}
        missing = sorted(needed - set(arrays))
        if missing:
            raise DatasetError("%s: images.tza lacks %d images of index.json (%s...): re-run preprocess.py" % (
                cache_dir, len(missing), missing[0]))
        arrays = {name: v for name, v in arrays.items() if name in needed}  # only what the samples use
        for name, (arr, layout) in arrays.items():
            if layout != "hwc" or arr.ndim != 3 or arr.shape[2] != 9:
                raise DatasetError("%s: tensor %s is %s %s, expected hwc with 9 channels" % (
                    cache_dir, name, layout, arr.shape))
        pin = self.device.type == "cpu" and torch.cuda.is_available()
        # fp16 on a GPU or in pinned memory for one; float32 on a CPU-only machine, whose half
        # kernels are slow (the tests).
        self.dtype = torch.float16 if self.device.type == "cuda" or pin else torch.float32
        # Images of one size go into one N x 9 x H x W tensor, so a batch is one gather
        # (self.images then holds views of it); otherwise one tensor per image.
        self.stack, self.stack_index = None, {}
        if stack and arrays and len({arr.shape for arr, _ in arrays.values()}) == 1:
            h, w, _ = next(iter(arrays.values()))[0].shape
            self.stack = torch.empty((len(arrays), 9, h, w), dtype=self.dtype, device=self.device)
            if pin:
                self.stack = self.stack.pin_memory()
        self.images = {}
        nbytes = 0
        for i, (name, (arr, _)) in enumerate(arrays.items()):
            t = torch.from_numpy(np.array(arr))  # reads the file
            if self.device.type == "cuda":
                t = t.to(self.device).permute(2, 0, 1)  # transpose on the GPU
            else:
                t = t.permute(2, 0, 1)
            if self.stack is not None:
                self.stack[i] = t
                self.images[name] = self.stack[i]
                self.stack_index[name] = i
            else:
                t = t.contiguous().to(self.dtype)
                self.images[name] = t.pin_memory() if pin else t
            nbytes += t.numel() * 2
        self.in_channels = 3 * len(self.features)
        # Optional (default off, OIDN trains at the reference's exposure): per-sample colour scale
        # = (autoexposure of the noisy input / that of the reference) with runtime_exposure, times
        # 2^U(-jitter, jitter) in training batches.
        self.exposure_jitter = float(exposure_jitter)
        self.sample_scale = torch.ones(len(self.samples), dtype=torch.float64)
        if runtime_exposure:
            for sid, (in_name, _, gi) in enumerate(self.samples):
                g = self.groups[gi]
                if "input_exposure" not in g:
                    raise DatasetError("%s: no per-input exposures in the cache (re-run preprocess.py)" % cache_dir)
                self.sample_scale[sid] = g["input_exposure"][in_name[len(g["key"]) + 1:]] / g["exposure"]
        self.rescale = runtime_exposure or self.exposure_jitter > 0
        # What identifies the data a run trained on (checked on resume): groups, tags, exposures.
        ident = [(g["key"], g["inputs"], g["reference"], g["height"], g["width"], round(g["exposure"], 6))
                 for g in self.groups]
        self.fingerprint = hashlib.sha1(json.dumps(ident).encode()).hexdigest()[:16]
        log("loaded %s: %d groups, %d samples, %.2f GB (fp16) on %s in %.1f s" % (
            cache_dir, len(self.groups), len(self.samples), nbytes / 1e9, self.device, time.time() - t0))

    def _input_channels(self, inp, ref):
        parts = [inp[0:3]]
        for feat in self.features[1:]:
            src = ref if self.clean_aux else inp
            parts.append(src[FEATURE_SLICE[feat]])
        return parts

    def _draw(self, b, seed, step):
        """Every random choice of one batch, from (seed, step) alone."""
        g = _rand_gen(seed, step)
        r = {}
        r["shrink"] = torch.rand(b, generator=g) < 0.1
        r["shrink_by"] = torch.randint(0, 16, (b, 2), generator=g)
        r["origin"] = torch.rand(b, 2, generator=g, dtype=torch.float64)
        r["flips"] = torch.rand(b, 3, generator=g) < 0.5  # vertical, horizontal, transpose
        r["rgb_perm"] = torch.argsort(torch.rand(b, 3, generator=g), dim=1)
        r["nrm_perm"] = torch.argsort(torch.rand(b, 3, generator=g), dim=1)
        r["blackout"] = torch.rand(b, generator=g) < 0.01
        r["jitter"] = torch.rand(b, generator=g, dtype=torch.float64)  # drawn last: earlier draws unchanged
        return r

    def _scales(self, sample_ids, r=None):
        """Per-sample colour scale of the optional exposure modes (B, float64)."""
        f = self.sample_scale[sample_ids]
        if r is not None and self.exposure_jitter > 0:
            f = f * torch.pow(2.0, (2.0 * r["jitter"] - 1.0) * self.exposure_jitter)
        return f

    @staticmethod
    def _rescale_colour(t, f):
        """Encoded colour t (B x 3 x H x W) of linear c -> encoding of c * f (per sample), in fp32."""
        f = f.float()
        f = (f.pin_memory().to(t.device, non_blocking=True) if t.is_cuda else f)[:, None, None, None]
        lin = color.pu_inverse(t.float().clamp(min=0.0) * (1.0 / color.PU_NORM))
        return (color.pu_forward(lin * f) * color.PU_NORM).clamp(0.0, 1.0).to(t.dtype)

    def _geometry(self, sample_ids, crop, r):
        """Per sample: crop height/width and origin (after the shrink rule)."""
        out = []
        for i, sid in enumerate(sample_ids.tolist()):
            in_name = self.samples[sid][0]
            h, w = self.images[in_name].shape[-2:]
            if h < crop or w < crop:
                raise DatasetError("%s is %dx%d, smaller than the %d px crop" % (in_name, w, h, crop))
            ch, cw = crop, crop
            if r["shrink"][i]:
                ch, cw = crop - int(r["shrink_by"][i, 0]), crop - int(r["shrink_by"][i, 1])
            y0 = int(r["origin"][i, 0] * (h - ch + 1))
            x0 = int(r["origin"][i, 1] * (w - cw + 1))
            out.append((ch, cw, y0, x0))
        return out

    def _source_channels(self, r):
        """B x C source channel (in the 9-channel cache layout) of every input channel, and B x 3
        of the target: one RGB permutation for hdr, alb and target, another for the normal."""
        cols = []
        for feat in self.features:
            base = FEATURE_SLICE[feat].start
            cols.append(base + (r["nrm_perm"] if feat == "nrm" else r["rgb_perm"]))
        return torch.cat(cols, 1), r["rgb_perm"].clone()

    def train_batch(self, sample_ids, crop, seed, step, device):
        """Input and target crops (B x C x crop x crop on `device`, the cache's dtype) of the given
        samples, augmented as oidn-compat §6.3; every random choice comes from (seed, step).

        Crop (shrunk by 0..15 per side with p = 0.1), vertical / horizontal flip and transpose
        (p = 0.5 each) of the crop, then zero padding at the bottom/right back to crop x crop, so
        the padding is where the runtime puts it; channel permutations; p = 0.01 blackout of the
        input colour and the target when aux features exist."""
        if self.stack is not None:
            x, y = self._train_batch_gather(sample_ids, crop, seed, step, device)
        else:
            x, y = self._train_batch_loop(sample_ids, crop, seed, step, device)
        if self.rescale:
            f = self._scales(sample_ids, self._draw(len(sample_ids), seed, step))
            x[:, 0:3] = self._rescale_colour(x[:, 0:3], f)
            y = self._rescale_colour(y, f)
        return x, y

    def _train_batch_gather(self, sample_ids, crop, seed, step, device):
        # One advanced-indexing gather from the stacked cache for the inputs and one for the
        # targets: the same crops as _train_batch_loop, without a kernel per sample. The per-sample
        # parameters travel in one pinned, asynchronous copy, so building a batch never waits for
        # the GPU to finish the previous step.
        b = len(sample_ids)
        c = self.in_channels
        r = self._draw(b, seed, step)
        geo = torch.tensor(self._geometry(sample_ids, crop, r), dtype=torch.long)  # ch, cw, y0, x0
        src_ch, tgt_ch = self._source_channels(r)
        ids = sample_ids.tolist()
        in_img = torch.tensor([self.stack_index[self.samples[s][0]] for s in ids])
        ref_img = torch.tensor([self.stack_index[self.samples[s][1]] for s in ids])
        src_img = in_img[:, None].repeat(1, c)
        if self.clean_aux:
            src_img[:, 3:] = ref_img[:, None]
        blackout = r["blackout"] & (len(self.features) > 1)
        packed = torch.cat([geo, r["flips"].long(), src_img, src_ch, ref_img[:, None], tgt_ch,
                            (~blackout).long()[:, None]], 1)
        sdev = self.stack.device
        if sdev.type == "cuda":
            packed = packed.pin_memory().to(sdev, non_blocking=True)
        cols = iter(range(packed.shape[1]))

        def take(n):
            k = [next(cols) for _ in range(n)]
            return packed[:, k[0]:k[-1] + 1]

        ch, cw, y0, x0 = (t.view(b, 1, 1) for t in take(4).unbind(1))
        vf, hf, tr = (t.view(b, 1, 1).bool() for t in take(3).unbind(1))
        src_img, src_ch, ref_img, tgt_ch, on = take(c), take(c), take(1), take(3), take(1)
        ii = torch.arange(crop, device=sdev).view(1, crop, 1)
        jj = torch.arange(crop, device=sdev).view(1, 1, crop)
        row = torch.where(tr, jj, ii)  # output (i, j) shows pixel (row, col) of the flipped crop
        col = torch.where(tr, ii, jj)
        valid = (row < ch) & (col < cw)
        row = torch.where(vf, ch - 1 - row, row).clamp(min=0)
        col = torch.where(hf, cw - 1 - col, col).clamp(min=0)
        ys = (y0 + torch.minimum(row, ch - 1))[:, None]
        xs = (x0 + torch.minimum(col, cw - 1))[:, None]
        keep = valid[:, None].to(self.stack.dtype)
        x = self.stack[src_img[:, :, None, None], src_ch[:, :, None, None], ys, xs] * keep
        y = self.stack[ref_img[:, :, None, None], tgt_ch[:, :, None, None], ys, xs] * keep
        # Blackout (p = 0.01, only with aux features): input colour and target become 0.
        on = on.to(x.dtype)[:, :, None, None]
        x[:, 0:3] *= on
        y *= on
        return x.to(device, non_blocking=True), y.to(device, non_blocking=True)

    def _train_batch_loop(self, sample_ids, crop, seed, step, device):
        # Per-sample slicing: works with images of different sizes (and is the reference the
        # gather path is tested against).
        b = len(sample_ids)
        r = self._draw(b, seed, step)
        geo = self._geometry(sample_ids, crop, r)
        flips = r["flips"]
        c = self.in_channels
        x = torch.zeros(b, c, crop, crop, dtype=self.dtype, device=device)
        y = torch.zeros(b, 3, crop, crop, dtype=self.dtype, device=device)
        for i, sid in enumerate(sample_ids.tolist()):
            in_name, ref_name, _ = self.samples[sid]
            inp, ref = self.images[in_name], self.images[ref_name]
            ch, cw, y0, x0 = geo[i]
            parts = [p[:, y0:y0 + ch, x0:x0 + cw] for p in self._input_channels(inp, ref)]
            tgt = ref[0:3, y0:y0 + ch, x0:x0 + cw]
            xi = torch.cat(parts, 0)
            if flips[i, 0]:
                xi, tgt = xi.flip(1), tgt.flip(1)
            if flips[i, 1]:
                xi, tgt = xi.flip(2), tgt.flip(2)
            if flips[i, 2]:
                xi, tgt = xi.transpose(1, 2), tgt.transpose(1, 2)
            hh, ww = xi.shape[-2:]
            x[i, :, :hh, :ww] = xi.to(device, non_blocking=True)
            y[i, :, :hh, :ww] = tgt.to(device, non_blocking=True)
        # Channel permutations, relative to the assembled input [hdr, alb, nrm][:C].
        src_ch, tgt_ch = self._source_channels(r)
        offsets = torch.tensor([FEATURE_SLICE[f].start - 3 * k for k, f in enumerate(self.features)
                                for _ in range(3)])
        idx = (src_ch - offsets).to(device)
        x = torch.gather(x, 1, idx[:, :, None, None].expand_as(x))
        y = torch.gather(y, 1, tgt_ch.to(device)[:, :, None, None].expand_as(y))
        if len(self.features) > 1 and bool(r["blackout"].any()):
            keep = (~r["blackout"]).to(device=device, dtype=x.dtype)[:, None, None, None]
            x[:, 0:3] *= keep
            y *= keep
        return x, y

    def valid_tiles(self, tile):
        """[(sample index, y0, x0)] of centred non-overlapping tile x tile crops of every sample
        (one tile of the largest multiple of 16 that fits when an image is smaller than `tile`)."""
        out = []
        for sid, (in_name, _, _) in enumerate(self.samples):
            h, w = self.images[in_name].shape[-2:]
            t = tile if min(h, w) >= tile else min(h, w) // 16 * 16
            nh, nw = h // t, w // t
            oy, ox = (h - nh * t) // 2, (w - nw * t) // 2
            out += [(sid, oy + i * t, ox + j * t, t) for i in range(nh) for j in range(nw)]
        return out

    def valid_batch(self, tiles, device):
        xs, ys = [], []
        for sid, y0, x0, t in tiles:
            in_name, ref_name, _ = self.samples[sid]
            inp, ref = self.images[in_name], self.images[ref_name]
            xs.append(torch.cat([p[:, y0:y0 + t, x0:x0 + t] for p in self._input_channels(inp, ref)], 0))
            ys.append(ref[0:3, y0:y0 + t, x0:x0 + t])
        x, y = torch.stack(xs).to(device), torch.stack(ys).to(device)
        if self.rescale:  # runtime exposure only: validation is never jittered
            f = self._scales(torch.tensor([t[0] for t in tiles]))
            x[:, 0:3] = self._rescale_colour(x[:, 0:3], f)
            y = self._rescale_colour(y, f)
        return x, y

    def exposure_ratio(self, sid):
        """metric exposure / preprocessing exposure of a sample's group (display = data * ratio)."""
        g = self.groups[self.samples[sid][2]]
        return g["metric_exposure"] / (g["exposure"] * float(self.sample_scale[sid]))
