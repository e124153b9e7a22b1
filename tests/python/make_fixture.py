"""Makes the data the Python module tests compare against: a small rendered
dataset and the outputs of the cpsim command on it (predictions of every
strategy and of the pose and scale options, dumped heads, an evaluation).

usage: make_fixture.py CPSIM_BINARY OUT_DIR

Everything here is computed by the C++ command line; test_module.py recomputes
it through `import cpsim` and compares value for value. The runs are listed in
RUNS (test_module.py reads the same list).
"""
import json
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fixture_runs import DATA_FRAMES, DATA_SCENE, DATA_SEED, RUNS  # noqa: E402


def run(cpsim, *args):
    cmd = [cpsim, *args]
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if r.returncode != 0:
        sys.exit("make_fixture: failed (%d): %s\n%s" % (r.returncode, " ".join(cmd), r.stdout))


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    cpsim, out = sys.argv[1], sys.argv[2]
    if os.path.exists(out):
        shutil.rmtree(out)
    os.makedirs(out)
    data = os.path.join(out, "data")
    run(cpsim, "render", "--scene", DATA_SCENE, "--frames", str(DATA_FRAMES), "--seed", str(DATA_SEED), "--out", data,
        "--threads", "2")
    for name, args, _ in RUNS:
        argv = ["infer", "--data", data, "--out", os.path.join(out, "pred_" + name)]
        run(cpsim, *argv, *[a.replace("{out}", out) for a in args], "--threads", "2")
    run(cpsim, "eval", "--data", data, "--pred", os.path.join(out, "pred_synthetic"),
        "--out", os.path.join(out, "report_centerpose"))
    run(cpsim, "eval", "--data", data, "--pred", os.path.join(out, "pred_synthetic"),
        "--out", os.path.join(out, "report_strict"), "--protocol", "strict", "--symmetric-rotations", "24")
    with open(os.path.join(out, "done.json"), "w") as f:
        json.dump({"runs": [r[0] for r in RUNS]}, f)


if __name__ == "__main__":
    main()
