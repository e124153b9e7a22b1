#!/usr/bin/python3
"""Train a CenterPose network on cpsim's images (CPU, Debian's python3-torch).

Subcommands (docs/training.md):
  data      render the recipe's datasets with `cpsim render`, dump the oracle
            training targets with `cpsim infer --heads oracle --dump-heads`, and
            pack letterboxed images + targets into WORK/cache/
  train     train from WORK/cache/ (resumable: --resume continues from the
            latest checkpoint); logs the loss per head and images/s to stdout,
            WORK/train_log.jsonl and WORK/train_log.csv
  export    write a checkpoint as an ONNX model (opset 11) for OpenCV dnn and
            check OpenCV dnn's outputs against PyTorch's
  evaluate  run `cpsim infer --heads onnx:MODEL` and `cpsim eval` on the
            recipe's held-out dataset and print the metrics
  preprocess  write the network input of one frame as .npy (the test compares
            it with what cpsim's ONNX source feeds a model)

Every subcommand takes --recipe FILE (train/recipes/*.json) and --work DIR;
--quick applies the recipe's "quick" overrides (a tiny run for CI).
Run with Debian's interpreter: /usr/bin/python3 train/cpsim_train.py ...
"""
import argparse
import copy
import csv
import glob
import hashlib
import json
import math
import os
import shutil
import subprocess
import sys
import time

import numpy as np

HEADS = ["hm", "wh", "hps", "reg", "hm_hp", "hp_offset", "scale"]
# Channels per head (hm: one per class; the recipes use one class).
HEAD_CHANNELS = {"hm": 1, "wh": 2, "hps": 16, "reg": 2, "hm_hp": 8, "hp_offset": 2, "scale": 3}
# CenterPose's (CenterNet's) input normalisation, per channel B, G, R of v/255
# (pipeline/heads/onnx_model.h: OnnxModelOptions::mean / std).
MEAN_BGR = np.array([0.408, 0.447, 0.470], np.float32)
STD_BGR = np.array([0.289, 0.274, 0.278], np.float32)
STRIDE = 4
RECIPE_FORMAT = "cpsim-train-recipe"


class RecipeError(Exception):
    pass


def fail(msg):
    """Bad input: one line on stderr, exit status 2."""
    print("cpsim_train: " + msg, file=sys.stderr)
    sys.exit(2)


# ----------------------------------------------------------------------------
# Recipe


RECIPE_KEYS = {
    "format": str, "version": int, "category": str, "scene": str, "seed": int, "threads": int,
    "train_data": dict, "val_data": dict, "input": dict, "model": dict, "steps": int, "batch": int,
    "lr": dict, "loss_weights": dict, "regression_mask": str, "augment": dict, "log_every": int,
    "checkpoint_every": int, "val_every": int, "quick": dict, "comment": str,
}
SUB_KEYS = {
    "train_data": {"seeds": list, "frames": int, "spp": int},
    "val_data": {"seed": int, "frames": int, "spp": int},
    "input": {"width": int, "height": int},
    "model": {"widths": list, "head_conv": int},
    "lr": {"base": float, "schedule": str, "warmup_steps": int, "final_fraction": float},
    "loss_weights": {h: float for h in HEADS},
    "augment": {"brightness": float, "contrast": float, "saturation": float, "lighting": float},
}


def _merge(base, over):
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _check_type(path, key, value, want):
    if want is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if want is int and isinstance(value, bool):
        raise RecipeError("%s: key '%s': expected an integer, got %r" % (path, key, value))
    if not isinstance(value, want):
        raise RecipeError("%s: key '%s': expected %s, got %r" % (path, key, want.__name__, value))
    return value


