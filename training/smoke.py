#!/usr/bin/env python3
"""End-to-end smoke run of the toolkit on whatever device torch has (meant for the first minutes
on a GPU machine): synthetic dataset -> check -> preprocess -> train a piece -> resume to the end ->
export -> evaluate, then a throughput measurement of unet and unet_small. Prints steps/s; exits
non-zero at the first failing step.

    python3 training/smoke.py OUT_DIR [--size 256] [--scenes 24] [--batch 16] [--bench-steps 200] [--compile]

Everything goes under OUT_DIR (the synthetic images are not for real training)."""
import argparse
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def run(args, **kw):
    print("\n$ " + " ".join(args), flush=True)
    t0 = time.time()
    r = subprocess.run(args, **kw)
    print("[%.1f s, exit %d]" % (time.time() - t0, r.returncode), flush=True)
    if r.returncode != 0:
        sys.exit("smoke: step failed: %s" % " ".join(args))
    return r


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out")
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--scenes", type=int, default=24)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--bench-steps", type=int, default=200)
    ap.add_argument("--compile", action="store_true", help="also measure with torch.compile")
    ap.add_argument("--jobs", type=int, default=4)
    a = ap.parse_args()
    py = sys.executable
    data, cache, results = (os.path.join(a.out, d) for d in ("data", "cache", "results"))
    crop = min(256, a.size // 16 * 16)
    run([py, os.path.join(HERE, "make_synthetic.py"), data, "--train", str(a.scenes), "--valid", "4",
         "--size", str(a.size), "--spp", "1,4,16,64"])
    run([py, os.path.join(HERE, "check_dataset.py"), data, "--quiet"])
    run([py, os.path.join(HERE, "preprocess.py"), data, cache, "--jobs", str(a.jobs)])
    common = [py, os.path.join(HERE, "train.py"), "--data", cache, "--results-dir", results,
              "--batch", str(a.batch), "--crop", str(crop), "--log-every", "25"]
    run(common + ["--name", "smoke9", "--features", "hdr,alb,nrm", "--steps", "120", "--stop-after", "60",
                  "--valid-at-start"])
    run([py, os.path.join(HERE, "train.py"), "--resume", os.path.join(results, "smoke9")])
    tza = os.path.join(a.out, "smoke9.tza")
    run([py, os.path.join(HERE, "export.py"), "--checkpoint", os.path.join(results, "smoke9"), "-o", tza])
    run([py, os.path.join(HERE, "evaluate.py"), "--weights", tza, "--data", data, "--spp", "0004,0064"])
    run([py, os.path.join(HERE, "plot.py"), os.path.join(results, "smoke9")])
    # Throughput: no validation, a time limit as a guard.
    for model in ("unet", "unet_small"):
        for compiled in ([False, True] if a.compile else [False]):
            name = "bench_%s%s" % (model, "_compiled" if compiled else "")
            run(common + ["--name", name, "--model", model, "--valid", "none", "--steps", str(a.bench_steps),
                          "--log-every", str(max(1, a.bench_steps // 4)), "--time-limit", "400",
                          "--checkpoint-every", "100000"] + (["--compile"] if compiled else []))
    print("\nsmoke: all steps passed; the 'steps/s' lines above are the throughput "
          "(the first interval includes warm-up%s)" % (" and compilation" if a.compile else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
