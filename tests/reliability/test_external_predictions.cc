// External predictions (pipeline/core/external_prediction.h, docs/formats.md
// "External predictions"): another pipeline's detections, in the minimal format,
// evaluated by `cpsim eval`.
//
// Cross-check: cpsim's own predictions of the reliability fixture (oracle heads,
// PnP, ground-plane scale), restricted to the detections whose pose and scale
// succeeded, are written once in cpsim's format and three times in the external
// one (pose + dims; keypoints_3d; pose + dims + the keypoints_2d cpsim
// reprojected). All four must give the same report: the external reader
// reconstructs exactly what the metrics read (the box, its keypoints and their
// projection with the frame's intrinsics). With units "unit_height" the metrics
// that need metric scale fail as documented while the 2D ones are unchanged.
// Bad input: the table of cases, each one line, exit 2, nothing written.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "pipeline/core/camera.h"
#include "pipeline/core/external_prediction.h"
#include "pipeline/core/prediction.h"
#include "tests/reliability/bad_case.h"

namespace cpsim::reliability {
namespace {

// The fixture's predictions, only detections with pose and scale ok.
std::vector<FramePrediction> GoodPredictions() {
  std::vector<FramePrediction> frames = ReadPredictions(GetFixture().pred());
  for (FramePrediction& f : frames) {
    std::vector<PredictedObject> keep;
    for (const PredictedObject& p : f.objects) {
      if (p.PoseOk() && p.scale_ok) keep.push_back(p);
    }
    f.objects = keep;
  }
  return frames;
}

enum class Form { kPoseDims, kKeypoints3d, kWithKeypoints2d };

// The external form of `frames`, as an outside tool would write it (JSON by hand,
// not WriteExternalPredictions, so that the reader is checked on text it did not write).
void WriteExternal(const fs::path& dir, const std::vector<FramePrediction>& frames, Form form,
                   const std::string& units = "metres") {
  fs::create_directories(dir);
  WriteJson(
      dir / "meta.json",
      OJson{{"format", "cpsim-external-predictions"}, {"version", 1}, {"units", units}, {"source", "test"}});
  std::string lines;
  for (const FramePrediction& f : frames) {
    OJson j{{"dataset", f.dataset}, {"frame_index", f.frame_index}, {"objects", OJson::array()}};
    for (const PredictedObject& p : f.objects) {
      OJson o{{"score", p.score}};
      if (form == Form::kKeypoints3d) {
        o["keypoints_3d"] = ToJson(p.kps_3d_cam);
      } else {
        o["pose"] = ToJson(p.cam_from_object);
        o["dims"] = ToJson(p.dims);
      }
      if (form == Form::kWithKeypoints2d) o["keypoints_2d"] = ToJson(p.kps_pnp);
      j["objects"].push_back(o);
    }
    lines += j.dump() + "\n";
  }
  WriteText(dir / "predictions.jsonl", lines);
}

// report.json's per-category results (everything but provenance).
OJson Categories(const fs::path& report) { return ReadJson(report / "report.json").at("categories"); }

TEST(ExternalPredictions, GiveTheSameReportAsCpsimsOwn) {
  const Fixture& fx = GetFixture();
  const fs::path dir =
      fs::temp_directory_path() / "cpsim_tests" / ("external_same." + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::vector<FramePrediction> frames = GoodPredictions();
  size_t objects = 0;
  for (const auto& f : frames) objects += f.objects.size();
  ASSERT_GE(objects, 2u) << "the fixture needs detections with pose and scale";
  WritePredictions(dir / "own", ReadPredictionMeta(fx.pred()), frames);
  WriteExternal(dir / "pose", frames, Form::kPoseDims);
  WriteExternal(dir / "kps", frames, Form::kKeypoints3d);
  WriteExternal(dir / "kps2d", frames, Form::kWithKeypoints2d);
  WriteExternal(dir / "unit", frames, Form::kPoseDims, "unit_height");
  for (const char* name : {"own", "pose", "kps", "kps2d", "unit"}) {
    ASSERT_TRUE(RunOk({"eval", "--data", fx.ds().string(), "--pred", (dir / name).string(), "--out",
                       (dir / (std::string("report_") + name)).string()}));
  }
  const OJson own = Categories(dir / "report_own");
  ASSERT_FALSE(own.empty());
  // The same numbers to 1e-9: the external reader recomputes the box's
  // keypoints and their projection from the written pose, which can differ from
  // cpsim's own values in the last bits (means of about 1e-8 agree to 1e-17).
  std::function<void(const OJson&, const OJson&, const std::string&)> near =
      [&](const OJson& a, const OJson& b, const std::string& at) {
        ASSERT_EQ(a.is_number(), b.is_number()) << at;
        if (a.is_number()) {
          EXPECT_NEAR(a.get<double>(), b.get<double>(), 1e-9) << at;
          return;
        }
        ASSERT_EQ(a.type(), b.type()) << at;
        if (a.is_array() || a.is_object()) {
          ASSERT_EQ(a.size(), b.size()) << at;
          for (auto it = a.begin(), jt = b.begin(); it != a.end(); ++it, ++jt) {
            near(*it, *jt, at + "/" + (a.is_object() ? it.key() : std::string("[]")));
          }
        } else {
          EXPECT_EQ(a, b) << at;
        }
      };
  for (const char* name : {"pose", "kps", "kps2d"}) {
    SCOPED_TRACE(name);
    near(Categories(dir / (std::string("report_") + name)), own, "categories");
  }
  // unit_height: no metric scale. The 2D error is the same; the 3D IoU is not
  // measured as metric under the default (centerpose) protocol's rules.
  const OJson unit = Categories(dir / "report_unit");
  ASSERT_EQ(unit.size(), own.size());
  near(unit[0].at("metrics").at("error_2d"), own[0].at("metrics").at("error_2d"), "error_2d");
}

// A valid external folder ext/ made from the case's pred/, then `edit` applied to
// its first line's first object (or to the meta / the whole file).
std::function<void(const fs::path&)> External(std::function<void(OJson& line)> edit_line) {
  return [edit_line](const fs::path& dir) {
    WriteExternal(dir / "ext", ReadPredictions(dir / "pred"), Form::kPoseDims);
    if (edit_line) EditJsonLine(dir / "ext/predictions.jsonl", 0, edit_line);
  };
}
std::function<void(const fs::path&)> ExternalMeta(std::function<void(OJson&)> edit) {
  return [edit](const fs::path& dir) {
    WriteExternal(dir / "ext", ReadPredictions(dir / "pred"), Form::kPoseDims);
    EditJson(dir / "ext/meta.json", edit);
  };
}
std::vector<std::string> EvalExternal() { return {"eval", "--data", "ds", "--pred", "ext", "--out", "out"}; }

OJson& First(OJson& line) { return line.at("objects").at(0); }

TEST(ExternalPredictions, BadInputIsOneLineAndNothingIsWritten) {
  const std::string jl = "ext/predictions.jsonl:1";
  std::vector<BadCase> cases = {
      {"unknown_key", External([](OJson& l) { First(l)["colour"] = "red"; }), EvalExternal(), {jl, "colour"}},
      {"pose_and_keypoints",
       External([](OJson& l) { First(l)["keypoints_3d"] = OJson::array(); }),
       EvalExternal(),
       {jl, "exactly one"}},
      {"no_box",
       External([](OJson& l) {
         First(l).erase("pose");
         First(l).erase("dims");
       }),
       EvalExternal(),
       {jl, "pose"}},
      {"score_above_one", External([](OJson& l) { First(l)["score"] = 1.5; }), EvalExternal(), {jl, "score"}},
      {"score_missing", External([](OJson& l) { First(l).erase("score"); }), EvalExternal(), {jl, "score"}},
      {"not_a_unit_quaternion",
       External([](OJson& l) {
         First(l)["pose"]["quaternion_xyzw"] = OJson::array({0, 0, 0, 2});
       }),
       EvalExternal(),
       {jl, "quaternion_xyzw"}},
      {"behind_the_camera",
       External([](OJson& l) { First(l)["pose"]["translation"][2] = -1.0; }),
       EvalExternal(),
       {jl, "front of the camera"}},
      {"zero_side", External([](OJson& l) { First(l)["dims"][1] = 0.0; }), EvalExternal(), {jl, "dims"}},
      {"huge_side", External([](OJson& l) { First(l)["dims"][0] = 1e300; }), EvalExternal(), {jl, "dims"}},
      {"not_a_cuboid",
       External([](OJson& l) {
         OJson& o = First(l);
         // The box's own keypoints, one corner moved by a tenth of the box.
         Box3 b;
         b.target_from_box.rotation = Eigen::Quaterniond(
             o["pose"]["quaternion_xyzw"][3].get<double>(), o["pose"]["quaternion_xyzw"][0].get<double>(),
             o["pose"]["quaternion_xyzw"][1].get<double>(), o["pose"]["quaternion_xyzw"][2].get<double>());
         b.target_from_box.translation =
             Vec3(o["pose"]["translation"][0].get<double>(), o["pose"]["translation"][1].get<double>(),
                  o["pose"]["translation"][2].get<double>());
         b.dims = Vec3(o["dims"][0].get<double>(), o["dims"][1].get<double>(), o["dims"][2].get<double>());
         Keypoints3 k = b.Keypoints();
         k[3] += Vec3(0.1 * b.dims.maxCoeff(), 0.0, 0.0);
         o.erase("pose");
         o.erase("dims");
         o["keypoints_3d"] = ToJson(k);
       }),
       EvalExternal(),
       {jl, "keypoints_3d", "box"}},
      {"keypoints_2d_eight",
       External([](OJson& l) {
         OJson k = OJson::array();
         for (int i = 0; i < 8; ++i) k.push_back(OJson::array({1.0, 2.0}));
         First(l)["keypoints_2d"] = k;
       }),
       EvalExternal(),
       {jl, "keypoints_2d"}},
      {"dataset_climbs_out",
       External([](OJson& l) { l["dataset"] = "../tiny"; }),
       EvalExternal(),
       {jl, "dataset"}},
      {"unknown_dataset",
       External([](OJson& l) { l["dataset"] = "other"; }),
       EvalExternal(),
       {"ext/predictions.jsonl", "entry 1", "other"}},
      {"frame_twice", External([](OJson& l) { l["frame_index"] = 1; }), EvalExternal(), {"given before"}},
      {"units_unknown",
       ExternalMeta([](OJson& m) { m["units"] = "mm"; }),
       EvalExternal(),
       {"meta.json", "units"}},
      {"version_unknown",
       ExternalMeta([](OJson& m) { m["version"] = 2; }),
       EvalExternal(),
       {"meta.json", "version"}},
      {"format_unknown",
       ExternalMeta([](OJson& m) { m["format"] = "dope"; }),
       EvalExternal(),
       {"meta.json", "cpsim-external-predictions"}},
      {"meta_unknown_key",
       ExternalMeta([](OJson& m) { m["frame"] = "camera"; }),
       EvalExternal(),
       {"meta.json", "frame"}},
  };
  RunCases(cases, "external");
}

}  // namespace
}  // namespace cpsim::reliability