def load_recipe(path, quick=False):
    """Reads and validates a recipe; every problem names the file and key."""
    try:
        with open(path) as f:
            raw = json.load(f)
    except OSError as e:
        raise RecipeError("%s: cannot read (%s)" % (path, e.strerror))
    except json.JSONDecodeError as e:
        raise RecipeError("%s: line %d: expected valid JSON (%s)" % (path, e.lineno, e.msg))
    if not isinstance(raw, dict):
        raise RecipeError("%s: expected a JSON object" % path)
    r = _merge(raw, raw.get("quick", {})) if quick else raw
    for k in r:
        if k not in RECIPE_KEYS:
            raise RecipeError("%s: key '%s': expected a known key (%s)" % (path, k, ", ".join(RECIPE_KEYS)))
    for k, t in RECIPE_KEYS.items():
        if k in ("quick", "comment"):
            if k in r:
                _check_type(path, k, r[k], t)
            continue
        if k not in r:
            raise RecipeError("%s: key '%s': missing" % (path, k))
        r[k] = _check_type(path, k, r[k], t)
        if k in SUB_KEYS:
            for sk in r[k]:
                if sk not in SUB_KEYS[k]:
                    raise RecipeError("%s: key '%s.%s': expected a known key (%s)" %
                                      (path, k, sk, ", ".join(SUB_KEYS[k])))
            for sk, st in SUB_KEYS[k].items():
                if sk not in r[k]:
                    raise RecipeError("%s: key '%s.%s': missing" % (path, k, sk))
                r[k][sk] = _check_type(path, k + "." + sk, r[k][sk], st)
    if r["format"] != RECIPE_FORMAT:
        raise RecipeError("%s: key 'format': expected \"%s\", got %r" % (path, RECIPE_FORMAT, r["format"]))
    if r["version"] != 1:
        raise RecipeError("%s: key 'version': expected 1, got %r" % (path, r["version"]))

    def positive(key, v, lo=1, hi=10 ** 9):
        if not (lo <= v <= hi):
            raise RecipeError("%s: key '%s': expected a value in [%s, %s], got %r" % (path, key, lo, hi, v))

    for side in ("width", "height"):
        v = r["input"][side]
        if v < 32 or v > 8192 or v % 32:
            raise RecipeError("%s: key 'input.%s': expected a positive multiple of 32 up to 8192, got %r" %
                              (path, side, v))
    seeds = r["train_data"]["seeds"]
    if not seeds or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds):
        raise RecipeError("%s: key 'train_data.seeds': expected a non-empty list of non-negative integers" % path)
    if len(set(seeds)) != len(seeds):
        raise RecipeError("%s: key 'train_data.seeds': expected distinct seeds" % path)
    if r["val_data"]["seed"] in seeds:
        raise RecipeError("%s: key 'val_data.seed': expected a seed disjoint from train_data.seeds, got %d" %
                          (path, r["val_data"]["seed"]))
    positive("train_data.frames", r["train_data"]["frames"])
    positive("train_data.spp", r["train_data"]["spp"], 1, 1024)
    positive("val_data.frames", r["val_data"]["frames"])
    positive("val_data.spp", r["val_data"]["spp"], 1, 1024)
    widths = r["model"]["widths"]
    if len(widths) != 5 or not all(isinstance(w, int) and not isinstance(w, bool) and 4 <= w <= 1024
                                   for w in widths):
        raise RecipeError("%s: key 'model.widths': expected 5 integers in [4, 1024] (strides 2, 4, 8, 16, 32)" %
                          path)
    positive("model.head_conv", r["model"]["head_conv"], 4, 1024)
    positive("steps", r["steps"])
    positive("batch", r["batch"], 1, 4096)
    positive("threads", r["threads"], 1, 1024)
    positive("seed", r["seed"], 0, 2 ** 31 - 1)
    positive("log_every", r["log_every"])
    positive("checkpoint_every", r["checkpoint_every"])
    positive("val_every", r["val_every"])
    if r["lr"]["schedule"] not in ("cosine", "constant"):
        raise RecipeError("%s: key 'lr.schedule': expected 'cosine' or 'constant', got %r" %
                          (path, r["lr"]["schedule"]))
    if not (0 < r["lr"]["base"] < 1):
        raise RecipeError("%s: key 'lr.base': expected a value in (0, 1), got %r" % (path, r["lr"]["base"]))
    if not (0 <= r["lr"]["final_fraction"] <= 1):
        raise RecipeError("%s: key 'lr.final_fraction': expected a value in [0, 1]" % path)
    positive("lr.warmup_steps", r["lr"]["warmup_steps"], 0)
    for h in HEADS:
        if not (r["loss_weights"][h] >= 0 and math.isfinite(r["loss_weights"][h])):
            raise RecipeError("%s: key 'loss_weights.%s': expected a finite value >= 0" % (path, h))
    if r["regression_mask"] not in ("centre", "footprint"):
        raise RecipeError("%s: key 'regression_mask': expected 'centre' or 'footprint', got %r" %
                          (path, r["regression_mask"]))
    for k, v in r["augment"].items():
        if not (0 <= v < 1):
            raise RecipeError("%s: key 'augment.%s': expected a value in [0, 1), got %r" % (path, k, v))
    return r


def data_digest(r):
    """What the packed data depends on (the cache is reused across training settings)."""
    keep = {k: r[k] for k in ("category", "scene", "train_data", "val_data", "input")}
    return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:16]


def recipe_digest(r):
    keep = {k: v for k, v in r.items() if k not in ("quick", "comment", "log_every", "checkpoint_every",
                                                     "val_every", "threads")}
    return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:16]


# ----------------------------------------------------------------------------
# Pre-processing: exactly what cpsim's ONNX source does (pipeline/heads/onnx_model.cc,
# pipeline/heads/letterbox.cc): cv::imread (8-bit BGR), cv::warpAffine with
# LetterboxTransform::ImageToInputMatrix, INTER_LINEAR, BORDER_CONSTANT 0; then
# (v/255 - mean)/std per channel in B, G, R order, NCHW float32.


def letterbox_matrix(image_w, image_h, input_w, input_h):
    s = min(input_w / image_w, input_h / image_h)
    return np.array([[s, 0.0, 0.5 * input_w - s * 0.5 * image_w],
                     [0.0, s, 0.5 * input_h - s * 0.5 * image_h]], np.float64)


def letterbox_bgr(path, input_w, input_h):
    import cv2
    img = cv2.imread(path, cv2.IMREAD_COLOR)
    if img is None:
        raise RecipeError("%s: expected a readable image" % path)
    m = letterbox_matrix(img.shape[1], img.shape[0], input_w, input_h)
    warped = cv2.warpAffine(img, m, (input_w, input_h), flags=cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0))
    return warped, (img.shape[1], img.shape[0])


def normalise_uint8_bgr(hwc):
    """(H, W, 3) uint8 BGR -> (3, H, W) float32, as cpsim feeds a model."""
    x = hwc.astype(np.float32) / np.float32(255.0)
    x = (x - MEAN_BGR) / STD_BGR
    return np.ascontiguousarray(x.transpose(2, 0, 1))


# ----------------------------------------------------------------------------
# data


def run_cmd(cmd, log):
    log.write("$ " + " ".join(cmd) + "\n")
    log.flush()
    t0 = time.time()
    p = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT)
    if p.returncode != 0:
        fail("command failed (exit %d, see %s): %s" % (p.returncode, log.name, " ".join(cmd)))
    return time.time() - t0


def scene_text(cpsim, scene, spp):
    """The scene file with only render.samples_per_pixel replaced."""
    if os.path.isfile(scene):
        with open(scene) as f:
            text = f.read()
    else:
        p = subprocess.run([cpsim, "scenes", "--show", scene], capture_output=True, text=True)
        if p.returncode != 0:
            fail("recipe key 'scene': cpsim scenes --show %s failed: %s" % (scene, p.stderr.strip()))
        text = p.stdout
    lines = text.splitlines()
    hits = [i for i, ln in enumerate(lines) if ln.strip().startswith("samples_per_pixel:")]
    if len(hits) != 1:
        fail("recipe key 'scene': expected one 'samples_per_pixel:' line in scene %s, found %d" %
             (scene, len(hits)))
    i = hits[0]
    indent = lines[i][:len(lines[i]) - len(lines[i].lstrip())]
    lines[i] = "%ssamples_per_pixel: %d" % (indent, spp)
    return "\n".join(lines) + "\n"


def frame_dirs(heads_root, n):
    out = []
    for i in range(n):
        name = "%06d" % i
        c = glob.glob(os.path.join(heads_root, "*", name, "hm.npy")) + \
            glob.glob(os.path.join(heads_root, name, "hm.npy"))
        if len(c) != 1:
            fail("%s: expected one head folder for frame %s, found %d" % (heads_root, name, len(c)))
        out.append(os.path.dirname(c[0]))
    return out


