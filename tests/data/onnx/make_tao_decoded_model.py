#!/usr/bin/python3
"""Builds tao_decoded.onnx: a model in the decoded output layout of TAO's CenterPose
exports (the decoder inside the graph; docs/heads.md, "Decoded layout"), whose
outputs are constant rows that are the exact projection of known boxes, and
tao_decoded_truth.json with those boxes. Read by tests/heads/test_tao_decoded.cc.

Run with Debian's python3 (python3-onnx, python3-numpy), no torch needed:
    /usr/bin/python3 tests/data/onnx/make_tao_decoded_model.py
With --annotation FRAME.json --out M.onnx it writes instead a model whose rows are
the exact projection of that cpsim frame's target objects (tests/heads/test_tao_cli.py).
Also writes the refused variants:
    tao_missing_output.onnx  kps_heatmap_mean left out (6 of the 7 outputs)
    tao_misshapen.onnx       obj_scale is [1, 100, 2] instead of [1, 100, 3]

Camera: a 640x480 image, fx = fy = 500, (cx, cy) = (320, 240), pixel centre (0, 0) at (0, 0).
Network input 1x3x512x512, letterbox as CenterNet (centre (W/2, H/2), scale
max(W, H) = 640), output field 128x128: grid = (128 / 640) (pixel - (320, 240)) + 64.
Outputs (K = 100 rows, grid units), each a 1x1 convolution with zero weights of the
globally pooled input whose bias holds the rows, reshaped (the input is consumed):
    bboxes [1,100,4], scores [1,100,1], kps [1,100,16], clses [1,100,1],
    obj_scale [1,100,3], kps_displacement_mean [1,100,16], kps_heatmap_mean [1,100,16]
Rows: 0 and 1 are the two boxes of the truth file (scores 0.9 and 0.6), row 2 a
third box with score 0.2 (below the default keep threshold 0.3), rows 3..99 score
0 at (0, 0). Displacement keypoints are the projected corners (Objectron order,
pipeline/core/cuboid.h); heatmap keypoints are the projected corners plus
(0.5, -0.25) grid cells for vertices 0..4 and -10000 (none) for 5..7; kps is the
heatmap keypoint where there is one, else the displacement keypoint; the box is
the projected centre -+ half the extent of the projected corners; obj_scale is
(w/h, 1, d/h).
"""
import json
import os

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

HERE = os.path.dirname(os.path.abspath(__file__))
W, H, FX, FY, CX, CY = 640, 480, 500.0, 500.0, 320.0, 240.0
K = 100
HEATMAP_OFFSET = np.array([0.5, -0.25])
NAMES = ["bboxes", "scores", "kps", "clses", "obj_scale", "kps_displacement_mean", "kps_heatmap_mean"]


def rotation(yaw_deg, pitch_deg):
    a, b = np.radians(yaw_deg), np.radians(pitch_deg)
    ry = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    rx = np.array([[1, 0, 0], [0, np.cos(b), -np.sin(b)], [0, np.sin(b), np.cos(b)]])
    return rx @ ry


def corners(dims):
    # Objectron order: corner i = 1 + 4 [x>0] + 2 [y>0] + [z>0]; vertex j = i - 1.
    out = []
    for j in range(8):
        sx, sy, sz = (j >> 2) & 1, (j >> 1) & 1, j & 1
        out.append([(sx - 0.5) * dims[0], (sy - 0.5) * dims[1], (sz - 0.5) * dims[2]])
    return np.array(out)


def project(p):
    return np.stack([FX * p[:, 0] / p[:, 2] + CX, FY * p[:, 1] / p[:, 2] + CY], axis=1)


def to_grid(px):
    s = max(W, H)
    return (128.0 / s) * (px - np.array([W / 2.0, H / 2.0])) + 64.0


BOXES = [
    {"score": 0.9, "dims": [0.2, 0.3, 0.25], "yaw_deg": 30.0, "pitch_deg": 20.0, "translation": [0.05, -0.02, 1.2]},
    {"score": 0.6, "dims": [0.3, 0.2, 0.2], "yaw_deg": -40.0, "pitch_deg": 15.0, "translation": [-0.45, 0.1, 1.6]},
    {"score": 0.2, "dims": [0.15, 0.15, 0.15], "yaw_deg": 10.0, "pitch_deg": 25.0, "translation": [0.4, 0.25, 1.4]},
]


