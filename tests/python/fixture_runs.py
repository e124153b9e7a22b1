"""The `cpsim infer` runs of the Python test fixture (make_fixture.py) and the
keyword options that ask the cpsim module for the same thing.

Each entry: (name, command-line arguments, module keywords, heads folder).
"{out}" stands for the fixture folder. The heads folder is where the run's
heads are read by the tests (the dump of the run itself, or the synthetic
heads that the npy runs read back).
"""
DATA_SCENE = "mug"
DATA_SEED = 5
DATA_FRAMES = 4

_SYN = "{out}/heads_syn"
_NPY = ["--heads", "npy:" + _SYN]

RUNS = [
    ("oracle", ["--heads", "oracle", "--input-size", "256", "--dump-heads", "{out}/heads_oracle"], {}),
    ("oracle_stretch", ["--heads", "oracle", "--input-size", "320x256", "--resize", "stretch",
                        "--reference-truncation", "--dump-heads", "{out}/heads_oracle_stretch"], {}),
    ("synthetic", ["--heads", "synthetic:typical", "--seed", "3", "--dump-heads", _SYN], {"seed": 3}),
    ("displacement", _NPY + ["--strategy", "displacement"], {"strategy": "displacement"}),
    ("heatmap", _NPY + ["--strategy", "heatmap"], {"strategy": "heatmap"}),
    ("distance", _NPY + ["--strategy", "distance"], {"strategy": "distance"}),
    ("sampling", _NPY + ["--strategy", "sampling", "--samples-per-vertex", "5", "--seed", "7"],
     {"strategy": "sampling", "samples_per_vertex": 5, "seed": 7}),
    ("decode_options", _NPY + ["--k", "20", "--vertex-threshold", "0.2", "--keep-threshold", "0.2",
                               "--mean-box", "relative", "--no-soft-nms"],
     {"k": 20, "vertex_threshold": 0.2, "keep_threshold": 0.2, "mean_box": "relative", "soft_nms": False}),
    ("torch_bool_bug", _NPY + ["--torch-bool-bug"], {"torch_bool_bug": True}),
    ("dims_gt_scale_gt_depth", _NPY + ["--dims", "gt", "--scale", "gt", "--gt-scale", "gt_centre_depth"],
     {"dims": "gt", "scale": "gt", "gt_scale": "gt_centre_depth"}),
    ("lifting_no_scale", _NPY + ["--dims", "lifting", "--scale", "none"], {"dims": "lifting", "scale": "none"}),
    ("height", _NPY + ["--scale", "height", "--height", "0.12"], {"scale": "height", "height": 0.12}),
    ("depth", _NPY + ["--scale", "depth"], {"scale": "depth"}),
    ("gt_height_post_checks", _NPY + ["--scale", "gt", "--post-checks"], {"scale": "gt", "post_checks": True}),
]

# The heads each run decoded (a folder of per-frame head dumps).
RUN_HEADS = {name: ("{out}/heads_oracle" if name == "oracle" else
                    "{out}/heads_oracle_stretch" if name == "oracle_stretch" else _SYN)
             for name, _, _ in RUNS}

DECODE_KEYS = {"strategy", "k", "vertex_threshold", "keep_threshold", "mean_box", "soft_nms", "torch_bool_bug",
               "samples_per_vertex", "seed"}
