"""Export -> TZA -> tests/unet_reference/unet_reference.py (the independent reference of the C++
`unet`) reproduces the PyTorch model's output within 1e-3 in the PU domain, for unet and
unet_small with 3, 6 and 9 inputs, on an image whose size is no multiple of 16."""
import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from himalaya_train import color, infer, tza, weights  # noqa: E402
from himalaya_train.model import UNet  # noqa: E402

REFERENCE = os.path.join(os.path.dirname(os.path.dirname(HERE)), "tests", "unet_reference", "unet_reference.py")
EXPORT = os.path.join(os.path.dirname(HERE), "export.py")


class ExportTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        torch.set_num_threads(2)
        cls.tmp = tempfile.TemporaryDirectory()
        d = cls.tmp.name
        rng = np.random.default_rng(5)
        cls.h, cls.w = 37, 45
        cls.rgb = (rng.random((cls.h, cls.w, 3)) ** 3 * 8).astype(np.float32)
        cls.alb = rng.random((cls.h, cls.w, 3)).astype(np.float32)
        cls.nrm = (rng.random((cls.h, cls.w, 3)) * 2 - 1).astype(np.float32)
        for n in ("rgb", "alb", "nrm"):
            getattr(cls, n).astype("<f4").tofile(os.path.join(d, n + ".f32"))
        cls.run_reference()

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    CASES = [("unet", 3), ("unet", 6), ("unet", 9), ("unet_small", 3), ("unet_small", 6), ("unet_small", 9)]

    @classmethod
    def run_reference(cls):
        # One interpreter for all cases (importing torch is slow): unet_reference.py --jobs.
        d = cls.tmp.name
        cls.models = {}
        jobs = []
        for variant, ic in cls.CASES:
            torch.manual_seed(ic + (100 if variant == "unet_small" else 0))
            model = UNet(ic, 3, variant)
            with torch.no_grad():  # away from the initialization: non-zero biases, larger weights
                for p in model.parameters():
                    p.add_(torch.randn_like(p) * 0.02)
            path = os.path.join(d, "%s_%d.tza" % (variant, ic))
            weights.state_to_tza(model.state_dict(), path)
            cls.models[(variant, ic)] = (model, path)
            job = "--weights %s --width %d --height %d --color %s --output %s" % (
                path, cls.w, cls.h, os.path.join(d, "rgb.f32"), path + ".out.f32")
            if ic >= 6:
                job += " --albedo " + os.path.join(d, "alb.f32")
            if ic == 9:
                job += " --normal " + os.path.join(d, "nrm.f32")
            jobs.append(job)
        with open(os.path.join(d, "jobs.txt"), "w") as f:
            f.write("\n".join(jobs) + "\n")
        subprocess.run(["/usr/bin/python3", REFERENCE, "--threads", "2", "--jobs", os.path.join(d, "jobs.txt")],
                       check=True)

    def check(self, variant, ic):
        model, path = self.models[(variant, ic)]
        # The file: fp16, layouts oihw / x, state_dict order, version 2.0.
        t = tza.read_tza(path)
        self.assertEqual(list(t), list(model.state_dict()))
        for name, (arr, layout) in t.items():
            self.assertEqual(arr.dtype, np.float16)
            self.assertEqual(layout, "oihw" if arr.ndim == 4 else "x")
        with open(path, "rb") as f:
            self.assertEqual(f.read(4), b"\xd7\x41\x02\x00")

        exported = weights.load_tza_model(path)  # what the file holds (weights rounded to fp16)
        aux = {"albedo": self.alb if ic >= 6 else None, "normal": self.nrm if ic == 9 else None}
        ours, ours_pu, exposure = infer.denoise(exported, self.rgb, **aux)
        ref = np.fromfile(path + ".out.f32", dtype="<f4").reshape(self.h, self.w, 3)
        ref_pu = color.encode_hdr(torch.from_numpy(ref), exposure, clamp_one=False).numpy()
        err = np.abs(ref_pu - ours_pu).max()
        self.assertLess(err, 1e-3, "%s %d: max PU difference %g" % (variant, ic, err))
        self.assertGreater(np.abs(ours_pu).max(), 1e-3, "degenerate all-zero output")
        # The fp32 model itself (before rounding its weights to fp16) is within 1e-3 too.
        _, fp32_pu, _ = infer.denoise(model, self.rgb, **aux)
        err32 = np.abs(fp32_pu - ref_pu).max()
        print("%s %d: |reference - export| %.2e, |reference - fp32 model| %.2e (PU)" % (variant, ic, err, err32))
        self.assertLess(err32, 1e-3)

    def test_unet(self):
        for ic in (3, 6, 9):
            self.check("unet", ic)

    def test_unet_small(self):
        for ic in (3, 6, 9):
            self.check("unet_small", ic)

    def test_random_init_cli(self):
        out = os.path.join(self.tmp.name, "cli.tza")
        subprocess.run([sys.executable, EXPORT, "--random-init", "--model", "unet", "--features", "hdr,alb,nrm",
                        "--seed", "3", "-o", out], check=True, stdout=subprocess.DEVNULL)
        self.assertEqual(os.path.getsize(out), 1841160)  # the size of OIDN's rt_hdr_alb_nrm (§1.4)
        out3 = os.path.join(self.tmp.name, "cli3.tza")
        subprocess.run([sys.executable, EXPORT, "--random-init", "--model", "unet_small", "--features", "hdr",
                        "-o", out3], check=True, stdout=subprocess.DEVNULL)
        self.assertEqual(os.path.getsize(out3), 634568)  # rt_hdr_small


if __name__ == "__main__":
    unittest.main()