# Symmetric categories (CenterPose's training rule): an object whose annotation
# has symmetry.training_rotations R > 1 (bottle and cup: 12) gets R copies of its
# cuboid rotated about the object's y axis by 2 pi k / R; the hps loss at its
# cells takes the minimum over the copies. The copies are computed here from the
# annotation (the object's pose, the intrinsics) and matched to the oracle's
# centre cells, whose hps target must equal copy 0 (checked to 1e-3 grid cells).
SYM_MAX_OBJECTS = 16


def quat_xyzw_to_matrix(q):
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def rotated_vertex_grids(obj, intr, lb, rotations):
    """(rotations, 8, 2): the 8 cuboid vertices of the object rotated about its y
    axis by 2 pi k / rotations, projected (pinhole, camera frame x right, y down,
    z forward) and mapped to output-grid units (letterbox, then / stride)."""
    rot = quat_xyzw_to_matrix(obj["cam_from_object"]["quaternion_xyzw"])
    t = np.array(obj["cam_from_object"]["translation"], np.float64)
    verts_cam = np.array(obj["keypoints_3d"], np.float64)[1:]
    verts_obj = (verts_cam - t) @ rot  # R^T (X - t), row vectors
    out = np.zeros((rotations, 8, 2))
    for k in range(rotations):
        a = 2.0 * math.pi * k / rotations
        ry = np.array([[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0], [-math.sin(a), 0.0, math.cos(a)]])
        xc = (verts_obj @ ry.T) @ rot.T + t
        u = intr["fx"] * xc[:, 0] / xc[:, 2] + intr["cx"]
        v = intr["fy"] * xc[:, 1] / xc[:, 2] + intr["cy"]
        px = np.stack([u, v], 1)
        out[k] = (px @ lb[:, :2].T + lb[:, 2]) / STRIDE
    return out


