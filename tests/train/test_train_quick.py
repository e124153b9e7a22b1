#!/usr/bin/python3
"""train/cpsim_train.py --quick end to end on a tiny dataset rendered here.

1. `data --quick`: renders the quick recipe's training and validation frames of
   the built-in mug scene and packs the oracle targets;
2. `train --quick`: the loss of the last logged interval must be at most
   1/LOSS_FACTOR of the first one's, and every head's loss finite;
3. resume: from a copy of the half-way checkpoint, `train --resume` must log
   exactly the rows of the uninterrupted run (seeded sampler and augmentation,
   same threads);
4. `export --quick`: the ONNX model (opset 11) runs in OpenCV dnn with outputs
   within 1e-4 of PyTorch's (checked by the export itself), with the declared
   input shape 1x3xHxW of the recipe; `evaluate --quick` runs it through
   `cpsim infer --heads onnx:` and `cpsim eval`;
5. a recipe with a bad key is refused with one line naming the file and key,
   exit status 2.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "..")
TRAIN = os.path.join(ROOT, "train", "cpsim_train.py")
RECIPE = os.path.join(ROOT, "train", "recipes", "mug.json")
LOSS_FACTOR = 3.0
PY = sys.executable


def run(args, **kw):
    t0 = time.time()
    p = subprocess.run([PY, TRAIN] + args, capture_output=True, text=True, **kw)
    print("$ cpsim_train.py %s  (%.1f s, exit %d)" % (" ".join(args), time.time() - t0, p.returncode))
    return p


def rows(work):
    with open(os.path.join(work, "train_log.jsonl")) as f:
        return [json.loads(line) for line in f if line.strip()]


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--cpsim", required=True)
    p.add_argument("--work", required=True)
    a = p.parse_args()
    if os.path.exists(a.work):
        shutil.rmtree(a.work)
    os.makedirs(a.work)
    work = os.path.join(a.work, "run")
    common = ["--recipe", RECIPE, "--quick", "--cpsim", a.cpsim]
    bad = []

    q = run(["data", "--work", work] + common)
    print(q.stdout + q.stderr)
    if q.returncode != 0:
        return 1
    q = run(["train", "--work", work] + common)
    print(q.stdout[-3000:] + q.stderr)
    if q.returncode != 0:
        return 1
    log = rows(work)
    first, last = log[0], log[-1]
    print("loss: step %d %.4f -> step %d %.4f (factor %.2f, required >= %.1f)" %
          (first["step"], first["loss"], last["step"], last["loss"], first["loss"] / last["loss"], LOSS_FACTOR))
    if not last["loss"] * LOSS_FACTOR <= first["loss"]:
        bad.append("the loss did not fall by %.1fx" % LOSS_FACTOR)
    for h in ["hm", "wh", "hps", "reg", "hm_hp", "hp_offset", "scale"]:
        if not (0 <= last[h] < 1e6):
            bad.append("head %s: loss %r" % (h, last[h]))
    if "val_loss" not in last:
        bad.append("no validation loss in the last row")

    # Resume from the half-way checkpoint in a copy of the work folder.
    half = [r for r in log if "val_loss" in r][0]["step"]
    work2 = os.path.join(a.work, "resumed")
    shutil.copytree(work, work2)
    ck = os.path.join(work2, "checkpoints")
    for f in os.listdir(ck):
        if f != "step_%06d.pt" % half:
            os.remove(os.path.join(ck, f))
    shutil.copyfile(os.path.join(ck, "step_%06d.pt" % half), os.path.join(ck, "latest.pt"))
    q = run(["train", "--work", work2, "--resume"] + common)
    if q.returncode != 0:
        print(q.stdout[-2000:] + q.stderr)
        return 1
    resumed = rows(work2)
    keys = ["step", "loss", "hm", "hps", "val_loss"]
    a_rows = [[r.get(k) for k in keys] for r in log]
    b_rows = [[r.get(k) for k in keys] for r in resumed]
    print("resumed at step %d: last row %s, uninterrupted %s" % (half, b_rows[-1], a_rows[-1]))
    if a_rows != b_rows:
        bad.append("the resumed run's losses differ from the uninterrupted run's")

    q = run(["export", "--work", work] + common)
    print(q.stdout + q.stderr)
    if q.returncode != 0:
        bad.append("export failed")
    else:
        import onnx
        m = onnx.load(os.path.join(work, "model.onnx"))
        dims = [d.dim_value for d in m.graph.input[0].type.tensor_type.shape.dim]
        outs = [o.name for o in m.graph.output]
        print("ONNX input %s, outputs %s, opset %d" % (dims, outs, m.opset_import[0].version))
        if dims != [1, 3, 128, 96] or outs != ["hm", "wh", "hps", "reg", "hm_hp", "hp_offset", "scale"]:
            bad.append("unexpected ONNX input shape or output names")
        # cpsim runs the exported model on the validation frames (infer + eval).
        q = run(["evaluate", "--work", work, "--strategies", "displacement"] + common)
        print(q.stdout + q.stderr)
        if q.returncode != 0 or "| mug |" not in q.stdout:
            bad.append("evaluate: expected cpsim infer --heads onnx: + cpsim eval to report a mug row")

    # Bad recipe: one line naming the file and the key, exit 2.
    with open(RECIPE) as f:
        r = json.load(f)
    r["input"]["width"] = 100
    badf = os.path.join(a.work, "bad.json")
    with open(badf, "w") as f:
        json.dump(r, f)
    q = run(["train", "--work", work, "--recipe", badf])
    print(q.stderr.strip())
    if q.returncode != 2 or "bad.json" not in q.stderr or "input.width" not in q.stderr or \
            q.stderr.strip().count("\n") != 0:
        bad.append("bad recipe: expected exit 2 and one line naming bad.json and input.width")

    for b in bad:
        print("FAIL: " + b)
    if not bad:
        shutil.rmtree(a.work)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
