"""EXR reader/writer, dataset discovery, check_dataset.py, preprocessing and GPU-side
augmentation on a tiny synthetic dataset in the `himalaya dataset` layout (oidn-compat.md §6.1)."""
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
TRAINING = os.path.dirname(HERE)
sys.path.insert(0, TRAINING)

from himalaya_train import color, data, exr, synthetic, tza  # noqa: E402

CHECK = os.path.join(TRAINING, "check_dataset.py")


def load_reference_module():
    path = os.path.join(os.path.dirname(TRAINING), "tests", "unet_reference", "unet_reference.py")
    spec = importlib.util.spec_from_file_location("unet_reference", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


class ExrTest(unittest.TestCase):
    def test_roundtrip(self):
        rng = np.random.default_rng(0)
        img = (rng.random((33, 47, 3)) * 10).astype(np.float32)
        img[0, 0] = [0.0, 65504.0, 1e-7]
        with tempfile.TemporaryDirectory() as d:
            for comp in ("none", "zips", "zip"):
                for half in (True, False):
                    p = os.path.join(d, "x.exr")
                    exr.write_exr(p, img, half=half, compression=comp)
                    got = exr.read_rgb(p)
                    want = img.astype(np.float16).astype(np.float32) if half else img
                    np.testing.assert_array_equal(got, want)
                    self.assertEqual(exr.read_size(p), (33, 47))
            # single channel -> repeated; XYZ channels; errors name the file
            exr.write_exr(os.path.join(d, "y.exr"), img[:, :, :1], channels=("Y",))
            np.testing.assert_array_equal(exr.read_rgb(os.path.join(d, "y.exr"))[:, :, 2],
                                          img[:, :, 0].astype(np.float16).astype(np.float32))
            exr.write_exr(os.path.join(d, "n.exr"), img, channels=("X", "Y", "Z"))
            np.testing.assert_array_equal(exr.read_rgb(os.path.join(d, "n.exr")),
                                          img.astype(np.float16).astype(np.float32))
            with open(os.path.join(d, "bad.exr"), "wb") as f:
                f.write(b"not an exr file")
            with self.assertRaisesRegex(exr.ExrError, "bad.exr"):
                exr.read_rgb(os.path.join(d, "bad.exr"))
            with open(os.path.join(d, "x.exr"), "rb") as f:
                raw = f.read()
            with open(os.path.join(d, "cut.exr"), "wb") as f:
                f.write(raw[:len(raw) // 2])
            with self.assertRaises(exr.ExrError):
                exr.read_rgb(os.path.join(d, "cut.exr"))


class TransformTest(unittest.TestCase):
    def test_against_unet_reference(self):
        ref = load_reference_module()
        self.assertAlmostEqual(color.PU_NORM, ref.PU_NORM, places=7)
        self.assertAlmostEqual(color.PU_NORM, 0.31896716, places=7)
        rng = np.random.default_rng(1)
        for h, w in ((37, 45), (16, 16), (100, 61), (5, 3)):
            img = (rng.random((h, w, 3)) ** 4 * 20).astype(np.float32)
            img[0, 0, 0] = np.nan
            self.assertEqual(color.autoexposure(img), ref.autoexposure(img))
        self.assertEqual(color.autoexposure(np.zeros((20, 20, 3), np.float32)), 1.0)
        y = torch.tensor([0.0, 1e-7, 0.01, 0.18, 1.0, 100.0, 65504.0])
        np.testing.assert_allclose(color.pu_forward(y).numpy(), ref.pu_forward(y).numpy(), rtol=1e-6)
        x = color.pu_forward(y)
        np.testing.assert_allclose(color.pu_inverse(x).numpy(), y.numpy(), rtol=1e-4, atol=1e-9)


class MetricTest(unittest.TestCase):
    def test_ssim_psnr_and_loss(self):
        # SSIM as base/src/image_metrics.cpp: 11-tap Gaussian (sigma 1.5) moments over every
        # 'valid' window, C1 = 0.01^2, C2 = 0.03^2, mean over windows, then over channels.
        rng = np.random.default_rng(8)
        a = rng.random((3, 17, 23))
        b = np.clip(a + 0.2 * rng.standard_normal(a.shape), 0, 1)
        g = np.exp(-((np.arange(11) - 5) ** 2) / (2 * 1.5 ** 2))
        g /= g.sum()
        w2 = np.outer(g, g)
        vals = []
        for c in range(3):
            for yy in range(17 - 10):
                for xx in range(23 - 10):
                    p, q = a[c, yy:yy + 11, xx:xx + 11], b[c, yy:yy + 11, xx:xx + 11]
                    mp, mq = (w2 * p).sum(), (w2 * q).sum()
                    vp, vq = (w2 * p * p).sum() - mp * mp, (w2 * q * q).sum() - mq * mq
                    cpq = (w2 * p * q).sum() - mp * mq
                    vals.append((2 * mp * mq + 1e-4) * (2 * cpq + 9e-4) / ((mp * mp + mq * mq + 1e-4) * (vp + vq + 9e-4)))
        ta, tb = torch.from_numpy(a)[None], torch.from_numpy(b)[None]
        self.assertAlmostEqual(float(color.ssim(ta, tb)[0]), float(np.mean(vals)), places=10)
        self.assertAlmostEqual(float(color.psnr(ta, tb)[0]), 10 * np.log10(1 / np.mean((a - b) ** 2)), places=10)
        # The loss: 0 for identical images, 0.16 L1 + 0.84 (1 - MS-SSIM) otherwise.
        from himalaya_train.loss import l1_msssim, msssim
        x = torch.rand(2, 3, 180, 176, generator=torch.Generator().manual_seed(1))
        self.assertAlmostEqual(float(l1_msssim(x, x)), 0.0, places=6)
        y = (x + 0.05).clamp(0, 1)
        self.assertAlmostEqual(float(l1_msssim(x, y)),
                               0.16 * float((x - y).abs().mean()) + 0.84 * (1 - float(msssim(x, y))), places=6)


def make_dataset(root, **kw):
    return synthetic.write_dataset(root, **kw)


class DiscoveryTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.root = self.tmp.name
        self.made = make_dataset(self.root, train=3, valid=2, size=(40, 48), spp=(1, 4, 16), seed=2)

    def tearDown(self):
        self.tmp.cleanup()

    def run_check(self, *extra):
        r = subprocess.run(["/usr/bin/python3", CHECK, self.root] + list(extra), capture_output=True, text=True)
        return r.returncode, r.stdout + r.stderr

    def test_finds_exactly_the_groups(self):
        # Unrelated files are ignored.
        for name in ("notes.txt", "scene_000001_0004.hdr.png", "preview.exr", "scene_x_0004.depth.exr"):
            open(os.path.join(self.root, "train", name), "w").close()
        groups = data.discover(os.path.join(self.root, "train"))
        self.assertEqual([g.key for g in groups], sorted(self.made["train"]))
        for g in groups:
            self.assertEqual(g.inputs, ["0001", "0004", "0016"])
            self.assertEqual(g.reference, "ref")
            self.assertEqual(len(g.files), 12)
            self.assertEqual(g.meta["exposure"], 1.0)
            self.assertEqual(g.files[("0004", "nrm")],
                             os.path.join(self.root, "train", g.base + "_0004.nrm.exr"))
        self.assertEqual(data.check_groups(groups), [])
        valid = data.discover(os.path.join(self.root, "valid"))
        self.assertEqual([g.key for g in valid], sorted(self.made["valid"]))
        rc, out = self.run_check()
        self.assertEqual(rc, 0, out)
        self.assertIn("train: 3 groups, 9 noisy samples, 36 files, 0 problems", out)
        self.assertIn("valid: 2 groups, 6 noisy samples, 24 files, 0 problems", out)
        self.assertIn("train/scene_002000: 48x40 inputs 0001,0004,0016 reference ref", out)

    def test_sorting_and_subdirectories(self):
        sub = os.path.join(self.root, "train", "more")
        os.makedirs(sub)
        base = self.made["train"][0]
        for f in os.listdir(os.path.join(self.root, "train")):
            if f.startswith(base):
                shutil.copy(os.path.join(self.root, "train", f), sub)
        groups = data.discover(os.path.join(self.root, "train"))
        self.assertIn("more/" + base, [g.key for g in groups])
        self.assertEqual(len(groups), 4)

    def test_reports_missing_files(self):
        base = self.made["train"][1]
        os.remove(os.path.join(self.root, "train", base + "_0004.alb.exr"))
        os.remove(os.path.join(self.root, "valid", self.made["valid"][0] + "_ref.nrm.exr"))
        rc, out = self.run_check()
        self.assertEqual(rc, 1, out)
        self.assertIn("missing %s_0004.alb.exr" % base, out)
        self.assertIn("missing %s_ref.nrm.exr" % self.made["valid"][0], out)
        # Noisy-aux training needs only the reference's colour.
        rc, out = self.run_check("--splits", "valid", "--ref-features", "hdr")
        self.assertEqual(rc, 0, out)

    def test_reports_size_mismatch_missing_split_and_lone_reference(self):
        base = self.made["train"][0]
        exr.write_exr(os.path.join(self.root, "train", base + "_0001.hdr.exr"), np.zeros((8, 8, 3)))
        lone = os.path.join(self.root, "valid", "scene_999999_ref.hdr.exr")
        exr.write_exr(lone, np.zeros((8, 8, 3)))
        rc, out = self.run_check()
        self.assertEqual(rc, 1)
        self.assertIn("images differ in size", out)
        self.assertIn("scene_999999: only ['ref']", out)
        shutil.rmtree(os.path.join(self.root, "valid"))
        rc, out = self.run_check("--splits", "valid")
        self.assertEqual(rc, 1)
        self.assertIn("missing split directory", out)


class PreprocessAugmentTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        torch.set_num_threads(2)
        cls.tmp = tempfile.TemporaryDirectory()
        cls.root = os.path.join(cls.tmp.name, "data")
        cls.cache = os.path.join(cls.tmp.name, "cache")
        make_dataset(cls.root, train=3, valid=1, size=(72, 80), spp=(2, 8), seed=3)
        # One scene with a non-trivial exposure in its metadata.
        cls.index = data.preprocess_split(os.path.join(cls.root, "train"), os.path.join(cls.cache, "train"),
                                          jobs=1, log=lambda *a: None)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_cache_holds_encoded_images(self):
        self.assertEqual(len(self.index["groups"]), 3)
        arrays = tza.read_tza(os.path.join(self.cache, "train", "images.tza"))
        self.assertEqual(len(arrays), 9)
        g = self.index["groups"][0]
        d = os.path.join(self.root, "train")
        ref = exr.read_rgb(os.path.join(d, g["key"] + "_ref.hdr.exr"))
        self.assertEqual(g["exposure"], color.autoexposure(ref))
        self.assertEqual(g["metric_exposure"], 1.0)
        arr, layout = arrays[g["key"] + "_0002"]
        self.assertEqual((layout, arr.dtype, arr.shape), ("hwc", np.float16, (72, 80, 9)))
        hdr = exr.read_rgb(os.path.join(d, g["key"] + "_0002.hdr.exr"))
        alb = exr.read_rgb(os.path.join(d, g["key"] + "_0002.alb.exr"))
        nrm = exr.read_rgb(os.path.join(d, g["key"] + "_0002.nrm.exr"))
        want_hdr = np.minimum(color.pu_forward(torch.from_numpy(np.maximum(hdr * g["exposure"], 0))).numpy()
                              * color.PU_NORM, 1.0)
        np.testing.assert_allclose(arr[..., 0:3].astype(np.float32), want_hdr, atol=1e-3)
        np.testing.assert_allclose(arr[..., 3:6].astype(np.float32), np.clip(alb, 0, 1), atol=1e-3)
        np.testing.assert_allclose(arr[..., 6:9].astype(np.float32), np.clip(nrm, -1, 1) * 0.5 + 0.5, atol=1e-3)
        self.assertLessEqual(float(arrays[g["key"] + "_ref"][0][..., 0:3].max()), 1.0)

    def crafted_split(self, features, stack=True):
        split = data.CachedSplit(os.path.join(self.cache, "train"), "cpu", features, log=lambda *a: None,
                                 stack=stack)
        # Channel c of every image = 10 c + P(y, x), P in [0.5, 1): the integer part names the
        # channel, the fraction carries the spatial content; input and reference share P.
        rng = np.random.default_rng(4)
        for g in split.groups:
            p = torch.from_numpy(0.5 + 0.5 * rng.random((g["height"], g["width"]))).float()
            for tag in g["inputs"] + [g["reference"]]:
                split.images[g["key"] + "_" + tag][...] = (torch.arange(9).float()[:, None, None] * 10 + p).half()
        return split

    def test_augmentation(self):
        for stack in (True, False):
            with self.subTest(stack=stack):
                self.check_augmentation(self.crafted_split(["hdr", "alb", "nrm"], stack))

    def check_augmentation(self, split):
        ids = torch.arange(6)
        seen = {"shrunk": 0, "perm": set(), "nperm": set()}
        for step in range(25):
            x, y = split.train_batch(ids, 64, seed=9, step=step, device="cpu")
            self.assertEqual(tuple(x.shape), (6, 9, 64, 64))
            self.assertEqual(tuple(y.shape), (6, 3, 64, 64))
            x, y = x.float(), y.float()
            for i in range(6):
                mask = x[i, 6] > 0  # normals never black out
                rows, cols = mask.any(1), mask.any(0)
                hh, ww = int(rows.sum()), int(cols.sum())
                # Valid region is the top-left rectangle; padding zeros at the bottom/right.
                self.assertTrue(bool(mask[:hh, :ww].all()) and not bool(mask[hh:].any()) and not bool(mask[:, ww:].any()))
                self.assertGreaterEqual(min(hh, ww), 64 - 15)
                seen["shrunk"] += (hh, ww) != (64, 64)
                xi, yi = x[i, :, :hh, :ww], y[i, :, :hh, :ww]
                ch = torch.floor(xi.mean(dim=(1, 2)) / 10).long().tolist()
                blackout = float(yi.abs().max()) == 0.0
                if not blackout:
                    self.assertEqual(sorted(ch[0:3]), [0, 1, 2])
                    self.assertEqual([c - 3 for c in ch[3:6]], ch[0:3])  # one RGB permutation for hdr and alb
                    self.assertEqual(torch.floor(yi.mean(dim=(1, 2)) / 10).long().tolist(), ch[0:3])
                    seen["perm"].add(tuple(ch[0:3]))
                    # Same crop, flips and transpose for every channel and the target.
                    frac = xi - torch.floor(xi / 10)[:, :, :] * 10
                    for c in range(9):
                        self.assertLess(float((frac[c] - frac[0]).abs().max()), 0.07)
                    self.assertLess(float(((yi - torch.floor(yi / 10) * 10) - frac[0]).abs().max()), 0.07)
                else:
                    self.assertEqual(float(xi[0:3].abs().max()), 0.0)
                    self.assertGreater(float(xi[3:6].min()), 0.0)
                self.assertEqual(sorted(ch[6:9]), [6, 7, 8])
                seen["nperm"].add(tuple(ch[6:9]))
        self.assertGreater(seen["shrunk"], 0)
        self.assertEqual(len(seen["perm"]), 6)
        self.assertEqual(len(seen["nperm"]), 6)
        # Deterministic per (seed, step).
        a = split.train_batch(ids, 64, seed=9, step=3, device="cpu")
        b = split.train_batch(ids, 64, seed=9, step=3, device="cpu")
        c = split.train_batch(ids, 64, seed=9, step=4, device="cpu")
        self.assertTrue(torch.equal(a[0], b[0]) and torch.equal(a[1], b[1]))
        self.assertFalse(torch.equal(a[0], c[0]))

    def test_gather_equals_loop(self):
        # The one-gather batch path (images of one size, stacked) draws exactly the crops of the
        # per-sample reference path, for every feature set, with clean aux too.
        cache = os.path.join(self.cache, "train")
        for features in (["hdr"], ["hdr", "alb"], ["hdr", "alb", "nrm"]):
            for clean in (False, True):
                fast = data.CachedSplit(cache, "cpu", features, clean, log=lambda *a: None)
                slow = data.CachedSplit(cache, "cpu", features, clean, log=lambda *a: None, stack=False)
                self.assertIsNotNone(fast.stack)
                self.assertIsNone(slow.stack)
                ids = torch.tensor([0, 5, 2, 3, 1, 4, 0, 2])
                for step in range(6):
                    xf, yf = fast.train_batch(ids, 48, seed=4, step=step, device="cpu")
                    xs, ys = slow.train_batch(ids, 48, seed=4, step=step, device="cpu")
                    self.assertTrue(torch.equal(xf, xs), (features, clean, step))
                    self.assertTrue(torch.equal(yf, ys), (features, clean, step))

    def test_blackout_and_features(self):
        split = self.crafted_split(["hdr", "alb"])
        self.assertEqual(split.in_channels, 6)
        ids = torch.arange(6)
        blackouts = 0
        for step in range(200):
            x, y = split.train_batch(ids, 64, seed=1, step=step, device="cpu")
            self.assertEqual(x.shape[1], 6)
            z = (y.flatten(1).abs().max(1).values == 0)
            blackouts += int(z.sum())
            for i in torch.nonzero(z).flatten().tolist():
                self.assertEqual(float(x[i, 0:3].abs().max()), 0.0)
                self.assertGreater(float(x[i, 3:6].abs().max()), 0.0)
        self.assertGreater(blackouts, 0)   # p = 0.01 over 1200 crops
        self.assertLess(blackouts, 40)
        hdr_only = self.crafted_split(["hdr"])
        for step in range(200):  # no blackout without aux features
            _, y = hdr_only.train_batch(ids, 64, seed=1, step=step, device="cpu")
            self.assertGreater(float(y.flatten(1).abs().max(1).values.min()), 0.0)

    def test_runtime_exposure_and_jitter(self):
        cache = os.path.join(self.cache, "train")
        d = os.path.join(self.root, "train")
        plain = data.CachedSplit(cache, "cpu", ["hdr", "alb"], log=lambda *a: None)
        rt = data.CachedSplit(cache, "cpu", ["hdr", "alb"], log=lambda *a: None, runtime_exposure=True)
        # Validation tiles at the noisy input's own autoexposure, input and target alike.
        tiles = [t for t in rt.valid_tiles(64) if t[0] == 1]
        x, y = rt.valid_batch(tiles, "cpu")
        in_name, ref_name, gi = rt.samples[1]
        g = rt.groups[gi]
        tag = in_name[len(g["key"]) + 1:]
        noisy = exr.read_rgb(os.path.join(d, in_name + ".hdr.exr"))
        ref = exr.read_rgb(os.path.join(d, ref_name + ".hdr.exr"))
        e = color.autoexposure(noisy)
        self.assertEqual(g["input_exposure"][tag], e)
        self.assertNotAlmostEqual(e / g["exposure"], 1.0, places=3)
        _, y0, x0, t = tiles[0]
        want_x = color.encode_hdr(torch.from_numpy(noisy[y0:y0 + t, x0:x0 + t]), e, True).permute(2, 0, 1)
        want_y = color.encode_hdr(torch.from_numpy(ref[y0:y0 + t, x0:x0 + t]), e, True).permute(2, 0, 1)
        self.assertLess(float((x[0, 0:3] - want_x).abs().max()), 2e-3)
        self.assertLess(float((y[0] - want_y).abs().max()), 2e-3)
        np.testing.assert_array_equal(x[:, 3:6].numpy(), plain.valid_batch(tiles, "cpu")[0][:, 3:6].numpy())
        self.assertAlmostEqual(rt.exposure_ratio(1), g["metric_exposure"] / e, places=6)
        # Jitter: input colour and target scaled by one factor in [2^-1, 2^1] per crop; aux untouched.
        jit = data.CachedSplit(cache, "cpu", ["hdr", "alb"], log=lambda *a: None, exposure_jitter=1.0)
        ids = torch.arange(6)
        xp, yp = plain.train_batch(ids, 48, seed=2, step=5, device="cpu")
        xj, yj = jit.train_batch(ids, 48, seed=2, step=5, device="cpu")
        np.testing.assert_array_equal(xp[:, 3:6].numpy(), xj[:, 3:6].numpy())
        for i in range(6):
            lin_p = color.pu_inverse(yp[i].float() / color.PU_NORM)
            lin_j = color.pu_inverse(yj[i].float() / color.PU_NORM)
            mask = (lin_p > 1e-2) & (lin_p < 100)
            if not bool(mask.any()):
                continue  # blacked out
            ratio = (lin_j[mask] / lin_p[mask])
            self.assertLess(float(ratio.max() - ratio.min()), 2e-2 * float(ratio.mean()))
            self.assertTrue(0.49 < float(ratio.mean()) < 2.01)
            lin_xp = color.pu_inverse(xp[i, 0:3].float() / color.PU_NORM)
            lin_xj = color.pu_inverse(xj[i, 0:3].float() / color.PU_NORM)
            mx = (lin_xp > 1e-2) & (lin_xp < 100)
            self.assertLess(abs(float((lin_xj[mx] / lin_xp[mx]).mean()) - float(ratio.mean())), 2e-2)

    def test_spp_filter_loads_only_what_it_uses(self):
        split = data.CachedSplit(os.path.join(self.cache, "train"), "cpu", ["hdr"], spp={"0008"},
                                 log=lambda *a: None)
        self.assertEqual(len(split.samples), 3)
        self.assertEqual(sorted(split.images), sorted(n for s in split.samples for n in s[:2]))
        self.assertEqual(tuple(split.stack.shape), (6, 9, 72, 80))

    def test_valid_tiles(self):
        split = data.CachedSplit(os.path.join(self.cache, "train"), "cpu", ["hdr", "alb", "nrm"],
                                 log=lambda *a: None)
        tiles = split.valid_tiles(32)  # 72 x 80: 2 x 2 centred tiles at (4, 8)
        self.assertEqual(len(tiles), 4 * len(split.samples))
        self.assertEqual(sorted({(t[1], t[2]) for t in tiles}), [(4, 8), (4, 40), (36, 8), (36, 40)])
        x, y = split.valid_batch(tiles[:3], "cpu")
        self.assertEqual(tuple(x.shape), (3, 9, 32, 32))


if __name__ == "__main__":
    unittest.main()
