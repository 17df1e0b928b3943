"""A short deterministic training run lowers the loss; a run split in two pieces by --stop-after
and --resume ends with exactly the weights of an uninterrupted run; --time-limit exits cleanly
with a resumable checkpoint. CPU, fp32, unet_small, 64 px crops (MS-SSIM with 3 scales)."""
import contextlib
import csv
import io
import os
import sys
import tempfile
import unittest

import torch

HERE = os.path.dirname(os.path.abspath(__file__))
TRAINING = os.path.dirname(HERE)
sys.path.insert(0, TRAINING)

import train  # noqa: E402
from himalaya_train import data, synthetic, weights  # noqa: E402
from himalaya_train.loss import l1_msssim  # noqa: E402
from himalaya_train.model import UNet  # noqa: E402


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


class TrainTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        torch.set_num_threads(2)
        cls.tmp = tempfile.TemporaryDirectory()
        d = cls.tmp.name
        synthetic.write_dataset(os.path.join(d, "data"), train=4, valid=1, size=(48, 64), spp=(1, 4), seed=7)
        cls.cache = os.path.join(d, "cache")
        for split in ("train", "valid"):
            data.preprocess_split(os.path.join(d, "data", split), os.path.join(cls.cache, split), log=lambda *a: None)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def train(self, name, *extra):
        args = ["--data", self.cache, "--results-dir", os.path.join(self.tmp.name, "results"), "--name", name,
                "--model", "unet_small", "--features", "hdr,alb,nrm", "--batch", "4", "--crop", "48",
                "--lr", "2e-3", "--seed", "11", "--threads", "2", "--log-every", "4", "--device", "cpu"]
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            rc = train.main(args + list(extra))
        self.assertEqual(rc, 0, out.getvalue())
        return os.path.join(self.tmp.name, "results", name), out.getvalue()

    def valid_loss(self, model):
        split = data.CachedSplit(os.path.join(self.cache, "valid"), "cpu", ["hdr", "alb", "nrm"], log=lambda *a: None)
        x, y = split.valid_batch(split.valid_tiles(48), "cpu")
        with torch.no_grad():
            return float(l1_msssim(model(x.float()), y.float()))

    def test_loss_decreases_and_resume_is_exact(self):
        run, log = self.train("full", "--steps", "16")
        self.assertIn("done: 16 steps", log)
        ckpt = torch.load(os.path.join(run, "checkpoints", "checkpoint_00000016.pth"), map_location="cpu")
        torch.manual_seed(11)
        initial = UNet(9, 3, "unet_small")
        final = UNet(9, 3, "unet_small")
        final.load_state_dict(ckpt["model_state"])
        before, after = self.valid_loss(initial), self.valid_loss(final)
        print("validation loss %.4f -> %.4f after 16 steps" % (before, after))
        self.assertLess(after, 0.85 * before)
        train_rows = rows(os.path.join(run, "train.csv"))
        self.assertLess(float(train_rows[-1]["loss"]), float(train_rows[0]["loss"]))
        v = rows(os.path.join(run, "valid.csv"))
        self.assertEqual([r["step"] for r in v], ["16"])
        self.assertGreater(float(v[0]["psnr"]), 0.0)

        # Two pieces: 8 steps, then resume to 16. Same crops, same schedule, same weights.
        piece, log = self.train("pieces", "--steps", "16", "--stop-after", "8")
        self.assertIn("stopped at step 8 of 16", log)
        with open(os.path.join(piece, "checkpoints", "latest")) as f:
            self.assertEqual(f.read().strip(), "checkpoint_00000008.pth")
        _, log = self.train("pieces", "--resume", os.path.join(piece, "checkpoints", "latest"))
        self.assertIn("done: 16 steps", log)
        resumed = torch.load(os.path.join(piece, "checkpoints", "checkpoint_00000016.pth"), map_location="cpu")
        for k, v in ckpt["model_state"].items():
            self.assertTrue(torch.allclose(v, resumed["model_state"][k], atol=1e-6, rtol=0), k)
        self.assertEqual(ckpt["optimizer_state"]["param_groups"][0]["lr"],
                         resumed["optimizer_state"]["param_groups"][0]["lr"])

    def test_bf16_autocast_and_exposure_modes(self):
        # The CUDA default precision's code path (autocast bf16) on the CPU, with the optional
        # exposure modes; resumable, and the loss stays finite.
        run, log = self.train("bf16", "--steps", "4", "--stop-after", "2", "--precision", "bf16",
                              "--runtime-exposure", "--exposure-jitter", "0.5", "--features", "hdr,alb")
        self.assertIn("precision bf16", log)
        _, log = self.train("bf16", "--resume", run)
        self.assertIn("done: 4 steps", log)
        losses = [float(r["loss"]) for r in rows(os.path.join(run, "train.csv"))]
        self.assertTrue(all(0.0 < v < 2.0 for v in losses), losses)

    def test_time_limit(self):
        run, log = self.train("timed", "--steps", "100000", "--time-limit", "8", "--features", "hdr")
        self.assertIn("time limit: stopped at step", log)
        with open(os.path.join(run, "checkpoints", "latest")) as f:
            name = f.read().strip()
        ckpt = torch.load(os.path.join(run, "checkpoints", name), map_location="cpu")
        self.assertGreater(ckpt["step"], 0)
        self.assertEqual(ckpt["config"]["features"], ["hdr"])
        self.assertEqual(ckpt["model_state"]["enc_conv0.weight"].shape[1], 3)

    def test_warm_start_from_more_inputs(self):
        # With the normal's weights of a 9-input model zeroed, its output on (hdr, alb, nrm) is the
        # warm-started 6-input model's output on (hdr, alb): the slices kept are the right ones.
        torch.manual_seed(3)
        big = UNet(9, 3, "unet_small")
        with torch.no_grad():
            for p in big.parameters():
                p.add_(torch.randn_like(p) * 0.02)
            up = big.dec_conv1a.weight.shape[1] - 9
            big.enc_conv0.weight[:, 6:9] = 0
            big.dec_conv1a.weight[:, up + 6:up + 9] = 0
        small = UNet(6, 3, "unet_small")
        small.load_state_dict(weights.warm_start_state(big.state_dict(), small.state_dict()))
        x = torch.rand(1, 9, 32, 48)
        with torch.no_grad():
            self.assertTrue(torch.allclose(big(x), small(x[:, :6]), atol=1e-6))
            self.assertGreater(float(small(x[:, :6]).abs().max()), 1e-3)
        with self.assertRaises(ValueError):  # 3 -> 6 has no weights for the albedo
            weights.warm_start_state(UNet(3, 3, "unet_small").state_dict(), small.state_dict())
        with self.assertRaises(ValueError):  # unet_small -> unet: other shapes
            weights.warm_start_state(big.state_dict(), UNet(9, 3, "unet").state_dict())
        # train.py --init: the run starts from the 9-input run's checkpoint, sliced to 3 inputs.
        source, _ = self.train("init_source", "--steps", "2")
        run, log = self.train("init_target", "--steps", "1", "--features", "hdr", "--init", source,
                              "--lr", "1e-12")
        self.assertIn("initialized from", log)
        get = lambda r: torch.load(os.path.join(r, "checkpoints", open(os.path.join(r, "checkpoints", "latest")).read().strip()),
                                   map_location="cpu")["model_state"]
        src, dst = get(source), get(run)
        self.assertTrue(torch.allclose(dst["enc_conv0.weight"], src["enc_conv0.weight"][:, :3], atol=1e-6))
        self.assertTrue(torch.allclose(dst["enc_conv1.weight"], src["enc_conv1.weight"], atol=1e-6))
        self.assertEqual(get(run)["dec_conv1a.weight"].shape[1], src["dec_conv1a.weight"].shape[1] - 6)
        # A missing or unreadable --init is a one-line exit, not a traceback.
        for bad in (os.path.join(self.tmp.name, "missing.tza"), os.path.join(self.tmp.name, "data")):
            with self.assertRaises(SystemExit) as ctx, contextlib.redirect_stdout(io.StringIO()):
                train.main(["--data", self.cache, "--results-dir", os.path.join(self.tmp.name, "results"),
                            "--name", "init_bad", "--steps", "1", "--batch", "4", "--crop", "48", "--device", "cpu",
                            "--init", bad])
            self.assertTrue(str(ctx.exception.code).startswith("--init " + bad + ": "), ctx.exception.code)
        # ... and from a .tza file (what weights/ ships): the fp16 values, sliced.
        tza_path = os.path.join(self.tmp.name, "source.tza")
        weights.state_to_tza(src, tza_path)
        run, _ = self.train("init_tza", "--steps", "1", "--features", "hdr,alb", "--init", tza_path, "--lr", "1e-12")
        self.assertTrue(torch.allclose(get(run)["enc_conv0.weight"], src["enc_conv0.weight"][:, :6].half().float(),
                                       atol=1e-6))


if __name__ == "__main__":
    unittest.main()