def symmetric_targets(annotation_path, hm, hps, input_w, input_h, rotations):
    """For one frame: alts (SYM_MAX_OBJECTS, rotations, 16) float32, the hps target
    of each copy at the object's centre cell, and objmap (gh, gw) int8, the slot
    of the object whose target a cell holds (-1: none), for every cell where the
    target heatmap exceeds 0.8 (the oracle copies the centre cell's values there)."""
    with open(annotation_path) as f:
        a = json.load(f)
    intr = a["intrinsics"]
    lb = letterbox_matrix(a["image"]["width"], a["image"]["height"], input_w, input_h)
    hmax = hm.max(0)
    alts = np.zeros((SYM_MAX_OBJECTS, rotations, 16), np.float32)
    objmap = np.full(hmax.shape, -1, np.int8)
    grids = []
    for o in a["objects"]:
        r = int(o["symmetry"]["training_rotations"])
        g = rotated_vertex_grids(o, intr, lb, r if r > 1 else 1)
        if r <= 1:
            g = np.repeat(g, rotations, 0)
        elif rotations % r != 0 and r != rotations:
            fail("%s: expected training_rotations dividing %d, got %d" % (annotation_path, rotations, r))
        elif r != rotations:
            g = np.concatenate([g] * (rotations // r), 0)
        grids.append(g)
    centres = []
    ys, xs = np.nonzero(hmax == 1.0)
    for y, x in zip(ys, xs):
        v = hps[:, y, x].reshape(8, 2)
        errs = [np.abs(v - (g[0] - np.array([x, y]))).max() for g in grids]
        j = int(np.argmin(errs)) if errs else -1
        if j < 0 or errs[j] > 1e-3:
            fail("%s: expected an object whose vertices match the oracle's hps target at cell (%d, %d) "
                 "(best error %s grid cells)" % (annotation_path, x, y, min(errs) if errs else "none"))
        slot = len(centres)
        if slot >= SYM_MAX_OBJECTS:
            fail("%s: expected at most %d encoded objects" % (annotation_path, SYM_MAX_OBJECTS))
        alts[slot] = (grids[j] - np.array([x, y])).reshape(rotations, 16)
        centres.append((x, y, hps[:, y, x].copy()))
        objmap[y, x] = slot
    ys, xs = np.nonzero((hmax > 0.8) & (objmap < 0))
    for y, x in zip(ys, xs):
        v = hps[:, y, x]
        for slot, (_, _, cv) in enumerate(centres):
            if np.array_equal(v, cv):
                objmap[y, x] = slot
                break
        else:
            fail("%s: expected the hps target at cell (%d, %d) to copy a centre cell's" % (annotation_path, x, y))
    return alts, objmap


def frame_rotations(dataset, n):
    """The largest symmetry.training_rotations over the dataset's objects."""
    best = 1
    for i in range(n):
        with open(os.path.join(dataset, "frames", "%06d.json" % i)) as f:
            for o in json.load(f)["objects"]:
                best = max(best, int(o["symmetry"]["training_rotations"]))
    return best


def pack(dataset, heads_root, n, input_w, input_h, out_prefix):
    """Letterboxed uint8 images (N, 3, H, W) and targets (N, 34, H/4, W/4)."""
    gw, gh = input_w // STRIDE, input_h // STRIDE
    nch = sum(HEAD_CHANNELS.values())
    images = np.lib.format.open_memmap(out_prefix + ".images.tmp.npy", "w+", np.uint8, (n, 3, input_h, input_w))
    targets = np.lib.format.open_memmap(out_prefix + ".targets.tmp.npy", "w+", np.float32, (n, nch, gh, gw))
    rotations = frame_rotations(dataset, n)
    if rotations > 1:
        sym_alts = np.zeros((n, SYM_MAX_OBJECTS, rotations, 16), np.float32)
        sym_map = np.full((n, gh, gw), -1, np.int8)
    for i, d in enumerate(frame_dirs(heads_root, n)):
        with open(os.path.join(d, "transform.json")) as f:
            tr = json.load(f)
        img, (iw, ih) = letterbox_bgr(os.path.join(dataset, "frames", "%06d.png" % i), input_w, input_h)
        want = {"image_width": iw, "image_height": ih, "input_width": input_w, "input_height": input_h,
                "mode": "letterbox"}
        for k, v in want.items():
            if tr.get(k) != v:
                fail("%s: key '%s': expected %r (the training pre-processing), got %r" %
                     (os.path.join(d, "transform.json"), k, v, tr.get(k)))
        images[i] = img.transpose(2, 0, 1)
        c = 0
        for h in HEADS:
            a = np.load(os.path.join(d, h + ".npy"))
            if a.shape != (HEAD_CHANNELS[h], gh, gw) or a.dtype != np.float32:
                fail("%s: expected float32 %r, got %s %r" % (os.path.join(d, h + ".npy"),
                                                            (HEAD_CHANNELS[h], gh, gw), a.dtype, a.shape))
            targets[i, c:c + a.shape[0]] = a
            c += a.shape[0]
        if rotations > 1:
            t = split_targets(targets[i:i + 1])
            sym_alts[i], sym_map[i] = symmetric_targets(
                os.path.join(dataset, "frames", "%06d.json" % i), t["hm"][0], t["hps"][0], input_w, input_h, rotations)
    images.flush()
    targets.flush()
    del images, targets
    if rotations > 1:
        np.save(out_prefix + ".symalts.tmp.npy", sym_alts)
        np.save(out_prefix + ".symmap.tmp.npy", sym_map)
        os.replace(out_prefix + ".symalts.tmp.npy", out_prefix + ".symalts.npy")
        os.replace(out_prefix + ".symmap.tmp.npy", out_prefix + ".symmap.npy")
    os.replace(out_prefix + ".images.tmp.npy", out_prefix + ".images.npy")
    os.replace(out_prefix + ".targets.tmp.npy", out_prefix + ".targets.npy")


def cmd_data(args, r):
    work = args.work
    os.makedirs(os.path.join(work, "cache"), exist_ok=True)
    log = open(os.path.join(work, "data.log"), "a")
    w, h = r["input"]["width"], r["input"]["height"]
    size = "%dx%d" % (w, h)
    threads = str(r["threads"])
    sets = [("train-%d" % s, s, r["train_data"]["frames"], r["train_data"]["spp"]) for s in r["train_data"]["seeds"]]
    sets.append(("val-%d" % r["val_data"]["seed"], r["val_data"]["seed"], r["val_data"]["frames"],
                 r["val_data"]["spp"]))
    os.makedirs(os.path.join(work, "scenes"), exist_ok=True)
    for name, seed, frames, spp in sets:
        prefix = os.path.join(work, "cache", name)
        if os.path.exists(prefix + ".targets.npy") and os.path.exists(prefix + ".images.npy"):
            print("data: %s cached" % name, flush=True)
            continue
        scene_file = os.path.join(work, "scenes", "%s-spp%d.yaml" % (r["category"], spp))
        with open(scene_file, "w") as f:
            f.write(scene_text(args.cpsim, r["scene"], spp))
        ds = os.path.join(work, "data", name)
        heads = os.path.join(work, "heads", name)
        pred = os.path.join(work, "pred-oracle", name)
        t_render = run_cmd([args.cpsim, "render", "--scene", scene_file, "--frames", str(frames), "--seed", str(seed),
                            "--out", ds, "--threads", threads, "--progress", "none", "--resume"], log)
        if os.path.exists(heads):
            shutil.rmtree(heads)
        t_dump = run_cmd([args.cpsim, "infer", "--data", ds, "--heads", "oracle", "--input-size", size,
                          "--dump-heads", heads, "--out", pred, "--force", "--threads", threads], log)
        t0 = time.time()
        pack(ds, heads, frames, w, h, prefix)
        shutil.rmtree(heads)
        print("data: %s: %d frames, %d spp: render %.1f s, targets %.1f s, pack %.1f s" %
              (name, frames, spp, t_render, t_dump, time.time() - t0), flush=True)
    with open(os.path.join(work, "cache", "recipe.json"), "w") as f:
        json.dump({"digest": data_digest(r), "sets": [s[0] for s in sets]}, f)


# ----------------------------------------------------------------------------
# Network: CenterPose's layout (backbone, upsampling to stride 4 with
# aggregation of the stride 4/8/16 levels as in DLA-up/IDA-up, one 3x3 + 1x1
# head per output) with plain convolutions instead of DLA-34's deformable ones,
# so that it exports to ONNX opset 11 and runs in OpenCV dnn.


def build_model(r):
    import torch
    import torch.nn as nn

    def cbr(cin, cout, k=3, s=1):
        return nn.Sequential(nn.Conv2d(cin, cout, k, s, k // 2, bias=False), nn.BatchNorm2d(cout),
                             nn.ReLU(inplace=True))

    class Residual(nn.Module):
        def __init__(self, c):
            super().__init__()
            self.a = cbr(c, c)
            self.b = nn.Sequential(nn.Conv2d(c, c, 3, 1, 1, bias=False), nn.BatchNorm2d(c))
            self.relu = nn.ReLU(inplace=True)

        def forward(self, x):
            return self.relu(x + self.b(self.a(x)))

    class Up(nn.Module):
        """IDA-up node: project the coarse level, upsample x2 (nearest), add, 3x3 conv."""

        def __init__(self, cin, cout):
            super().__init__()
            self.proj = cbr(cin, cout, 1)
            self.up = nn.Upsample(scale_factor=2, mode="nearest")
            self.node = cbr(cout, cout)

        def forward(self, coarse, fine):
            return self.node(fine + self.up(self.proj(coarse)))

    class CenterPoseNet(nn.Module):
        def __init__(self, widths, head_conv):
            super().__init__()
            w0, w1, w2, w3, w4 = widths
            self.level0 = cbr(3, w0, 3, 2)                            # stride 2
            self.level1 = nn.Sequential(cbr(w0, w1, 3, 2), cbr(w1, w1))  # stride 4
            self.level2 = nn.Sequential(cbr(w1, w2, 3, 2), Residual(w2))  # stride 8
            self.level3 = nn.Sequential(cbr(w2, w3, 3, 2), Residual(w3))  # stride 16
            self.level4 = nn.Sequential(cbr(w3, w4, 3, 2), Residual(w4))  # stride 32
            self.up3 = Up(w4, w3)
            self.up2 = Up(w3, w2)
            self.up1 = Up(w2, w1)
            self.heads = nn.ModuleDict()
            for h in HEADS:
                head = nn.Sequential(nn.Conv2d(w1, head_conv, 3, 1, 1, bias=True), nn.ReLU(inplace=True),
                                     nn.Conv2d(head_conv, HEAD_CHANNELS[h], 1, 1, 0, bias=True))
                if h in ("hm", "hm_hp"):
                    head[-1].bias.data.fill_(-2.19)  # CenterNet's prior: sigmoid(-2.19) = 0.1
                else:
                    nn.init.zeros_(head[-1].bias)
                self.heads[h] = head

        def forward(self, x):
            x1 = self.level1(self.level0(x))
            x2 = self.level2(x1)
            x3 = self.level3(x2)
            x4 = self.level4(x3)
            y = self.up1(self.up2(self.up3(x4, x3), x2), x1)
            return tuple(self.heads[h](y) for h in HEADS)

    return CenterPoseNet(r["model"]["widths"], r["model"]["head_conv"])


# ----------------------------------------------------------------------------
# Losses: CenterPose's (CenterNet's multi_pose): penalty-reduced focal loss on hm
# and hm_hp, L1 on the regressions at the training-target cells.


def focal_loss(logits, gt):
    import torch
    pred = torch.clamp(torch.sigmoid(logits), 1e-4, 1 - 1e-4)
    pos = gt.eq(1).float()
    neg = 1.0 - pos
    neg_w = torch.pow(1 - gt, 4)
    pos_loss = (torch.log(pred) * torch.pow(1 - pred, 2) * pos).sum()
    neg_loss = (torch.log(1 - pred) * torch.pow(pred, 2) * neg_w * neg).sum()
    num_pos = pos.sum()
    if num_pos.item() == 0:
        return -neg_loss
    return -(pos_loss + neg_loss) / num_pos


def masked_l1(pred, gt, mask):
    """Sum of |pred - gt| over masked cells and channels / (masked cells x channels)."""
    m = mask.expand_as(pred)
    return ((pred - gt).abs() * m).sum() / (m.sum() + 1e-4)


def split_targets(t):
    out, c = {}, 0
    for h in HEADS:
        out[h] = t[:, c:c + HEAD_CHANNELS[h]]
        c += HEAD_CHANNELS[h]
    return out


def symmetric_hps_l1(pred, mask, sym):
    """CenterPose's loss for symmetric objects: at each supervised cell, the L1
    (mean over the 16 channels) to the nearest of the object's rotated copies,
    averaged over the cells. sym = (alts (B, O, R, 16), objmap (B, H, W))."""
    import torch
    alts, objmap = sym
    b, y, x = torch.nonzero(mask[:, 0] > 0, as_tuple=True)
    if b.numel() == 0:
        return pred.sum() * 0.0
    slot = objmap[b, y, x]
    if bool((slot < 0).any()):
        fail("symmetric targets: a supervised cell has no object (run 'data' again)")
    cand = alts[b, slot]                      # (M, R, 16)
    p = pred[b, :, y, x]                      # (M, 16)
    l1 = (p[:, None, :] - cand).abs().mean(-1)  # (M, R)
    return l1.min(1)[0].mean()


def compute_losses(outputs, targets, r, sym=None):
    """Per-head losses and the weighted total.

    Training-target cells, read from the oracle's dense targets (docs/heads.md):
    an object's centre cell is where its Gaussian peaks, hm == 1 exactly
    (CenterPose's `ind` / `reg_mask`); a vertex cell is where hm_hp == 1
    (`hp_ind` / `hp_mask`). regression_mask 'footprint' widens both to
    hm > 0.8 (the oracle copies the centre cell's values there).
    """
    t = split_targets(targets)
    o = dict(zip(HEADS, outputs))
    hm_max = t["hm"].max(dim=1, keepdim=True)[0]
    hp_max = t["hm_hp"].max(dim=1, keepdim=True)[0]
    if r["regression_mask"] == "centre":
        cmask = hm_max.eq(1).float()
        vmask = hp_max.eq(1).float()
    else:
        cmask = hm_max.gt(0.8).float()
        vmask = hp_max.gt(0.8).float()
    losses = {
        "hm": focal_loss(o["hm"], t["hm"]),
        "hm_hp": focal_loss(o["hm_hp"], t["hm_hp"]),
        "wh": masked_l1(o["wh"], t["wh"], cmask),
        "hps": masked_l1(o["hps"], t["hps"], cmask) if sym is None else symmetric_hps_l1(o["hps"], cmask, sym),
        "reg": masked_l1(o["reg"], t["reg"], cmask),
        "hp_offset": masked_l1(o["hp_offset"], t["hp_offset"], vmask),
        "scale": masked_l1(o["scale"], t["scale"], cmask),
    }
    total = sum(r["loss_weights"][h] * losses[h] for h in HEADS)
    return total, losses


# ----------------------------------------------------------------------------
# Augmentation: CenterNet/CenterPose's colour augmentation (brightness,
# contrast, saturation in random order, then PCA lighting noise), on the
# letterboxed image in [0, 1] before normalisation. Geometric augmentation
# (random scale/shift/flip of the letterbox) is not used: the targets would
# have to be re-encoded, and cpsim's random cameras already vary the object's
# scale, position and viewpoint.

EIG_VAL = np.array([0.2141788, 0.01817699, 0.00341571], np.float32)
EIG_VEC = np.array([[-0.58752847, -0.69563484, 0.41340352],
                    [-0.5832747, 0.00994535, -0.81221408],
                    [-0.56089297, 0.71832671, 0.41158938]], np.float32)


def color_augment(x, gen, a):
    """x: (B, 3, H, W) float in [0, 1], BGR. In place; deterministic given gen."""
    import torch
    b = x.shape[0]
    gray_w = torch.tensor([0.114, 0.587, 0.299]).view(1, 3, 1, 1)  # B, G, R
    for i in range(b):
        img = x[i:i + 1]
        order = torch.randperm(3, generator=gen).tolist()
        for op in order:
            if op == 0 and a["brightness"] > 0:
                alpha = 1 + (torch.rand(1, generator=gen).item() * 2 - 1) * a["brightness"]
                img.mul_(alpha)
            elif op == 1 and a["contrast"] > 0:
                alpha = 1 + (torch.rand(1, generator=gen).item() * 2 - 1) * a["contrast"]
                gs = (img * gray_w).sum(dim=1, keepdim=True).mean()
                img.mul_(alpha).add_(gs * (1 - alpha))
            elif op == 2 and a["saturation"] > 0:
                alpha = 1 + (torch.rand(1, generator=gen).item() * 2 - 1) * a["saturation"]
                gs = (img * gray_w).sum(dim=1, keepdim=True)
                img.mul_(alpha).add_(gs * (1 - alpha))
        if a["lighting"] > 0:
            alpha = torch.randn(3, generator=gen) * a["lighting"]
            # CenterNet's eigenvectors are for RGB; our channels are BGR.
            rgb = torch.from_numpy(EIG_VEC) @ (alpha * torch.from_numpy(EIG_VAL))
            img.add_(rgb.flip(0).view(1, 3, 1, 1))
    x.clamp_(0, 1)
    return x


def to_network_input(u8, gen=None, aug=None):
    import torch
    x = u8.float().div_(255.0)
    if gen is not None:
        color_augment(x, gen, aug)
    mean = torch.from_numpy(MEAN_BGR).view(1, 3, 1, 1)
    std = torch.from_numpy(STD_BGR).view(1, 3, 1, 1)
    return (x - mean) / std


# ----------------------------------------------------------------------------
# train


def lr_at(step, r):
    base = r["lr"]["base"]
    warm = r["lr"]["warmup_steps"]
    if step < warm:
        return base * (step + 1) / warm
    if r["lr"]["schedule"] == "constant":
        return base
    f = r["lr"]["final_fraction"]
    p = (step - warm) / max(1, r["steps"] - warm)
    return base * (f + (1 - f) * 0.5 * (1 + math.cos(math.pi * min(1.0, p))))


def load_cache(work, r, which):
    import torch
    with open(os.path.join(work, "cache", "recipe.json")) as f:
        meta = json.load(f)
    if meta["digest"] != data_digest(r):
        fail("%s: expected data made with this recipe's category, scene, train_data, val_data and input "
             "(run 'data' again with it)" %
             os.path.join(work, "cache", "recipe.json"))
    names = [n for n in meta["sets"] if n.startswith(which + "-")]
    imgs = [np.load(os.path.join(work, "cache", n + ".images.npy")) for n in names]
    tgts = [np.load(os.path.join(work, "cache", n + ".targets.npy")) for n in names]
    has_sym = [os.path.exists(os.path.join(work, "cache", n + ".symalts.npy")) for n in names]
    sym = None
    if any(has_sym):
        if not all(has_sym):
            fail("%s: expected symmetric-copy targets for every set or none (run 'data' again)" %
                 os.path.join(work, "cache"))
        alts = [np.load(os.path.join(work, "cache", n + ".symalts.npy")) for n in names]
        maps = [np.load(os.path.join(work, "cache", n + ".symmap.npy")) for n in names]
        if len({a.shape[2] for a in alts}) != 1:
            fail("%s: expected the same number of symmetric copies in every set" % os.path.join(work, "cache"))
        sym = (torch.from_numpy(np.concatenate(alts)), torch.from_numpy(np.concatenate(maps)).long())
    return torch.from_numpy(np.concatenate(imgs)), torch.from_numpy(np.concatenate(tgts)), sym


def sym_slice(sym, idx):
    return None if sym is None else (sym[0][idx], sym[1][idx])


def batch_indices(step, batch, n, seed):
    """The seeded sampler: a fresh permutation of the training set per epoch;
    the batch of a step depends only on (seed, step), so a resumed run sees
    the same batches as an uninterrupted one."""
    import torch
    idx = []
    pos = step * batch
    while len(idx) < batch:
        epoch, off = divmod(pos, n)
        g = torch.Generator().manual_seed(seed * 1000003 + epoch)
        perm = torch.randperm(n, generator=g)
        take = min(batch - len(idx), n - off)
        idx += perm[off:off + take].tolist()
        pos += take
    return idx


def save_checkpoint(path, model, opt, step, r, history):
    import torch
    tmp = path + ".tmp-%d" % os.getpid()
    torch.save({"format": "cpsim-train-checkpoint", "step": step, "recipe": r, "digest": recipe_digest(r),
                "model": model.state_dict(), "optimizer": opt.state_dict(), "history": history}, tmp)
    os.replace(tmp, path)


def evaluate_loss(model, imgs, tgts, r, sym=None, batch=16):
    import torch
    model.eval()
    sums = {h: 0.0 for h in HEADS}
    total = 0.0
    nb = 0
    with torch.no_grad():
        for i in range(0, imgs.shape[0], batch):
            out = model(to_network_input(imgs[i:i + batch]))
            t, l = compute_losses(out, tgts[i:i + batch], r, sym_slice(sym, slice(i, i + batch)))
            total += t.item()
            for h in HEADS:
                sums[h] += l[h].item()
            nb += 1
    model.train()
    return total / nb, {h: sums[h] / nb for h in HEADS}


def cmd_train(args, r):
    import torch
    torch.set_num_threads(r["threads"])
    torch.manual_seed(r["seed"])
    work = args.work
    imgs, tgts, sym = load_cache(work, r, "train")
    vimgs, vtgts, vsym = load_cache(work, r, "val")
    n = imgs.shape[0]
    model = build_model(r)
    opt = torch.optim.Adam(model.parameters(), lr=r["lr"]["base"])
    ckdir = os.path.join(work, "checkpoints")
    os.makedirs(ckdir, exist_ok=True)
    latest = os.path.join(ckdir, "latest.pt")
    jsonl_path = os.path.join(work, "train_log.jsonl")
    csv_path = os.path.join(work, "train_log.csv")
    start, history = 0, []
    if args.resume and os.path.exists(latest):
        ck = torch.load(latest)
        if ck.get("digest") != recipe_digest(r):
            fail("%s: expected a checkpoint of this recipe (digest %s), got digest %s" %
                 (latest, recipe_digest(r), ck.get("digest")))
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        start, history = ck["step"], ck["history"]
        print("train: resumed from %s at step %d" % (latest, start), flush=True)
        # Logs keep only the rows up to the checkpoint.
        with open(jsonl_path, "w") as f:
            for row in history:
                f.write(json.dumps(row) + "\n")
    elif os.path.exists(latest) and not args.force:
        fail("%s: a checkpoint exists: pass --resume to continue or --force to start again" % latest)
    else:
        open(jsonl_path, "w").close()
    nparams = sum(p.numel() for p in model.parameters())
    print("train: %s, %d training frames, %d validation frames, input %dx%d, %d parameters, %d steps of %d, "
          "%d threads" % (r["category"], n, vimgs.shape[0], r["input"]["width"], r["input"]["height"], nparams,
                          r["steps"], r["batch"], r["threads"]), flush=True)
    if sym is not None:
        print("train: hps loss = minimum over %d symmetric copies per object (symmetry.training_rotations)" %
              sym[0].shape[2], flush=True)
    model.train()
    acc = {h: 0.0 for h in HEADS}
    acc_total, acc_n = 0.0, 0
    t_int = time.time()
    cpu_int = time.process_time()
    t_start = time.time()
    for step in range(start, r["steps"]):
        lr = lr_at(step, r)
        for g in opt.param_groups:
            g["lr"] = lr
        idx = batch_indices(step, r["batch"], n, r["seed"])
        gen = torch.Generator().manual_seed(r["seed"] * 7919 + step)
        x = to_network_input(imgs[idx], gen, r["augment"])
        out = model(x)
        total, losses = compute_losses(out, tgts[idx], r, sym_slice(sym, idx))
        if not math.isfinite(total.item()):
            fail("step %d: the loss is not finite (%s); lower lr.base" % (step + 1, total.item()))
        opt.zero_grad()
        total.backward()
        opt.step()
        acc_total += total.item()
        for h in HEADS:
            acc[h] += losses[h].item()
        acc_n += 1
        s = step + 1
        if s % r["log_every"] == 0 or s == r["steps"]:
            dt = time.time() - t_int
            row = {"step": s, "lr": lr, "loss": acc_total / acc_n}
            row.update({h: acc[h] / acc_n for h in HEADS})
            cpu = time.process_time()
            row.update({"s_per_step": dt / acc_n, "images_per_s": acc_n * r["batch"] / dt,
                        "cpu_s_per_step": (cpu - cpu_int) / acc_n, "elapsed_s": time.time() - t_start})
            if s % r["val_every"] == 0 or s == r["steps"]:
                vt, vl = evaluate_loss(model, vimgs, vtgts, r, vsym)
                row["val_loss"] = vt
                row.update({"val_" + h: vl[h] for h in HEADS})
            history.append(row)
            with open(jsonl_path, "a") as f:
                f.write(json.dumps(row) + "\n")
            msg = "step %d/%d lr %.2e loss %.3f (%s) %.2f s/step %.1f img/s" % (
                s, r["steps"], lr, row["loss"], " ".join("%s %.3f" % (h, row[h]) for h in HEADS),
                row["s_per_step"], row["images_per_s"])
            if "val_loss" in row:
                msg += " | val loss %.3f" % row["val_loss"]
            print(msg, flush=True)
            acc = {h: 0.0 for h in HEADS}
            acc_total, acc_n = 0.0, 0
            t_int = time.time()
            cpu_int = time.process_time()
        if s % r["checkpoint_every"] == 0 or s == r["steps"]:
            save_checkpoint(os.path.join(ckdir, "step_%06d.pt" % s), model, opt, s, r, history)
            shutil.copyfile(os.path.join(ckdir, "step_%06d.pt" % s), latest + ".tmp")
            os.replace(latest + ".tmp", latest)
    cols = ["step", "lr", "loss"] + HEADS + ["s_per_step", "images_per_s", "cpu_s_per_step", "elapsed_s",
                                             "val_loss"] + \
        ["val_" + h for h in HEADS]
    with open(csv_path, "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=cols)
        wr.writeheader()
        for row in history:
            wr.writerow({k: row.get(k, "") for k in cols})
    print("train: done, %d steps; checkpoint %s; logs %s, %s" % (r["steps"], latest, jsonl_path, csv_path),
          flush=True)


# ----------------------------------------------------------------------------
# export


def cmd_export(args, r):
    import torch
    torch.set_num_threads(r["threads"])
    ckpath = args.checkpoint or os.path.join(args.work, "checkpoints", "latest.pt")
    if not os.path.exists(ckpath):
        fail("%s: expected a checkpoint (run 'train' first)" % ckpath)
    ck = torch.load(ckpath)
    if ck.get("digest") != recipe_digest(r):
        fail("%s: expected a checkpoint of this recipe" % ckpath)
    model = build_model(r)
    model.load_state_dict(ck["model"])
    model.eval()
    w, h = r["input"]["width"], r["input"]["height"]
    out = args.out or os.path.join(args.work, "model.onnx")
    tmp = out + ".tmp-%d.onnx" % os.getpid()
    dummy = torch.zeros(1, 3, h, w)
    torch.onnx.export(model, dummy, tmp, opset_version=11, input_names=["input"], output_names=HEADS,
                      do_constant_folding=True)
    # Check: OpenCV dnn (what cpsim runs) against PyTorch on two inputs.
    import cv2
    net = cv2.dnn.readNetFromONNX(tmp)
    gen = torch.Generator().manual_seed(1)
    worst = 0.0
    for k in range(2):
        x = torch.randn(1, 3, h, w, generator=gen)
        with torch.no_grad():
            ref = [t.numpy() for t in model(x)]
        net.setInput(x.numpy())
        got = net.forward(HEADS)
        for a, b in zip(ref, got):
            worst = max(worst, float(np.abs(a - b).max()))
    if worst > 1e-4:
        os.remove(tmp)
        fail("%s: OpenCV dnn differs from PyTorch by %.3g (expected <= 1e-4)" % (out, worst))
    os.replace(tmp, out)
    print("export: %s (step %d, %.2f MB, input 1x3x%dx%d); OpenCV dnn vs PyTorch max |diff| %.2e" %
          (out, ck["step"], os.path.getsize(out) / 1e6, h, w, worst), flush=True)
    if args.reference:
        # Two validation frames' network inputs (letterboxed 8-bit BGR, lossless PNG) and
        # PyTorch's raw heads on them, for tests/train/test_model_parity.py.
        os.makedirs(args.reference, exist_ok=True)
        vimgs = load_cache(args.work, r, "val")[0]
        for k in range(2):
            u8 = vimgs[k:k + 1]
            cv2.imwrite(os.path.join(args.reference, "input_%d.png" % k), u8[0].numpy().transpose(1, 2, 0))
            with torch.no_grad():
                ref = model(to_network_input(u8))
            np.savez_compressed(os.path.join(args.reference, "torch_%d.npz" % k),
                                **{hd: t.numpy()[0] for hd, t in zip(HEADS, ref)})
        print("export: reference inputs and PyTorch heads in %s" % args.reference, flush=True)


# ----------------------------------------------------------------------------
# evaluate


def cmd_evaluate(args, r):
    model = args.model or os.path.join(args.work, "model.onnx")
    ds = args.data or os.path.join(args.work, "data", "val-%d" % r["val_data"]["seed"])
    if not os.path.isfile(os.path.join(ds, "manifest.json")):
        fail("--data: expected a dataset folder made by 'cpsim render', got '%s'" % ds)
    if args.tag and not all(c.isalnum() or c in "-_" for c in args.tag):
        fail("--tag: expected letters, digits, '-' or '_', got '%s'" % args.tag)
    suffix = "-" + args.tag if args.tag else ""
    size = "%dx%d" % (r["input"]["width"], r["input"]["height"])
    res = {}
    log = open(os.path.join(args.work, "evaluate.log"), "a")
    for strat in args.strategies.split(","):
        pred = os.path.join(args.work, "eval", "pred-" + strat + suffix)
        rep = os.path.join(args.work, "eval", "report-" + strat + suffix)
        run_cmd([args.cpsim, "infer", "--data", ds, "--heads", "onnx:" + model, "--input-size", size,
                 "--strategy", strat, "--out", pred, "--force", "--threads", str(r["threads"])], log)
        run_cmd([args.cpsim, "eval", "--data", ds, "--pred", pred, "--out", rep, "--force"], log)
        with open(os.path.join(rep, "report.md")) as f:
            text = f.read()
        # The Table I section (AP@0.5 3D IoU, mean 2D error, AP@15 azimuth, AP@10 elevation).
        table = text.split("## Table I layout", 1)[1].split("\n## ", 1)[0].strip()
        res[strat] = table
        print("== %s (%s, %s)\n%s" % (strat, model, rep, table), flush=True)
    with open(os.path.join(args.work, "eval", "summary%s.md" % suffix), "w") as f:
        for strat, table in res.items():
            f.write("%s\n\n%s\n\n" % (strat, table))


# ----------------------------------------------------------------------------
# preprocess (for the test)


def cmd_preprocess(args, r):
    w, h = r["input"]["width"], r["input"]["height"]
    img, _ = letterbox_bgr(args.image, w, h)
    np.save(args.out, normalise_uint8_bgr(img)[None])


def main(argv=None):
    p = argparse.ArgumentParser(prog="cpsim_train.py", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    here = os.path.dirname(os.path.abspath(__file__))
    default_cpsim = os.environ.get("CPSIM", os.path.join(here, "..", "build", "cpsim"))

    def common(sp, work=True):
        sp.add_argument("--recipe", required=True, help="recipe JSON (train/recipes/)")
        if work:
            sp.add_argument("--work", required=True, help="work folder (data, cache, checkpoints, logs)")
        sp.add_argument("--quick", action="store_true", help="apply the recipe's 'quick' overrides")
        sp.add_argument("--cpsim", default=default_cpsim, help="cpsim binary (default $CPSIM or build/cpsim)")

    sp = sub.add_parser("data", help="render datasets, dump oracle targets, pack the cache")
    common(sp)
    sp = sub.add_parser("train", help="train (resumable)")
    common(sp)
    sp.add_argument("--resume", action="store_true", help="continue from WORK/checkpoints/latest.pt")
    sp.add_argument("--force", action="store_true", help="start again even if a checkpoint exists")
    sp = sub.add_parser("export", help="export a checkpoint to ONNX (opset 11)")
    common(sp)
    sp.add_argument("--checkpoint", help="checkpoint (default WORK/checkpoints/latest.pt)")
    sp.add_argument("--out", help="ONNX file (default WORK/model.onnx)")
    sp.add_argument("--reference", help="also write two validation inputs and PyTorch's heads on them here")
    sp = sub.add_parser("evaluate", help="cpsim infer --heads onnx + cpsim eval on the held-out dataset")
    common(sp)
    sp.add_argument("--model", help="ONNX model (default WORK/model.onnx)")
    sp.add_argument("--strategies", default="disp_heatmap,displacement", help="comma-separated strategies")
    sp.add_argument("--data", help="another rendered dataset to evaluate on (default: the recipe's held-out "
                                   "frames, WORK/data/val-SEED), e.g. a harder split")
    sp.add_argument("--tag", default="", help="suffix of the output folders (WORK/eval/pred-S-TAG, ...)")
    sp = sub.add_parser("preprocess", help="write one frame's network input as .npy (1, 3, H, W)")
    common(sp, work=False)
    sp.add_argument("--image", required=True)
    sp.add_argument("--out", required=True)
    args = p.parse_args(argv)
    try:
        r = load_recipe(args.recipe, args.quick)
    except RecipeError as e:
        fail(str(e))
    if args.cmd in ("data", "evaluate") and not os.access(args.cpsim, os.X_OK):
        fail("--cpsim: expected an executable cpsim binary, got '%s'" % args.cpsim)
    try:
        {"data": cmd_data, "train": cmd_train, "export": cmd_export, "evaluate": cmd_evaluate,
         "preprocess": cmd_preprocess}[args.cmd](args, r)
    except RecipeError as e:
        fail(str(e))


if __name__ == "__main__":
    main()
