#!/usr/bin/python3
"""The training pre-processing (train/cpsim_train.py: letterbox_bgr +
normalise_uint8_bgr) equals what cpsim's ONNX source feeds a model.

cpsim runs tests/data/onnx/letterbox_probe.onnx on rendered frames and dumps
its heads: that model's `scale` head is the 4x4 average pool of the normalised
network input (B, G, R) and its `hm` the sigmoid of the pooled channel sum
(tests/data/onnx/make_probe_models.py). The Python input, pooled the same way,
must match both to float rounding, for an exact fit (192x256 on a 600x800
frame), a letterbox with side borders (256x256) and one with a fractional
border (160x224). Controls: the same input in RGB order, or shifted by half a
pixel, is far off, so the comparison can fail.
"""
import argparse
import os
import shutil
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "train"))
import cpsim_train as ct  # noqa: E402

PROBE = os.path.join(HERE, "..", "data", "onnx", "letterbox_probe.onnx")


def pool4(x):
    c, h, w = x.shape
    return x.reshape(c, h // 4, 4, w // 4, 4).mean(axis=(2, 4))


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--cpsim", required=True)
    p.add_argument("--work", required=True)
    a = p.parse_args()
    if os.path.exists(a.work):
        shutil.rmtree(a.work)
    os.makedirs(a.work)
    ds = os.path.join(a.work, "ds")
    subprocess.run([a.cpsim, "render", "--scene", "mug", "--frames", "2", "--seed", "5", "--out", ds,
                    "--threads", "2", "--progress", "none"], check=True, stdout=subprocess.DEVNULL)
    import cv2
    failures = 0
    for w, h in [(192, 256), (256, 256), (160, 224)]:
        dump = os.path.join(a.work, "heads-%dx%d" % (w, h))
        subprocess.run([a.cpsim, "infer", "--data", ds, "--heads", "onnx:" + PROBE, "--input-size",
                        "%dx%d" % (w, h), "--dump-heads", dump, "--out", os.path.join(a.work, "pred"),
                        "--force", "--threads", "1"], check=True, stdout=subprocess.DEVNULL)
        for i, d in enumerate(ct.frame_dirs(dump, 2)):
            png = os.path.join(ds, "frames", "%06d.png" % i)
            img, _ = ct.letterbox_bgr(png, w, h)
            x = ct.normalise_uint8_bgr(img)
            pooled = pool4(x)
            scale = np.load(os.path.join(d, "scale.npy"))
            hm = np.load(os.path.join(d, "hm.npy"))
            err_scale = float(np.abs(pooled - scale).max())
            err_hm = float(np.abs(1 / (1 + np.exp(-pooled.sum(0, keepdims=True))) - hm).max())
            # Controls: RGB order; the image shifted by half a pixel.
            rgb = pool4(ct.normalise_uint8_bgr(img[:, :, ::-1]))
            raw = cv2.imread(png, cv2.IMREAD_COLOR)
            m = ct.letterbox_matrix(raw.shape[1], raw.shape[0], w, h)
            m[:, 2] += 0.5
            shifted = cv2.warpAffine(raw, m, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
            err_rgb = float(np.abs(rgb - scale).max())
            err_shift = float(np.abs(pool4(ct.normalise_uint8_bgr(shifted)) - scale).max())
            ok = err_scale < 1e-5 and err_hm < 1e-5 and err_rgb > 0.05 and err_shift > 0.05
            failures += not ok
            print("%dx%d frame %d: |python - cpsim| scale %.2e hm %.2e (< 1e-5); controls: RGB %.3f, "
                  "half-pixel shift %.3f (> 0.05) %s" % (w, h, i, err_scale, err_hm, err_rgb, err_shift,
                                                         "ok" if ok else "FAIL"))
    if failures:
        print("test_preprocess: %d comparisons failed" % failures)
        return 1
    shutil.rmtree(a.work)
    return 0


if __name__ == "__main__":
    sys.exit(main())
