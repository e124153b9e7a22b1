"""Tests of the cpsim Python module (docs/python.md), run by Debian's python3.

Every function is checked against the C++ command line on the same inputs,
value for value: the fixture (make_fixture.py, a ctest fixture) renders a small
dataset and runs `cpsim infer` / `cpsim eval` on it; these tests recompute the
same numbers through `import cpsim`. Also: the reference decode fixtures and
3D IoU pairs (tests/data/reference) and analytic IoU cases.

Environment: CPSIM_PY_FIXTURE (the fixture folder), CPSIM_TEST_DATA_DIR
(tests/data); PYTHONPATH holds the built module.
"""
import json
import math
import os
import re
import shutil
import struct
import sys
import tempfile
import unittest
import zlib

import numpy as np

import cpsim

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fixture_runs import DECODE_KEYS, RUN_HEADS, RUNS  # noqa: E402

FIXTURE = os.environ.get("CPSIM_PY_FIXTURE", "")
TEST_DATA = os.environ.get("CPSIM_TEST_DATA_DIR", "")
HEAD_NAMES = ("hm", "wh", "hps", "reg", "hm_hp", "hp_offset", "scale")
DETECTOR_FIELDS = ("score", "ct", "bbox", "kps_displacement_mean", "kps_heatmap_mean", "obj_scale")


def fixture_path(*parts):
    return os.path.join(FIXTURE, *parts)


def read_jsonl(path):
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def load_heads(folder):
    heads = {name: np.load(os.path.join(folder, name + ".npy")) for name in HEAD_NAMES}
    with open(os.path.join(folder, "transform.json")) as f:
        heads["transform"] = json.load(f)
    return heads


def frame_heads(run, frame_index):
    root = RUN_HEADS[run].replace("{out}", FIXTURE)
    return load_heads(os.path.join(root, "mug", "%06d" % frame_index))


