#!/usr/bin/python3
"""A committed model runs in OpenCV dnn (what `cpsim infer --heads onnx:` uses)
with the heads PyTorch computed at export time, to 1e-4.

Usage: test_model_parity.py MODEL.onnx REFERENCE_DIR
REFERENCE_DIR holds input_0.png, input_1.png (network inputs: letterboxed 8-bit
BGR at the model's input size) and torch_0.npz, torch_1.npz (PyTorch's raw
heads on them), written by `cpsim_train.py export --reference DIR`. The input
is normalised by train/cpsim_train.py's normalise_uint8_bgr, the pre-processing
Train.PreprocessingMatchesCpsim checks against cpsim's.
"""
import os
import sys

import cv2
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "train"))
import cpsim_train as ct  # noqa: E402

TOL = 1e-4


def main():
    model, ref = sys.argv[1], sys.argv[2]
    net = cv2.dnn.readNetFromONNX(model)
    net.setPreferableBackend(cv2.dnn.DNN_BACKEND_OPENCV)
    net.setPreferableTarget(cv2.dnn.DNN_TARGET_CPU)
    bad = 0
    for k in range(2):
        img = cv2.imread(os.path.join(ref, "input_%d.png" % k), cv2.IMREAD_COLOR)
        want = np.load(os.path.join(ref, "torch_%d.npz" % k))
        net.setInput(ct.normalise_uint8_bgr(img)[None])
        got = net.forward(ct.HEADS)
        for h, g in zip(ct.HEADS, got):
            d = float(np.abs(g[0] - want[h]).max())
            scale = float(np.abs(want[h]).max())
            ok = d <= TOL and g[0].shape == want[h].shape
            bad += not ok
            print("input %d head %-9s shape %s max |dnn - torch| %.2e (values up to %.3g) %s" %
                  (k, h, g[0].shape, d, scale, "ok" if ok else "FAIL"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
