#!/usr/bin/python3
"""CenterPose's symmetric-copy hps targets (train/cpsim_train.py:
symmetric_targets, symmetric_hps_l1) on rendered bottle frames.

Checked against independent facts:
- copy 0 projected from the annotation's pose and intrinsics equals the
  annotation's own keypoints_2d (to 1e-6 grid cells) and, at every centre cell, the
  oracle's dense hps target (symmetric_targets refuses a frame otherwise);
- a bottle's cuboid has a square footprint (dims x = z), so the copies rotated
  by 90, 180 and 270 degrees are the same vertex set as copy 0, permuted, while
  the 30-degree copy is not;
- every cell where the target heatmap exceeds 0.8 maps to an object;
- the loss: a prediction equal to copy k gives 0 under symmetric_hps_l1 but a
  positive plain L1 to the dense target (copy 0) for k not a multiple of 3.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "train"))
import cpsim_train as ct  # noqa: E402


def set_distance(a, b):
    """Max over a's vertices of the distance to the nearest of b's."""
    return float(np.abs(a[:, None, :] - b[None, :, :]).max(-1).min(1).max())


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--cpsim", required=True)
    p.add_argument("--work", required=True)
    a = p.parse_args()
    if os.path.exists(a.work):
        shutil.rmtree(a.work)
    os.makedirs(a.work)
    import torch
    ds = os.path.join(a.work, "ds")
    heads = os.path.join(a.work, "heads")
    n = 4
    subprocess.run([a.cpsim, "render", "--scene", "bottle", "--frames", str(n), "--seed", "5", "--out", ds,
                    "--threads", "2", "--progress", "none"], check=True, stdout=subprocess.DEVNULL)
    subprocess.run([a.cpsim, "infer", "--data", ds, "--heads", "oracle", "--input-size", "192x256",
                    "--dump-heads", heads, "--out", os.path.join(a.work, "pred"), "--threads", "1"],
                   check=True, stdout=subprocess.DEVNULL)
    failures = []

    def check(ok, what):
        print(("ok    " if ok else "FAIL  ") + what)
        if not ok:
            failures.append(what)

    check(ct.frame_rotations(ds, n) == 12, "bottle frames have 12 training rotations")
    lb = ct.letterbox_matrix(600, 800, 192, 256)
    objects = 0
    for i, d in enumerate(ct.frame_dirs(heads, n)):
        path = os.path.join(ds, "frames", "%06d.json" % i)
        hm = np.load(os.path.join(d, "hm.npy"))
        hps = np.load(os.path.join(d, "hps.npy"))
        alts, objmap = ct.symmetric_targets(path, hm, hps, 192, 256, 12)
        with open(path) as f:
            ann = json.load(f)
        for o in ann["objects"]:
            g = ct.rotated_vertex_grids(o, ann["intrinsics"], lb, 1)[0]
            k2 = (np.array(o["keypoints_2d"])[1:] @ lb[:, :2].T + lb[:, 2]) / ct.STRIDE
            check(np.abs(g - k2).max() < 1e-6, "frame %d object %d: copy 0 = keypoints_2d" %
                  (i, o["instance_id"]))
        hmax = hm.max(0)
        check(bool(((hmax > 0.8) == (objmap >= 0)).all()), "frame %d: every footprint cell has an object" % i)
        for slot in range(int(objmap.max()) + 1):
            objects += 1
            c = alts[slot].reshape(12, 8, 2)
            for k in (3, 6, 9):
                check(set_distance(c[k], c[0]) < 1e-3, "frame %d slot %d: copy %d is copy 0's vertex set" %
                      (i, slot, k))
            check(set_distance(c[1], c[0]) > 0.05, "frame %d slot %d: copy 1 is another vertex set" % (i, slot))
            ys, xs = np.nonzero(objmap == slot)
            t = torch.from_numpy(hps[None])
            sym = (torch.from_numpy(alts[None]), torch.from_numpy(objmap[None]).long())
            mask = torch.zeros(1, 1, *objmap.shape)
            mask[0, 0, ys, xs] = 1
            for k in (1, 4):
                pred = t.clone()
                pred[0, :, ys, xs] = torch.from_numpy(alts[slot, k])[:, None]
                l_sym = ct.symmetric_hps_l1(pred, mask, sym).item()
                l_plain = ct.masked_l1(pred, t, mask).item()
                check(l_sym < 1e-6 and l_plain > 0.05,
                      "frame %d slot %d copy %d: symmetric L1 %.2e, plain L1 %.3f" % (i, slot, k, l_sym, l_plain))
    check(objects >= n, "at least one encoded bottle per frame (%d)" % objects)
    if failures:
        print("%d checks failed" % len(failures))
        return 1
    print("all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
