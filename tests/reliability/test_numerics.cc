// Numerics at the CLI level (docs/reliability.md, item 2): degenerate inputs give
// defined results or defined failures, and no report or prediction file ever
// carries NaN or infinity. The modules' own tests (tests/pose, tests/eval) cover
// PnP, IoU and AP on degenerate values; here the whole chain runs through the
// real binary: empty datasets, predictions that all failed, no detections, no
// counted frame, degenerate heads (all keypoints on one point or one line),
// microscopic boxes, and each protocol and scale method.
#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

#include "tests/reliability/fixture.h"

namespace cpsim::reliability {
namespace {

// Keys whose value may legitimately be null in an eval report: undefined APs and
// means (no GT, nothing matched) are null by contract (report_io.h).
const std::set<std::string> kNullableReportKeys = {
    "ap_iou_50", "mean_error_2d", "ap_azimuth_15", "ap_elevation_10", "mean_error_2d_all", "ap", "mean"};

std::string LastKey(const std::string& path) {
  const auto dot = path.find_last_of('.');
  std::string k = dot == std::string::npos ? path : path.substr(dot + 1);
  const auto br = k.find('[');
  return br == std::string::npos ? k : k.substr(0, br);
}

// Checks the four report files of `dir`: no NaN/Inf anywhere, JSON parses, nulls
// only where the report contract allows them, every records line parses.
void ExpectCleanReport(const fs::path& dir) {
  SCOPED_TRACE("report " + dir.string());
  for (const char* f : {"report.md", "report.csv", "report.json", "records.jsonl"}) {
    ASSERT_TRUE(fs::exists(dir / f)) << f;
    const std::string text = ReadText(dir / f);
    EXPECT_FALSE(HasNonFiniteText(text)) << f << " spells a NaN or infinity";
  }
  const OJson j = ReadJson(dir / "report.json");
  EXPECT_EQ(FirstNonFinite(j), "");
  std::vector<std::string> nulls;
  NullPaths(j, &nulls);
  for (const auto& p : nulls)
    EXPECT_TRUE(kNullableReportKeys.count(LastKey(p))) << "unexpected null at " << p;
  std::istringstream records(ReadText(dir / "records.jsonl"));
  int n = 0;
  for (std::string line; std::getline(records, line); ++n) {
    const OJson r = OJson::parse(line);
    if (r.value("type", "") != "prediction" || r.value("outcome", "") != "matched") continue;
    // A matched prediction has every metric measured: nothing may be null.
    std::vector<std::string> rn;
    NullPaths(r, &rn);
    EXPECT_TRUE(rn.empty()) << "null in a matched record: " << rn.front() << " in " << line.substr(0, 300);
  }
  EXPECT_GE(n, 1) << "records.jsonl has no header line";
}

// Checks a prediction folder: every number finite, no null, known statuses.
// Returns the pose statuses seen.
std::multiset<std::string> ExpectCleanPredictions(const fs::path& dir) {
  SCOPED_TRACE("predictions " + dir.string());
  std::multiset<std::string> statuses;
  const std::string text = ReadText(dir / "predictions.jsonl");
  EXPECT_FALSE(HasNonFiniteText(text));
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    const OJson f = OJson::parse(line);
    std::vector<std::string> nulls;
    NullPaths(f, &nulls);
    EXPECT_TRUE(nulls.empty()) << "null at " << nulls.front();
    for (const auto& o : f["objects"]) statuses.insert(o["pose_status"].get<std::string>());
  }
  for (const auto& s : statuses) {
    EXPECT_TRUE(std::set<std::string>(
                    {"ok", "too_few_points", "solver_failed", "behind_camera", "post_check", "not_run"})
                    .count(s))
        << s;
  }
  return statuses;
}

fs::path CaseDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / "cpsim_tests" /
                     ("reliability_numerics." + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  const Fixture& fx = GetFixture();
  CopyTree(fx.ds(), d / "ds");
  CopyTree(fx.pred(), d / "pred");
  CopyTree(fx.heads(), d / "heads");
  return d;
}

std::vector<std::string> EvalArgs(const std::string& protocol, const std::string& out) {
  return {"eval", "--data", "ds", "--pred", "pred", "--out", out, "--protocol", protocol};
}

// Rewrites every line of pred/predictions.jsonl.
template <typename Fn>
void EditAllPredictions(const fs::path& dir, Fn&& fn) {
  const fs::path file = dir / "pred/predictions.jsonl";
  std::istringstream in(ReadText(file));
  std::string out;
  for (std::string line; std::getline(in, line);) {
    OJson j = OJson::parse(line);
    fn(j);
    out += j.dump() + "\n";
  }
  WriteText(file, out);
}

TEST(Numerics, EmptyDatasetGivesNullAPsNotNaN) {
  const fs::path d = CaseDir("empty");
  fs::remove_all(d / "ds/frames");
  EditJson(d / "ds/manifest.json", [](OJson& j) { j["frame_count"] = 0; });
  fs::remove_all(d / "pred");
  ASSERT_TRUE(RunOk({"infer", "--data", "ds", "--heads", "oracle", "--out", "pred"}, d));
  EXPECT_EQ(ReadText(d / "pred/predictions.jsonl"), "");
  for (const char* protocol : {"centerpose", "objectron", "strict"}) {
    const std::string out = std::string("report_") + protocol;
    ASSERT_TRUE(RunOk(EvalArgs(protocol, out), d));
    ExpectCleanReport(d / out);
    const OJson j = ReadJson(d / out / "report.json");
    EXPECT_EQ(j["frames"], 0);
    // Nothing to average: the mean row's headline is undefined (null), not 0.
    EXPECT_TRUE(j["mean"]["headline"]["ap_iou_50"].is_null()) << j["mean"]["headline"].dump();
    EXPECT_TRUE(j["mean"]["headline"]["mean_error_2d"].is_null());
  }
}

TEST(Numerics, AllPosesFailedGivesZeroAP) {
  const fs::path d = CaseDir("all_failed");
  int detections = 0;
  EditAllPredictions(d, [&](OJson& f) {
    for (auto& o : f["objects"]) {
      ++detections;
      o["pose_status"] = "solver_failed";
      o["cam_from_object"] = {{"quaternion_xyzw", {0.0, 0.0, 0.0, 1.0}}, {"translation", {0.0, 0.0, 0.0}}};
      o["location"] = {0.0, 0.0, 0.0};
      o["quaternion_xyzw"] = {0.0, 0.0, 0.0, 1.0};
      o["kps_pnp"] = OJson::array();
      o["kps_3d_cam"] = OJson::array();
      for (int i = 0; i < 9; ++i) {
        o["kps_pnp"].push_back({0.0, 0.0});
        o["kps_3d_cam"].push_back({0.0, 0.0, 0.0});
      }
      o["scale_ok"] = false;
    }
  });
  ASSERT_GE(detections, 1);
  for (const char* protocol : {"centerpose", "objectron", "strict"}) {
    const std::string out = std::string("report_") + protocol;
    ASSERT_TRUE(RunOk(EvalArgs(protocol, out), d));
    ExpectCleanReport(d / out);
    const OJson j = ReadJson(d / out / "report.json");
    ASSERT_EQ(j["categories"].size(), 1u);
    const OJson& mug = j["categories"][0];
    // GT exist and no prediction is a true positive: AP is exactly 0 (a defined result).
    EXPECT_EQ(mug["headline"]["ap_iou_50"], 0.0) << protocol;
    EXPECT_EQ(mug["predictions"]["pose_failed"], detections) << protocol;
    EXPECT_EQ(mug["predictions"]["matched"], 0) << protocol;
    // No matched prediction: the reference's mean 2D error is undefined.
    EXPECT_TRUE(mug["headline"]["mean_error_2d"].is_null()) << protocol;
  }
}

TEST(Numerics, NoDetectionsGivesZeroAP) {
  const fs::path d = CaseDir("no_detections");
  EditAllPredictions(d, [](OJson& f) { f["objects"] = OJson::array(); });
  ASSERT_TRUE(RunOk(EvalArgs("centerpose", "report"), d));
  ExpectCleanReport(d / "report");
  const OJson j = ReadJson(d / "report/report.json");
  const OJson& mug = j["categories"][0];
  EXPECT_EQ(mug["headline"]["ap_iou_50"], 0.0);
  EXPECT_EQ(mug["predictions"]["evaluated"], 0);
  EXPECT_EQ(mug["frames"]["frames_counted"], 3);
}

TEST(Numerics, NoCountedFrameGivesUndefinedAP) {
  const fs::path d = CaseDir("no_counted_frame");
  for (const auto& e : fs::directory_iterator(d / "ds/frames")) {
    if (e.path().extension() != ".json") continue;
    EditJson(e.path(), [](OJson& j) {
      for (auto& o : j["objects"]) o["visible_fraction"] = 0.0;  // every GT below the visibility threshold
    });
  }
  ASSERT_TRUE(RunOk(EvalArgs("centerpose", "report"), d));
  ExpectCleanReport(d / "report");
  const OJson j = ReadJson(d / "report/report.json");
  const OJson& mug = j["categories"][0];
  EXPECT_EQ(mug["frames"]["frames_counted"], 0);
  EXPECT_TRUE(mug["headline"]["ap_iou_50"].is_null())
      << "no GT in counted frames: AP must be n/a, not a number";
}

TEST(Numerics, MicroscopicAndFlatPredictedBoxes) {
  const fs::path d = CaseDir("degenerate_boxes");
  int line = 0;
  EditAllPredictions(d, [&](OJson& f) {
    for (auto& o : f["objects"]) {
      if (o["pose_status"] != "ok") continue;
      auto& k = o["kps_3d_cam"];
      const double cz = k[0][2].get<double>();
      for (auto& p : k) {
        if (line == 0) {
          // Shrink the box about its centre to 1e-12 of its size (IoU with a point-like box).
          for (int a = 0; a < 3; ++a)
            p[a] = k[0][a].get<double>() + 1e-12 * (p[a].get<double>() - k[0][a].get<double>());
        } else {
          p[2] = cz;  // a flat box (zero volume)
        }
      }
      if (line == 0)
        o["dims"] = {1e-12 * o["dims"][0].get<double>(), 1e-12 * o["dims"][1].get<double>(),
                     1e-12 * o["dims"][2].get<double>()};
    }
    ++line;
  });
  for (const char* protocol : {"centerpose", "strict"}) {
    const std::string out = std::string("report_") + protocol;
    ASSERT_TRUE(RunOk(EvalArgs(protocol, out), d));
    ExpectCleanReport(d / out);
  }
}

// Heads whose decoded keypoints are degenerate: all 8 displacement points on the
// centre (hps = 0), or all on one horizontal line; no vertex heatmap peaks.
void WriteDegenerateHeads(const fs::path& heads_dir, bool collinear) {
  const int g = 128;
  for (const auto& e : fs::directory_iterator(heads_dir / "tiny")) {
    const fs::path f = e.path();
    std::vector<float> hm(g * g, 0.0f), wh(2 * g * g, 8.0f), hps(16 * g * g, 0.0f), reg(2 * g * g, 0.0f),
        hm_hp(8 * g * g, 0.0f), hp_offset(2 * g * g, 0.0f), scale(3 * g * g, 1.0f);
    hm[64 * g + 64] = 0.9f;
    if (collinear) {
      for (int j = 0; j < 8; ++j) hps[(2 * j) * g * g + 64 * g + 64] = static_cast<float>(j) - 3.5f;
    }
    WriteText(f / "hm.npy", NpyBytes(1, g, g, hm));
    WriteText(f / "wh.npy", NpyBytes(2, g, g, wh));
    WriteText(f / "hps.npy", NpyBytes(16, g, g, hps));
    WriteText(f / "reg.npy", NpyBytes(2, g, g, reg));
    WriteText(f / "hm_hp.npy", NpyBytes(8, g, g, hm_hp));
    WriteText(f / "hp_offset.npy", NpyBytes(2, g, g, hp_offset));
    WriteText(f / "scale.npy", NpyBytes(3, g, g, scale));
  }
}

void RunDegenerateHeads(bool collinear) {
  const fs::path d = CaseDir(collinear ? "collinear_heads" : "coincident_heads");
  WriteDegenerateHeads(d / "heads", collinear);
  int k = 0;
  for (const char* strategy : {"displacement", "disp_heatmap", "heatmap", "sampling"}) {
    for (const char* scale : {"plane", "depth", "none"}) {
      SCOPED_TRACE(std::string(strategy) + ", scale " + scale);
      const std::string pred = "pred_" + std::to_string(k), report = "report_" + std::to_string(k);
      ++k;
      ASSERT_TRUE(RunOk({"infer", "--data", "ds", "--heads", "npy:heads", "--strategy", strategy, "--scale",
                         scale, "--out", pred},
                        d));
      const auto statuses = ExpectCleanPredictions(d / pred);
      if (std::string(strategy) != "heatmap") {
        EXPECT_EQ(statuses.size(), 3u) << "one detection per frame expected";  // the single hm peak
      }
      if (std::string(strategy) == "displacement" || std::string(strategy) == "disp_heatmap") {
        // The 8 PnP points are one point (or one line): no pose may be reported as found.
        EXPECT_EQ(statuses.count("ok"), 0u) << "a pose from degenerate keypoints was reported ok";
      }
      ASSERT_TRUE(RunOk({"eval", "--data", "ds", "--pred", pred, "--out", report}, d));
      ExpectCleanReport(d / report);
    }
  }
}

TEST(Numerics, CoincidentKeypointsGiveDefinedPoses) { RunDegenerateHeads(false); }
TEST(Numerics, CollinearKeypointsGiveDefinedPoses) { RunDegenerateHeads(true); }

}  // namespace
}  // namespace cpsim::reliability
