#!/usr/bin/python3
"""`cpsim infer --heads onnx:` on a model in TAO's decoded layout, end to end.

Renders two frames of a built-in scene, writes for each a model whose constant
rows are the exact projection of that frame's target objects
(tests/data/onnx/make_tao_decoded_model.py --annotation), runs `cpsim infer`
with it (Displacement, predicted dims, ground-truth height for the scale) and
checks that the predictions recover the annotation: the 8 keypoints in image
pixels, the relative dims, the rotation and the translation.

usage: test_tao_cli.py --cpsim BUILD/cpsim --work DIR
"""
import argparse
import json
import os
import shutil
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
GENERATOR = os.path.join(HERE, "..", "data", "onnx", "make_tao_decoded_model.py")


def quat_matrix(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cpsim", required=True)
    ap.add_argument("--work", required=True)
    args = ap.parse_args()
    args.cpsim = os.path.abspath(args.cpsim)
    shutil.rmtree(args.work, ignore_errors=True)
    os.makedirs(args.work)
    run = lambda cmd: subprocess.run(cmd, cwd=args.work, check=True, stdout=subprocess.DEVNULL)
    run([args.cpsim, "render", "--scene", "cereal_box", "--frames", "2", "--out", "ds", "--progress", "none"])
    bad = []
    checked = 0
    for frame in (0, 1):
        ann_path = os.path.join(args.work, "ds", "frames", "%06d.json" % frame)
        ann = json.load(open(ann_path))
        targets = [o for o in ann["objects"] if o["is_target"]]
        model = os.path.join(args.work, "m%d.onnx" % frame)
        subprocess.run([sys.executable, GENERATOR, "--annotation", ann_path, "--out", model], check=True)
        # The rows are constant, so every frame gets them: only this frame's predictions are compared.
        run([args.cpsim, "infer", "--data", "ds", "--heads", "onnx:" + model, "--strategy", "displacement",
             "--scale", "gt", "--out", "pred%d" % frame])
        lines = open(os.path.join(args.work, "pred%d" % frame, "predictions.jsonl")).read().splitlines()
        pred = [p for p in map(json.loads, lines) if p["frame_index"] == frame][0]
        if len(pred["objects"]) != len(targets):
            bad.append("frame %d: %d predictions for %d targets" % (frame, len(pred["objects"]), len(targets)))
            continue
        for p, t in zip(pred["objects"], targets):
            kp = np.array(p["kps_displacement_mean"])
            want = np.array(t["keypoints_2d"][1:])
            err_px = np.abs(kp - want).max()
            r = quat_matrix(p["cam_from_object"]["quaternion_xyzw"])
            r_true = quat_matrix(t["cam_from_object"]["quaternion_xyzw"])
            err_r = np.abs(r - r_true).max()
            err_t = np.abs(np.array(p["cam_from_object"]["translation"]) -
                           np.array(t["cam_from_object"]["translation"])).max()
            err_dims = np.abs(np.array(p["obj_scale"]) - np.array(t["relative_dims"])).max()
            print("frame %d: keypoints %.2e px, rotation %.2e, translation %.2e m, relative dims %.2e"
                  % (frame, err_px, err_r, err_t, err_dims))
            # float32 grid rows: about 1e-4 px; PnP on them: well under 1e-3.
            if not (err_px < 1e-2 and err_r < 1e-3 and err_t < 1e-3 and err_dims < 1e-5 and p["pose_status"] == "ok"):
                bad.append("frame %d: not recovered (%s)" % (frame, p["pose_status"]))
            checked += 1
    if checked == 0:
        bad.append("no target object was checked")
    for b in bad:
        print("FAIL:", b)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