def rows():
    out = {n: np.zeros((1, K, c), np.float64) for n, c in
           zip(NAMES, [4, 1, 16, 1, 3, 16, 16])}
    truth = []
    for r, b in enumerate(BOXES):
        rot = rotation(b["yaw_deg"], b["pitch_deg"])
        t = np.array(b["translation"])
        cam = corners(b["dims"]) @ rot.T + t
        px = project(cam)
        centre_px = project(t[None, :])[0]
        g = to_grid(px)
        c = to_grid(centre_px[None, :])[0]
        half = (g.max(axis=0) - g.min(axis=0)) / 2.0
        out["bboxes"][0, r] = [c[0] - half[0], c[1] - half[1], c[0] + half[0], c[1] + half[1]]
        out["scores"][0, r, 0] = b["score"]
        out["kps_displacement_mean"][0, r] = g.reshape(-1)
        hm = g + HEATMAP_OFFSET
        hm[5:] = -10000.0
        out["kps_heatmap_mean"][0, r] = hm.reshape(-1)
        kps = np.where(hm[:, :1] > -10000.0, hm, g)
        out["kps"][0, r] = kps.reshape(-1)
        d = b["dims"]
        out["obj_scale"][0, r] = [d[0] / d[1], 1.0, d[2] / d[1]]
        truth.append({"score": b["score"], "dims": d, "rotation": rot.tolist(), "translation": t.tolist(),
                      "keypoints_2d": px.tolist(), "centre_2d": centre_px.tolist()})
    return out, truth


def build(name, outputs, shapes):
    # pooled = GlobalAveragePool(input) (1, 3, 1, 1); per output a 1x1 convolution with zero
    # weights whose bias holds the rows, reshaped to (1, K, C): OpenCV dnn runs it.
    nodes = [helper.make_node("GlobalAveragePool", ["input"], ["pooled"], name="pooled")]
    inits = []
    outs = []
    for n in outputs:
        arr = shapes.get(n, outputs[n]).astype(np.float32)
        size = arr.size
        inits += [numpy_helper.from_array(np.zeros((size, 3, 1, 1), np.float32), n + "_w"),
                  numpy_helper.from_array(arr.reshape(-1), n + "_b"),
                  numpy_helper.from_array(np.array(arr.shape, np.int64), n + "_shape")]
        nodes.append(helper.make_node("Conv", ["pooled", n + "_w", n + "_b"], [n + "_flat"], name=n + "_flat",
                                      kernel_shape=[1, 1]))
        nodes.append(helper.make_node("Reshape", [n + "_flat", n + "_shape"], [n], name=n))
        outs.append(helper.make_tensor_value_info(n, TensorProto.FLOAT, list(arr.shape)))
    graph = helper.make_graph(nodes, name,
                              [helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, 512, 512])],
                              outs, inits)
    model = helper.make_model(graph, producer_name="cpsim tests/data/onnx/make_tao_decoded_model.py",
                              opset_imports=[helper.make_opsetid("", 11)])
    model.ir_version = 7
    onnx.checker.check_model(model)
    onnx.save(model, os.path.join(HERE, name + ".onnx"))


def rows_from_annotation(path):
    """Rows that are the exact projection of a cpsim frame annotation's target objects."""
    with open(path) as f:
        a = json.load(f)
    w, h = a["image"]["width"], a["image"]["height"]
    s = max(w, h)
    grid = lambda px: (128.0 / s) * (np.asarray(px, np.float64) - np.array([w / 2.0, h / 2.0])) + 64.0
    out = {n: np.zeros((1, K, c), np.float64) for n, c in zip(NAMES, [4, 1, 16, 1, 3, 16, 16])}
    targets = [o for o in a["objects"] if o["is_target"]]
    for r, o in enumerate(targets[:K]):
        g = grid(o["keypoints_2d"][1:])
        c = grid(o["keypoints_2d"][0])
        half = (g.max(axis=0) - g.min(axis=0)) / 2.0
        out["bboxes"][0, r] = [c[0] - half[0], c[1] - half[1], c[0] + half[0], c[1] + half[1]]
        out["scores"][0, r, 0] = 0.9 - 0.01 * r
        out["kps"][0, r] = g.reshape(-1)
        out["kps_displacement_mean"][0, r] = g.reshape(-1)
        out["kps_heatmap_mean"][0, r] = g.reshape(-1)
        out["obj_scale"][0, r] = o["relative_dims"]
    return out


if __name__ == "__main__":
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--annotation", help="instead: write --out from a cpsim frame annotation's target objects "
                    "(displacement = heatmap = kps = the projected corners, score 0.9 - 0.01 row)")
    ap.add_argument("--out", help="with --annotation: the .onnx file to write")
    args = ap.parse_args()
    if args.annotation:
        HERE = os.path.dirname(os.path.abspath(args.out))
        build(os.path.splitext(os.path.basename(args.out))[0], rows_from_annotation(args.annotation), {})
        raise SystemExit(0)

out, truth = rows()
build("tao_decoded", out, {})
build("tao_missing_output", {n: out[n] for n in NAMES if n != "kps_heatmap_mean"}, {})
build("tao_misshapen", out, {"obj_scale": out["obj_scale"][:, :, :2]})
with open(os.path.join(HERE, "tao_decoded_truth.json"), "w") as f:
    json.dump({"about": "boxes of tao_decoded.onnx (make_tao_decoded_model.py): camera frame (OpenCV), metres; "
                        "keypoints_2d = the 8 projected corners in Objectron order (vertex 0..7), image pixels",
               "image": [W, H], "intrinsics": {"fx": FX, "fy": FY, "cx": CX, "cy": CY},
               "heatmap_offset_grid": HEATMAP_OFFSET.tolist(), "boxes": truth}, f, indent=1)
    f.write("\n")
