"""evaluate.py and plot.py on a synthetic dataset and hand-written CSVs."""
import contextlib
import csv
import io
import os
import sys
import tempfile
import unittest

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
TRAINING = os.path.dirname(HERE)
sys.path.insert(0, TRAINING)

import denoise  # noqa: E402
import evaluate  # noqa: E402
import find_lr  # noqa: E402
import plot  # noqa: E402
from himalaya_train import color, data, exr, synthetic, weights  # noqa: E402
from himalaya_train.infer import denoise as infer_denoise  # noqa: E402
from himalaya_train.model import UNet  # noqa: E402


class ToolsTest(unittest.TestCase):
    def test_evaluate(self):
        torch.set_num_threads(2)
        with tempfile.TemporaryDirectory() as d:
            synthetic.write_dataset(os.path.join(d, "data"), train=0, valid=2, size=(40, 56), spp=(1, 4), seed=1)
            torch.manual_seed(0)
            for ic in (3, 9):
                weights.state_to_tza(UNet(ic, 3, "unet_small").state_dict(), os.path.join(d, "w%d.tza" % ic))
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                rc = evaluate.main(["--weights", os.path.join(d, "w3.tza"), "--weights", os.path.join(d, "w9.tza"),
                                    "--data", os.path.join(d, "data"), "--spp", "0004", "--csv",
                                    os.path.join(d, "e.csv"), "--output-dir", os.path.join(d, "out"),
                                    "--device", "cpu"])
            self.assertEqual(rc, 0)
            with open(os.path.join(d, "e.csv")) as f:
                rows = list(csv.DictReader(f))
            self.assertEqual(len(rows), 2 * 3)  # 2 scenes x (noisy, w3, w9), spp 0004 only
            self.assertEqual({r["spp"] for r in rows}, {"0004"})
            self.assertIn("spp 0004: noisy", out.getvalue())
            # The noisy row is the display-transform PSNR of the input against the reference.
            g = sorted({r["scene"] for r in rows})[0]
            noisy = exr.read_rgb(os.path.join(d, "data", "valid", g + "_0004.hdr.exr"))
            ref = exr.read_rgb(os.path.join(d, "data", "valid", g + "_ref.hdr.exr"))
            a = color.display_transform(torch.from_numpy(noisy).double(), 1.0)
            b = color.display_transform(torch.from_numpy(ref).double(), 1.0)
            want = 10 * np.log10(1.0 / float(((a - b) ** 2).mean()))
            row = [r for r in rows if r["scene"] == g and r["model"] == "noisy"][0]
            self.assertAlmostEqual(float(row["psnr"]), want, places=3)
            self.assertTrue(os.path.exists(os.path.join(d, "out", g + "_0004.w9.exr")))

    def test_denoise_cli(self):
        torch.set_num_threads(2)
        with tempfile.TemporaryDirectory() as d:
            rng = np.random.default_rng(3)
            imgs = {n: rng.random((20, 36, 3)).astype(np.float32) for n in ("c", "a", "n")}
            for n, v in imgs.items():
                v.astype("<f4").tofile(os.path.join(d, n + ".f32"))
            exr.write_exr(os.path.join(d, "c.exr"), imgs["c"], half=False)
            torch.manual_seed(1)
            model = UNet(6, 3, "unet_small")
            weights.state_to_tza(model.state_dict(), os.path.join(d, "w.tza"))
            with contextlib.redirect_stdout(io.StringIO()):
                rc = denoise.main(["--weights", os.path.join(d, "w.tza"), "--width", "36", "--height", "20",
                                   "--color", os.path.join(d, "c.f32"), "--albedo", os.path.join(d, "a.f32"),
                                   "--output", os.path.join(d, "o.f32"), "--pu-output", os.path.join(d, "p.f32")])
            self.assertEqual(rc, 0)
            want, want_pu, _ = infer_denoise(weights.load_tza_model(os.path.join(d, "w.tza")), imgs["c"], imgs["a"])
            got = np.fromfile(os.path.join(d, "o.f32"), "<f4").reshape(20, 36, 3)
            got_pu = np.fromfile(os.path.join(d, "p.f32"), "<f4").reshape(20, 36, 3)
            np.testing.assert_array_equal(got, want)
            np.testing.assert_array_equal(got_pu, want_pu)
            with self.assertRaises(SystemExit):  # 6 inputs need the albedo
                denoise.main(["--weights", os.path.join(d, "w.tza"), "--color", os.path.join(d, "c.exr"),
                              "--output", os.path.join(d, "o.exr")])

    def test_find_lr(self):
        torch.set_num_threads(2)
        with tempfile.TemporaryDirectory() as d:
            synthetic.write_dataset(os.path.join(d, "data"), train=2, valid=0, size=(64, 64), spp=(1, 4), seed=2)
            data.preprocess_split(os.path.join(d, "data", "train"), os.path.join(d, "cache", "train"),
                                  log=lambda *a: None)
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                rc = find_lr.main(["--data", os.path.join(d, "cache"), "--model", "unet_small", "--batch", "2",
                                   "--crop", "32", "--steps", "14", "--device", "cpu", "-o", os.path.join(d, "f.csv")])
            self.assertEqual(rc, 0)
            with open(os.path.join(d, "f.csv")) as f:
                rows = list(csv.DictReader(f))
            self.assertEqual(len(rows), 14)
            self.assertAlmostEqual(float(rows[0]["lr"]), 1e-7)
            self.assertAlmostEqual(float(rows[-1]["lr"]), 0.1, places=6)
            self.assertIn("steepest descent at lr", out.getvalue())

    def test_plot_without_matplotlib(self):
        with tempfile.TemporaryDirectory() as d:
            with open(os.path.join(d, "train.csv"), "w") as f:
                f.write("step,epoch,loss,lr,steps_per_s,train_seconds\n")
                for s in range(1, 200, 10):
                    f.write("%d,0,%f,1e-4,5,1\n" % (s, 0.5 / (1 + s / 50)))
            with open(os.path.join(d, "valid.csv"), "w") as f:
                f.write("step,epoch,train_seconds,loss,psnr,ssim\n100,0,1,0.2,25.5,0.8\n200,0,2,0.15,27.0,0.85\n")
            out = os.path.join(d, "p.png")
            plot.plot(d, out)  # matplotlib if present, else the built-in renderer
            with open(out, "rb") as f:
                self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
            # Two runs: a chain of warm starts, the second's steps after the first's last step.
            steps = [float(r["step"]) for r in plot.chain([d, d])[1]]
            self.assertEqual(steps, [100.0, 200.0, 300.0, 400.0])
            self.assertEqual(plot.main([d, d, "-o", os.path.join(d, "c.png")]), 0)
            self.assertTrue(os.path.exists(os.path.join(d, "c.png")))
            self.assertEqual(plot.main([d, os.path.join(d, "missing")]), 1)
            img = np.full((20, 30, 3), 7, np.uint8)
            plot.write_png(os.path.join(d, "q.png"), img)
            self.assertGreater(os.path.getsize(os.path.join(d, "q.png")), 50)


if __name__ == "__main__":
    unittest.main()
