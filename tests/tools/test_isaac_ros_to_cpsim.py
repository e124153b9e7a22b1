#!/usr/bin/python3
"""tools/isaac-ros-to-cpsim on Detection3DArray messages made from cpsim's own
predictions of a rendered dataset: every field lands where docs/formats.md says
(score, class_id, position, orientation, size), `cpsim eval` reads the result,
and its report equals the one of the same detections given to cpsim in the
external format directly; a message without bbox.size is one line, exit 2, and
no output folder.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
TOOL = os.path.join(HERE, "..", "..", "tools", "isaac-ros-to-cpsim")
SCENE = ("version: 1\ncategory: mug\nseed: 3\nimage: {width: 96, height: 128}\n"
         "distractors: {count: [0, 1]}\nrender: {samples_per_pixel: 1}\n")


def run(args, **kw):
    return subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--cpsim", required=True)
    p.add_argument("--work", required=True)
    a = p.parse_args()
    if os.path.exists(a.work):
        shutil.rmtree(a.work)
    os.makedirs(a.work)
    w = lambda *x: os.path.join(a.work, *x)  # noqa: E731
    with open(w("tiny.yaml"), "w") as f:
        f.write(SCENE)
    for cmd in ([a.cpsim, "render", "--scene", w("tiny.yaml"), "--frames", "4", "--out", w("ds"), "--progress",
                 "none"],
                [a.cpsim, "infer", "--data", w("ds"), "--heads", "oracle", "--out", w("pred")]):
        r = run(cmd)
        if r.returncode != 0:
            print("FAIL", " ".join(cmd), r.stderr)
            return 1
    failures = []

    def check(ok, what):
        print(("ok    " if ok else "FAIL  ") + what)
        if not ok:
            failures.append(what)

    msgs, direct, n = [], [], 0
    with open(w("pred", "predictions.jsonl")) as f:
        for line in f:
            fr = json.loads(line)
            dets, objs = [], []
            for o in fr["objects"]:
                if o["pose_status"] != "ok" or not o["scale_ok"]:
                    continue
                q, t, s = o["cam_from_object"]["quaternion_xyzw"], o["cam_from_object"]["translation"], o["dims"]
                dets.append({"header": {"frame_id": "camera_optical"},
                             "results": [{"hypothesis": {"class_id": "mug", "score": o["score"]}}],
                             "bbox": {"center": {"position": dict(zip("xyz", t)),
                                                 "orientation": dict(zip("xyzw", q))},
                                      "size": dict(zip("xyz", s))}})
                objs.append({"score": o["score"], "category": "mug",
                             "pose": {"quaternion_xyzw": q, "translation": t}, "dims": s})
                n += 1
            msgs.append({"dataset": fr["dataset"], "frame_index": fr["frame_index"],
                         "message": {"header": {}, "detections": dets}})
            direct.append({"dataset": fr["dataset"], "frame_index": fr["frame_index"], "objects": objs})
    check(n >= 2, "%d detections with pose and scale" % n)
    with open(w("isaac.jsonl"), "w") as f:
        f.write("".join(json.dumps(m) + "\n" for m in msgs))
    os.makedirs(w("direct"))
    with open(w("direct", "meta.json"), "w") as f:
        json.dump({"format": "cpsim-external-predictions", "version": 1, "units": "metres"}, f)
    with open(w("direct", "predictions.jsonl"), "w") as f:
        f.write("".join(json.dumps(d) + "\n" for d in direct))
    r = run([TOOL, "--in", w("isaac.jsonl"), "--out", w("converted")])
    check(r.returncode == 0, "the tool converts (%s)" % (r.stdout.strip() or r.stderr.strip()))
    with open(w("converted", "predictions.jsonl")) as f:
        got = [json.loads(l) for l in f]
    check(got == direct, "every field where docs/formats.md says")
    reports = {}
    for name in ("converted", "direct"):
        r = run([a.cpsim, "eval", "--data", w("ds"), "--pred", w(name), "--out", w("report-" + name)])
        check(r.returncode == 0, "cpsim eval reads %s (%s)" % (name, r.stderr.strip()))
        with open(w("report-" + name, "report.json")) as f:
            reports[name] = json.load(f)["categories"]
    check(reports["converted"] == reports["direct"], "the same report")
    # Bad input: a detection without bbox.size.
    first = next(m for m in msgs if m["message"]["detections"])
    first["message"]["detections"][0]["bbox"].pop("size")
    with open(w("bad.jsonl"), "w") as f:
        f.write("".join(json.dumps(m) + "\n" for m in msgs))
    r = run([TOOL, "--in", w("bad.jsonl"), "--out", w("bad-out")])
    check(r.returncode == 2 and r.stderr.count("\n") == 1 and "bbox.size" in r.stderr and
          not os.path.exists(w("bad-out")), "missing bbox.size: exit %d, %r" % (r.returncode, r.stderr))
    leftovers = [x for x in os.listdir(a.work) if x.startswith(".isaac-ros-to-cpsim")]
    check(not leftovers, "no temporary folder left")
    if failures:
        print("%d checks failed" % len(failures))
        return 1
    print("all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