def plain(x):
    """numpy arrays -> lists, recursively (to compare with parsed JSON)."""
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, dict):
        return {k: plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x


def png_rgb(path):
    """An independent decoder for cpsim's PNGs (8-bit RGB, filters None and Sub)."""
    with open(path, "rb") as f:
        data = f.read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, width, height = 8, b"", 0, 0
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, color = struct.unpack(">IIBB", body[:10])
            assert (depth, color) == (8, 2), "8-bit RGB expected"
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    raw = np.frombuffer(zlib.decompress(idat), dtype=np.uint8).reshape(height, 1 + width * 3)
    out = np.empty((height, width, 3), dtype=np.uint8)
    for y in range(height):
        kind, row = raw[y, 0], raw[y, 1:].reshape(width, 3)
        if kind == 0:
            out[y] = row
        elif kind == 1:  # Sub: recon(x) = filt(x) + recon(x - 1 pixel), mod 256
            out[y] = (np.cumsum(row.astype(np.int64), axis=0) % 256).astype(np.uint8)
        else:
            raise unittest.SkipTest("PNG filter %d not handled by the test's decoder" % kind)
    return out


class VersionTest(unittest.TestCase):
    def test_version_is_the_project_version(self):
        # The one source of the version: project(cpsim VERSION ...) in CMakeLists.txt.
        here = os.path.dirname(os.path.abspath(__file__))
        with open(os.path.join(here, "..", "..", "CMakeLists.txt")) as f:
            m = re.search(r"project\(cpsim\s+VERSION\s+([0-9]+\.[0-9]+\.[0-9]+)", f.read())
        self.assertIsNotNone(m)
        self.assertEqual(cpsim.__version__, m.group(1))


@unittest.skipUnless(FIXTURE, "CPSIM_PY_FIXTURE not set")
class DatasetTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.ds = cpsim.Dataset(fixture_path("data"))

    def test_frames_and_manifest(self):
        self.assertEqual(self.ds.frames, [0, 1, 2, 3])
        self.assertEqual(len(self.ds), 4)
        self.assertEqual(self.ds.scene, "mug")
        with open(fixture_path("data", "manifest.json")) as f:
            manifest = json.load(f)
        self.assertEqual(plain(self.ds.manifest), manifest)
        self.assertEqual([d.scene for d in cpsim.open_datasets(fixture_path("data"))], ["mug"])

    def test_annotation_is_the_file_with_arrays(self):
        for i in self.ds.frames:
            a = self.ds.annotation(i)
            with open(fixture_path("data", "frames", "%06d.json" % i)) as f:
                expected = json.load(f)
            extras = {"K": a.pop("K")}
            objects = a["objects"]
            for o in objects:
                r, t = o.pop("R"), o.pop("t")
                q = o["cam_from_object"]["quaternion_xyzw"]
                x, y, z, w = q
                rq = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                               [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                               [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
                np.testing.assert_allclose(r, rq, atol=1e-12)
                np.testing.assert_array_equal(t, o["cam_from_object"]["translation"])
                self.assertEqual(o["keypoints_2d"].shape, (9, 2))
                self.assertEqual(o["keypoints_3d"].shape, (9, 3))
                self.assertEqual(o["keypoint_flags"]["in_image"].dtype, np.bool_)
            self.assertEqual(plain(a), expected)
            intr = expected["intrinsics"]
            np.testing.assert_array_equal(extras["K"], [[intr["fx"], 0, intr["cx"]], [0, intr["fy"], intr["cy"]],
                                                        [0, 0, 1]])

    def test_annotation_round_trip_and_validation(self):
        a = self.ds.annotation(0)
        self.assertEqual(plain(cpsim.check_annotation(a)), plain(a))
        bad = self.ds.annotation(0)
        bad["objects"][0]["keypoints_2d"][3, 0] += 5.0  # no longer the projection of keypoints_3d
        with self.assertRaises(cpsim.InputError) as e:
            cpsim.check_annotation(bad)
        self.assertIn("keypoints_2d", str(e.exception))
        self.assertTrue(issubclass(cpsim.InputError, ValueError))

    def test_rgb_is_the_png_in_rgb_order(self):
        for i in (0, 3):
            rgb = self.ds.rgb(i)
            self.assertEqual(rgb.dtype, np.uint8)
            self.assertEqual(rgb.shape, (800, 600, 3))
            np.testing.assert_array_equal(rgb, png_rgb(fixture_path("data", "frames", "%06d.png" % i)))

    def test_another_frames_files_are_refused(self):
        # Frame 1's PNG and depth replaced by frame 0's (same size and format):
        # the CRC-32s the annotation records refuse them, naming file and key.
        with tempfile.TemporaryDirectory() as tmp:
            root = os.path.join(tmp, "data")
            shutil.copytree(fixture_path("data"), root)
            ds = cpsim.Dataset(root)
            for ext, read, key in ((".png", ds.rgb, "rgb"), (".depth.exr", ds.depth, "depth")):
                mine = os.path.join(root, "frames", "000001" + ext)
                shutil.copyfile(os.path.join(root, "frames", "000000" + ext), mine)
                with self.assertRaises(cpsim.InputError) as e:
                    read(1)
                self.assertIn("000001" + ext, str(e.exception))
                self.assertIn("image.crc32." + key, str(e.exception))
            read(0)  # frame 0 is untouched

    def test_instance_ids_count_the_visible_pixels(self):
        for i in self.ds.frames:
            ids = self.ds.instance_ids(i)
            self.assertEqual(ids.dtype, np.uint32)
            a = self.ds.annotation(i)
            self.assertEqual(ids.shape, (a["image"]["height"], a["image"]["width"]))
            for o in a["objects"]:
                self.assertEqual(int((ids == o["instance_id"]).sum()), o["visible_pixels"])

    def test_depth_lies_on_the_objects(self):
        for i in self.ds.frames:
            depth, ids = self.ds.depth(i), self.ds.instance_ids(i)
            self.assertEqual(depth.dtype, np.float32)
            self.assertEqual(depth.shape, ids.shape)
            self.assertTrue(np.all(np.isfinite(depth[ids > 0])) and np.all(depth[ids > 0] > 0))
            # Every visible pixel of an object lies no farther than its farthest corner.
            for o in self.ds.annotation(i)["objects"]:
                zmax = o["keypoints_3d"][:, 2].max()
                zmin = o["keypoints_3d"][:, 2].min()
                z = depth[ids == o["instance_id"]]
                if z.size:
                    self.assertLessEqual(z.max(), zmax + 1e-4)
                    self.assertGreaterEqual(z.min(), zmin - 1e-4)


@unittest.skipUnless(FIXTURE, "CPSIM_PY_FIXTURE not set")
class EncodeTargetsTest(unittest.TestCase):
    def test_equals_the_oracle_heads_of_cpsim_infer(self):
        ds = cpsim.Dataset(fixture_path("data"))
        cases = [("oracle", dict(input_size=256)),
                 ("oracle_stretch", dict(input_size=(320, 256), resize="stretch", reference_truncation=True))]
        for run, kwargs in cases:
            for i in ds.frames:
                t = cpsim.encode_targets(ds.annotation(i), **kwargs)
                expected = frame_heads(run, i)
                for name in HEAD_NAMES:
                    self.assertEqual(t[name].dtype, np.float32)
                    np.testing.assert_array_equal(t[name], expected[name], err_msg="%s %d %s" % (run, i, name))
                self.assertEqual(plain(t["transform"]), expected["transform"])
        t = cpsim.encode_targets(ds.annotation(0), input_size=256)
        self.assertEqual(t["hm"].shape, (1, 64, 64))
        # image_to_input maps the image centre to the input centre (docs/heads.md).
        w, h = t["transform"]["image_width"], t["transform"]["image_height"]
        np.testing.assert_allclose(t["image_to_input"] @ [w / 2, h / 2, 1], [128, 128], atol=1e-9)

    def test_bad_options_name_the_option(self):
        ds = cpsim.Dataset(fixture_path("data"))
        with self.assertRaises(cpsim.InputError) as e:
            cpsim.encode_targets(ds.annotation(0), input_size=250)
        self.assertIn("input", str(e.exception))


@unittest.skipUnless(FIXTURE, "CPSIM_PY_FIXTURE not set")
class DecodeTest(unittest.TestCase):
    def test_detector_fields_equal_cpsim_infer(self):
        checked = 0
        for run, _, kwargs in RUNS:
            decode_kwargs = {k: v for k, v in kwargs.items() if k in DECODE_KEYS}
            for line in read_jsonl(fixture_path("pred_" + run, "predictions.jsonl")):
                dets = cpsim.decode(frame_heads(run, line["frame_index"]), frame_index=line["frame_index"],
                                    **decode_kwargs)
                self.assertEqual(len(dets), len(line["objects"]), run)
                for d, p in zip(dets, line["objects"]):
                    for field in DETECTOR_FIELDS:
                        self.assertEqual(plain(d[field]), p[field], "%s frame %d %s" % (run, line["frame_index"], field))
                    checked += 1
        self.assertGreater(checked, 20)

    def test_bad_heads_and_options(self):
        heads = frame_heads("synthetic", 0)
        with self.assertRaises(TypeError):
            cpsim.decode(heads, stratgy="heatmap")
        with self.assertRaises(cpsim.InputError):
            cpsim.decode(heads, strategy="nearest")
        bad = dict(heads)
        bad["hm"] = heads["hm"] * 2.0  # heatmaps are probabilities
        with self.assertRaises(cpsim.InputError) as e:
            cpsim.decode(bad)
        self.assertIn("hm", str(e.exception))
        bad = dict(heads)
        bad["hps"] = heads["hps"][:15]
        with self.assertRaises(cpsim.InputError):
            cpsim.decode(bad)


@unittest.skipUnless(TEST_DATA, "CPSIM_TEST_DATA_DIR not set")
class ReferenceDecodeTest(unittest.TestCase):
    """decode(candidates_min_score=0.05) against CenterPose's own decoder output."""

    def test_reference_fixtures(self):
        root = os.path.join(TEST_DATA, "reference", "decode")
        strategies = {0: "distance", 1: "disp_heatmap", 3: "displacement", 4: "heatmap"}
        checked = 0
        for case in sorted(os.listdir(root)):
            heads = load_heads_reference(os.path.join(root, case))
            for rep, strategy in strategies.items():
                with open(os.path.join(root, case, "expected_rep%d.json" % rep)) as f:
                    expected = json.load(f)
                expected = expected["detections"] if isinstance(expected, dict) else expected
                dets = cpsim.decode(heads, strategy=strategy, candidates_min_score=0.05)
                self.assertEqual(len(dets), len(expected), "%s rep %d" % (case, rep))
                for d, e in zip(dets, expected):
                    g = d["grid"]
                    np.testing.assert_allclose(d["peak_score"], e["score"], atol=1e-4)
                    np.testing.assert_allclose(g["bbox"], e["bboxes"], atol=1e-4)
                    np.testing.assert_allclose(g["kps"].ravel(), e["kps"], atol=1e-4)
                    np.testing.assert_allclose(g["kps_displacement_mean"].ravel(), e["kps_displacement_mean"],
                                               atol=1e-4)
                    np.testing.assert_allclose(g["kps_heatmap_mean"].ravel(), e["kps_heatmap_mean"], atol=1e-4)
                    np.testing.assert_allclose(d["obj_scale"], e["obj_scale"], atol=1e-4)
                    checked += 1
        self.assertGreater(checked, 10)

def load_heads_reference(folder):
    heads = {name: np.load(os.path.join(folder, name + ".npy")) for name in HEAD_NAMES}
    # The fixtures are 128x128 grids of CenterPose's 512x512 letterbox of a 512x512 image.
    heads["transform"] = {"format": "cpsim-letterbox", "version": 1, "image_width": 512, "image_height": 512,
                          "input_width": 512, "input_height": 512, "mode": "letterbox"}
    return heads


@unittest.skipUnless(FIXTURE, "CPSIM_PY_FIXTURE not set")
class PoseTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.ds = cpsim.Dataset(fixture_path("data"))

    def pose_kwargs(self, kwargs):
        return {k: v for k, v in kwargs.items() if k not in DECODE_KEYS}

    def test_solve_pose_equals_cpsim_infer(self):
        checked = set()
        for run, _, kwargs in RUNS:
            decode_kwargs = {k: v for k, v in kwargs.items() if k in DECODE_KEYS}
            for line in read_jsonl(fixture_path("pred_" + run, "predictions.jsonl")):
                i = line["frame_index"]
                a = self.ds.annotation(i)
                depth = self.ds.depth(i) if kwargs.get("scale") == "depth" else None
                dets = cpsim.decode(frame_heads(run, i), frame_index=i, **decode_kwargs)
                for d, expected in zip(dets, line["objects"]):
                    p = cpsim.solve_pose(d, a, depth=depth, **self.pose_kwargs(kwargs))
                    p.pop("R")
                    self.assertEqual(plain(p), expected, "%s frame %d" % (run, i))
                    checked.add((run, expected["pose_status"], expected["scale_ok"]))
        runs = {c[0] for c in checked}
        self.assertTrue({"depth", "height", "lifting_no_scale", "dims_gt_scale_gt_depth"} <= runs)
        self.assertIn(True, {c[2] for c in checked if c[0] == "depth"})

    def test_points_and_intrinsics_form(self):
        # The displacement run's PnP points are the 8 displacement keypoints.
        line = read_jsonl(fixture_path("pred_displacement", "predictions.jsonl"))[0]
        a = self.ds.annotation(line["frame_index"])
        plane = (a["ground_plane"]["point"], a["ground_plane"]["normal"])
        for expected in line["objects"]:
            p = cpsim.solve_pose(np.array(expected["kps_displacement_mean"]), K=a["K"],
                                 image_size=(a["image"]["width"], a["image"]["height"]), ground_plane=plane,
                                 category="mug", relative_dims=np.array(expected["obj_scale"]))
            for field in ("pose_status", "cam_from_object", "dims", "kps_pnp", "kps_3d_cam", "reprojection_error_px",
                          "scale_ok", "scale_status", "scale_factor"):
                self.assertEqual(plain(p[field]), expected[field], field)
            self.assertEqual(p["R"].shape, (3, 3))
        with self.assertRaises(ValueError):
            cpsim.solve_pose(np.zeros((8, 2)), K=a["K"], image_size=(600, 800))  # plane scale needs a plane
        with self.assertRaises(ValueError):
            cpsim.solve_pose(np.zeros((5, 2)), K=a["K"], image_size=(600, 800), scale="none")  # which vertices?
        p = cpsim.solve_pose(np.zeros((3, 2)), K=a["K"], image_size=(600, 800), scale="none", vertex_indices=[0, 1, 2])
        self.assertEqual(p["pose_status"], "too_few_points")

    def test_infer_frame_equals_cpsim_infer(self):
        for run, _, kwargs in RUNS:
            for line in read_jsonl(fixture_path("pred_" + run, "predictions.jsonl")):
                i = line["frame_index"]
                depth = self.ds.depth(i) if kwargs.get("scale") == "depth" else None
                f = cpsim.infer_frame(frame_heads(run, i), self.ds.annotation(i), depth=depth, **kwargs)
                for o in f["objects"]:
                    o.pop("R")
                self.assertEqual(plain(f), line, "%s frame %d" % (run, i))

    def test_infer_frame_on_encoded_targets(self):
        # encode_targets -> infer_frame is `cpsim infer --heads oracle`.
        for line in read_jsonl(fixture_path("pred_oracle", "predictions.jsonl")):
            a = self.ds.annotation(line["frame_index"])
            f = cpsim.infer_frame(cpsim.encode_targets(a, input_size=256), a)
            for o in f["objects"]:
                o.pop("R")
            self.assertEqual(plain(f), line)


@unittest.skipUnless(TEST_DATA, "CPSIM_TEST_DATA_DIR not set")
class IouTest(unittest.TestCase):
    CUBE = np.array([[0, 0, 0], [-.5, -.5, -.5], [-.5, -.5, .5], [-.5, .5, -.5], [-.5, .5, .5],
                     [.5, -.5, -.5], [.5, -.5, .5], [.5, .5, -.5], [.5, .5, .5]])

    def test_analytic_cases(self):
        self.assertAlmostEqual(cpsim.iou3d(self.CUBE, self.CUBE + [0.5, 0, 0])["iou"], 1 / 3, places=12)
        c, s = math.cos(math.pi / 4), math.sin(math.pi / 4)
        ry = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
        # Unit square and its 45-degree copy: intersection 2 (sqrt 2 - 1), IoU = that / (2 - that).
        inter = 2 * (math.sqrt(2) - 1)
        self.assertAlmostEqual(cpsim.iou3d(self.CUBE, self.CUBE @ ry.T)["iou"], inter / (2 - inter), places=12)
        box = {"R": ry, "t": np.zeros(3), "dims": np.ones(3)}
        self.assertAlmostEqual(cpsim.iou3d(self.CUBE, box, method="qhull")["iou"], inter / (2 - inter), places=9)
        self.assertEqual(cpsim.iou3d(self.CUBE, self.CUBE + [2, 0, 0])["iou"], 0.0)
        # Disjoint is a valid pair (ok, IoU 0); a flat box is not, and says why.
        self.assertEqual(cpsim.iou3d(self.CUBE, self.CUBE + [2, 0, 0])["message"], "ok")
        flat = {"R": np.eye(3), "t": np.zeros(3), "dims": np.array([1.0, 0.0, 1.0])}
        r = cpsim.iou3d(self.CUBE, flat)
        self.assertEqual((r["status"], r["iou"], r["volume_b"]), ("degenerate_box", 0.0, 0.0))
        self.assertIn("flat", r["message"])
        # About the up (y) axis a cube is 4-fold symmetric: a 90-degree sweep finds IoU 1.
        r = cpsim.symmetric_iou3d(self.CUBE @ ry.T, self.CUBE, rotations=8)
        self.assertAlmostEqual(r["iou"], 1.0, places=12)
        self.assertEqual(r["best_index"] % 2, 1)  # 45 + 45 k degrees

    def test_reference_pairs(self):
        with open(os.path.join(TEST_DATA, "reference", "iou_pairs.json")) as f:
            pairs = json.load(f)["pairs"]
        for p in pairs:
            self.assertAlmostEqual(cpsim.iou3d(np.array(p["a"]), np.array(p["b"]))["iou"], p["iou"], delta=1e-9)
        self.assertGreater(len(pairs), 50)

    @unittest.skipUnless(FIXTURE, "CPSIM_PY_FIXTURE not set")
    def test_symmetric_iou_equals_the_evaluator(self):
        # Mugs are swept (100 rotations under the centerpose protocol): the records'
        # IoU is the symmetric IoU of the predicted and the ground-truth box.
        ds = cpsim.Dataset(fixture_path("data"))
        preds = {p["frame_index"]: p["objects"] for p in read_jsonl(fixture_path("pred_synthetic", "predictions.jsonl"))}
        checked = 0
        for r in read_jsonl(fixture_path("report_centerpose", "records.jsonl")):
            if r.get("type") != "prediction" or "iou" not in r["measured"]:
                continue
            self.assertEqual(r["symmetry_rotations"], 100)
            pred = preds[r["frame_index"]][r["prediction_index"]]
            gt = [o for o in ds.annotation(r["frame_index"])["objects"] if o["instance_id"] == r["gt_instance_id"]][0]
            res = cpsim.symmetric_iou3d(np.array(pred["kps_3d_cam"]), gt["keypoints_3d"], rotations=100)
            self.assertEqual(res["iou"], r["iou"])
            np.testing.assert_allclose(res["best_box"], r["pred_keypoints_3d"], atol=1e-12)
            checked += 1
        self.assertGreater(checked, 3)


@unittest.skipUnless(FIXTURE, "CPSIM_PY_FIXTURE not set")
class EvaluateTest(unittest.TestCase):
    def check_report(self, report, folder):
        with open(os.path.join(folder, "report.json")) as f:
            self.assertEqual(plain(report), json.load(f))

    def test_stored_predictions_equal_cpsim_eval(self):
        for protocol, folder, rotations in (("centerpose", "report_centerpose", 100),
                                            ("strict", "report_strict", 24)):
            with tempfile.TemporaryDirectory() as out:
                report = cpsim.evaluate(fixture_path("pred_synthetic"), fixture_path("data"), protocol=protocol,
                                        symmetric_rotations=rotations, out=out)
                self.check_report(report, fixture_path(folder))
                for name in ("report.json", "report.md", "report.csv", "records.jsonl"):
                    with open(os.path.join(out, name), "rb") as a, open(fixture_path(folder, name), "rb") as b:
                        self.assertEqual(a.read(), b.read(), name)

    def test_in_memory_predictions(self):
        preds = cpsim.read_predictions(fixture_path("pred_synthetic"))
        self.check_report(cpsim.evaluate(preds, fixture_path("data")), fixture_path("report_centerpose"))
        ds = cpsim.Dataset(fixture_path("data"))
        annotations = [ds.annotation(p["frame_index"]) for p in preds]
        self.check_report(cpsim.evaluate(preds, annotations), fixture_path("report_centerpose"))
        with tempfile.TemporaryDirectory() as out:
            cpsim.write_predictions(os.path.join(out, "pred"), preds)
            self.assertEqual(read_jsonl(os.path.join(out, "pred", "predictions.jsonl")),
                             read_jsonl(fixture_path("pred_synthetic", "predictions.jsonl")))
        with self.assertRaises(cpsim.InputError):
            cpsim.evaluate(preds, fixture_path("data"), protocol="nearest")


if __name__ == "__main__":
    unittest.main()
