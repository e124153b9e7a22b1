// Calibration (pipeline/calibrate): the known-answer case (heads of the
// synthetic network with chosen parameters, calibrated back, recover them
// within their stated uncertainty), a planted error the model has no term for,
// and the preset file (round trip, strict reader, synthetic:FILE).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>

#include "pipeline/calibrate/calibrate.h"
#include "pipeline/core/error.h"
#include "pipeline/core/random.h"
#include "pipeline/heads/head_source.h"
#include "tests/heads/annotation_builder.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

// Hand-made frames with known, varied conditions: 1 to 3 boxes per frame at
// random places, sizes and yaws (half with a square footprint, so yaw flips
// apply), random corner flags, visible and truncation fractions. The
// synthetic network reads only these numbers and the projected geometry.
std::vector<FrameAnnotation> KnownFrames(int count) {
  std::vector<FrameAnnotation> frames;
  const Intrinsics K = testing::MakeIntrinsics(640, 480, 560.0);
  for (int f = 0; f < count; ++f) {
    Rng r(SeedFor(42, "calibrate.test", {static_cast<std::uint64_t>(f)}));
    std::vector<ObjectAnnotation> objects;
    const int n = 1 + static_cast<int>(r.UniformInt(3));
    for (int k = 0; k < n; ++k) {
      const double z = r.Uniform(1.2, 6.0);  // far ones are small (miss_small)
      const Vec3 t(r.Uniform(-0.45, 0.45) * z, r.Uniform(-0.45, 0.45) * z, z);
      const bool square = r.Uniform() < 0.5;
      const double x = r.Uniform(0.2, 0.4);
      const Vec3 dims(x, r.Uniform(0.2, 0.45), square ? x : x * r.Uniform(1.4, 2.0));
      ObjectAnnotation o = testing::MakeObject(K, t, dims, r.Uniform(0, 360), r.Uniform(10, 40), 1 + k);
      for (int i = 1; i < kNumKeypoints; ++i) {
        KeypointFlags& fl = o.keypoint_flags[static_cast<size_t>(i)];
        fl.occluded = r.Uniform() < 0.25;
        fl.self_occluded = r.Uniform() < 0.3;
        fl.supported = r.Uniform() < 0.7;
      }
      o.visible_fraction = r.Uniform() < 0.5 ? 1.0 : r.Uniform(0.2, 1.0);
      o.truncation_fraction = r.Uniform() < 0.6 ? 0.0 : r.Uniform(0.0, 0.6);
      objects.push_back(o);
    }
    frames.push_back(testing::MakeFrame(K, objects, f));
  }
  return frames;
}

SyntheticNetworkOptions Truth() {
  SyntheticNetworkOptions t = SyntheticPreset("typical");
  t.seed = 77;
  t.miss_base = 0.06;
  t.miss_occluded = 0.4;
  t.miss_truncated = 0.5;
  t.miss_small = 0.35;
  t.score_mean = 0.68;
  t.score_occluded = 0.25;
  t.score_sigma = 0.06;
  t.center_sigma = 0.5;
  t.wh_sigma = 0.12;
  t.disp_sigma = 0.045;
  t.vertex_sigma = 0.6;
  t.vertex_score_mean = 0.75;
  t.vertex_score_sigma = 0.08;
  t.missing_base = 0.05;
  t.missing_occluded = 0.6;
  t.missing_self_occluded = 0.35;
  t.missing_unsupported = 0.25;
  t.outside_peak = 0.2;
  t.weak_factor = 0.65;
  t.dims_sigma = 0.1;
  t.yaw_flip = 0.2;
  t.yaw_flip_heatmap = 0.5;
  t.fp_rate = 0.8;
  t.fp_near_object = 0.5;
  t.fp_score_min = 0.3;
  t.fp_score_max = 0.6;
  t.heatmap_noise = 0.06;
  return t;
}

struct Measured {
  std::vector<FrameAnnotation> frames;
  std::vector<LetterboxTransform> transforms;
  CalibrationSamples samples;
};

// `edit` changes the heads before they are measured (a planted error).
Measured MeasureSynthetic(const SyntheticNetworkOptions& truth, int count, const CalibrationOptions& o,
                          void (*edit)(Heads*) = nullptr) {
  Measured m;
  m.frames = KnownFrames(count);
  const SyntheticNetwork net(truth);
  for (const auto& f : m.frames) {
    const LetterboxTransform tr = LetterboxTransform::Make(640, 480, 256, 256);
    Heads h = net.Run(f, tr);
    if (edit != nullptr) edit(&h);
    m.transforms.push_back(tr);
    m.samples.Append(MeasureFrame(f, h, SyntheticPreset(o.base), o));
  }
  return m;
}

TEST(CalibrateKnownAnswer, RecoversEveryParameterWithinItsStatedUncertainty) {
  CalibrationOptions o;
  o.threads = 2;
  const SyntheticNetworkOptions truth = Truth();
  const Measured m = MeasureSynthetic(truth, 400, o);
  const CalibrationResult r = Calibrate(m.samples, m.frames, m.transforms, o);
  const std::set<std::string> fixed = {"small_size", "score_min", "dims_thin_power", "yaw_flip_tolerance"};
  int measured = 0;
  for (const FittedParameter& p : r.fit.parameters) {
    if (fixed.count(p.name)) {
      EXPECT_FALSE(p.measured) << p.name;
      continue;
    }
    ASSERT_TRUE(p.measured) << p.name << ": " << p.note;
    ++measured;
    const double want = GetSyntheticParameter(truth, p.name);
    EXPECT_GT(p.se, 0.0) << p.name;
    // The uncertainty must be informative (not a blanket error bar) ...
    EXPECT_LT(p.se, 0.3 * std::max(want, 0.1)) << p.name << " se " << p.se;
    // ... and cover the truth: within 3 standard errors.
    EXPECT_LE(std::abs(p.value - want), 3.0 * p.se)
        << p.name << ": fitted " << p.value << " +- " << p.se << " (closed form " << p.closed_form
        << "), truth " << want << ", n " << p.n;
  }
  EXPECT_EQ(measured, 27);
  // The synthetic network expresses everything it does itself.
  for (const DiagnosticStatistic& d : r.fit.diagnostics) {
    EXPECT_FALSE(d.Differs()) << d.name << ": real " << d.real << " +- " << d.real_se << ", model " << d.model
                              << " +- " << d.model_se;
  }
}

TEST(CalibrateKnownAnswer, ClosedFormAloneIsBiasedWhereMeasurementLosesPeaks) {
  // Without the simulation-based correction the fp rate is under-estimated:
  // false peaks next to an object merge with its peak. The corrected fit is
  // nearer the truth (the reason for the correction).
  CalibrationOptions o;
  o.threads = 2;
  SyntheticNetworkOptions truth = Truth();
  truth.fp_rate = 2.0;
  truth.fp_near_object = 1.0;
  const Measured m = MeasureSynthetic(truth, 200, o);
  const CalibrationResult r = Calibrate(m.samples, m.frames, m.transforms, o);
  for (const auto& p : r.fit.parameters) {
    if (p.name != "fp_rate") continue;
    EXPECT_LT(p.closed_form, 2.0 - 2.0 * p.se) << p.closed_form;
    EXPECT_LT(std::abs(p.value - 2.0), std::abs(p.closed_form - 2.0));
  }
}

void ShiftCentreOffsets(Heads* h) {
  for (size_t k = 0; k < h->reg.plane_size(); ++k) h->reg.channel(0)[k] += 0.35f;
}

TEST(CalibrateKnownAnswer, ReportsAnErrorTheModelHasNoTermFor) {
  CalibrationOptions o;
  o.threads = 2;
  const Measured m = MeasureSynthetic(Truth(), 200, o, &ShiftCentreOffsets);
  const CalibrationResult r = Calibrate(m.samples, m.frames, m.transforms, o);
  bool found = false;
  for (const auto& d : r.fit.diagnostics) {
    if (d.name == "centre_bias_x") {
      found = true;
      EXPECT_TRUE(d.Differs()) << d.real << " vs " << d.model;
      EXPECT_NEAR(d.real, 0.35, 4 * d.real_se);
    }
    if (d.name == "centre_bias_y") {
      EXPECT_FALSE(d.Differs());
    }
  }
  EXPECT_TRUE(found);
  const std::string md = CalibrationReportMarkdown(r, "planted");
  EXPECT_NE(md.find("no term for: `centre_bias_x`"), std::string::npos) << md;
}

TEST(CalibrateMeasure, OracleHeadsHaveNoErrors) {
  CalibrationOptions o;
  const auto frames = KnownFrames(30);
  CalibrationSamples s;
  for (const auto& f : frames) {
    const auto tr = LetterboxTransform::Make(640, 480, 256, 256);
    s.Append(MeasureFrame(f, EncodeOracle(f, tr), SyntheticPreset("typical"), o));
  }
  ASSERT_GT(s.centres.size(), 30u);
  for (const auto& c : s.centres) {
    ASSERT_TRUE(c.found);
    EXPECT_FALSE(c.yaw_flipped);
    EXPECT_DOUBLE_EQ(c.score, 1.0);
    EXPECT_NEAR(c.centre_error.norm(), 0.0, 1e-5);
    EXPECT_NEAR(c.log_wh_error.norm(), 0.0, 1e-5);
    for (const Vec2& e : c.disp_error) EXPECT_NEAR(e.norm(), 0.0, 1e-5);
    EXPECT_NEAR(c.dims_log_error.norm(), 0.0, 1e-5);
  }
  // hp_offset is shared by the 8 channels: where two corners of a small object
  // fall into one cell, one of them reads the other's sub-cell offset (< 1 cell
  // per axis); every other corner is exact.
  size_t exact = 0;
  for (const auto& v : s.vertices) {
    EXPECT_TRUE(v.found);
    EXPECT_LT(v.error.cwiseAbs().maxCoeff(), 1.0);
    exact += v.error.norm() < 1e-5 ? 1 : 0;
  }
  EXPECT_GT(static_cast<double>(exact), 0.9 * static_cast<double>(s.vertices.size()));
  for (bool b : s.outside) EXPECT_FALSE(b);
  for (int n : s.fp_per_frame) EXPECT_EQ(n, 0);
  EXPECT_EQ(s.bg_hm_sum, 0.0);
}

// ---------------------------------------------------------------------------
// Preset files.

TEST(PresetFile, CalibratedPresetRoundTripsAndDrivesTheHeadSource) {
  CalibrationOptions o;
  o.refine_rounds = 0;
  const Measured m = MeasureSynthetic(Truth(), 40, o);
  const CalibrationResult r = Calibrate(m.samples, m.frames, m.transforms, o);
  const SyntheticPresetFile p = CalibrationPreset(r, "test \"preset\"");
  const std::string text = SyntheticPresetFileText(p);
  EXPECT_TRUE(LooksLikeSyntheticPresetFile(text));
  const SyntheticPresetFile back = ParseSyntheticPresetFile(text, "p.yaml");
  EXPECT_EQ(back.description, "test \"preset\"");
  EXPECT_EQ(back.options.ToOverrideString(), p.options.ToOverrideString());
  EXPECT_EQ(back.uncertainty.size(), p.uncertainty.size());
  // synthetic:FILE runs exactly the file's options.
  const auto dir = testing::TestTempDir();
  const auto file = dir / "calibrated.yaml";
  std::ofstream(file) << text;
  const HeadSourceSpec spec = ParseHeadSourceSpec("synthetic:" + file.string());
  EXPECT_EQ(spec.preset_file, file);
  EXPECT_EQ(spec.ToString(), "synthetic:" + file.string());
  HeadSourceOptions ho;
  ho.seed = 9;
  const auto src = MakeHeadSource(spec, ho);
  SyntheticNetworkOptions want = back.options;
  want.seed = 9;
  const FrameAnnotation f = testing::OneBoxFrame(640, 480);
  HeadRequest req;
  req.annotation = &f;
  EXPECT_TRUE(src->Produce(req) == SyntheticNetwork(want).Run(f, LetterboxTransform::CenterPose(640, 480)));
}

TEST(PresetFile, BaseFillsUnlistedParameters) {
  const auto p = ParseSyntheticPresetFile(
      "format: cpsim-synthetic-preset\nversion: 1\nbase: hard\nparameters:\n  disp_sigma: 0.01\n", "p.yaml");
  SyntheticNetworkOptions want = SyntheticPreset("hard");
  want.disp_sigma = 0.01;
  EXPECT_EQ(p.options.ToOverrideString(), want.ToOverrideString());
  EXPECT_EQ(p.listed, std::vector<std::string>{"disp_sigma"});
}

TEST(PresetFile, BadFilesGetOneLineNamingFileAndKey) {
  const std::string head = "format: cpsim-synthetic-preset\nversion: 1\nbase: typical\n";
  auto expect = [](const std::string& text, const std::string& key, const std::string& needle) {
    try {
      ParseSyntheticPresetFile(text, "bad.yaml");
      ADD_FAILURE() << text;
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
      EXPECT_EQ(msg.rfind("bad.yaml:", 0), 0u) << msg;
      EXPECT_NE(msg.find(key), std::string::npos) << msg;
      EXPECT_NE(msg.find(needle), std::string::npos) << msg;
    }
  };
  expect(head + "parameters:\n  disp_sigmaa: 0.1\n", "parameters.disp_sigmaa", "unknown key");
  expect(head + "parameters:\n  disp_sigma: 2\n", "parameters.disp_sigma", "[0, 1]");
  expect(head + "parameters:\n  disp_sigma: abc\n", "parameters.disp_sigma", "a finite number");
  expect(head + "parameters:\n  disp_sigma: nan\n", "parameters.disp_sigma", "a finite number");
  expect(head + "parameters:\n  disp_sigma: [1]\n", "parameters.disp_sigma", "a number");
  expect(head + "parameters:\n  disp_sigma: 0.1\n  disp_sigma: 0.2\n", "parameters.disp_sigma", "once");
  expect(head + "parameters:\n  fp_score_min: 0.9\n", "fp_score_max", ">= fp_score_min");
  expect("format: cpsim-synthetic-preset\nversion: 1\nparameters:\n  disp_sigma: 0.1\n",
         "parameters.miss_base", "every error-model parameter");
  expect("format: other\nversion: 1\nparameters: {}\n", "format", "cpsim-synthetic-preset");
  expect("format: cpsim-synthetic-preset\nversion: 2\nparameters: {}\n", "version", "version 1");
  expect("version: 1\nparameters: {}\n", "format", "format");
  expect(head, "parameters", "mapping");
  expect(head + "parameters: 3\n", "parameters", "mapping");
  expect(head + "parameters: {}\nextra: 1\n", "extra", "unknown key");
  expect(head + "base: perfect\nparameters: {}\n", "base", "once");
  expect("format: cpsim-synthetic-preset\nversion: 1\nbase: perfect\nparameters: {}\n", "base",
         "oracle, clean");
  expect(head + "parameters: {disp_sigma: 0.1}\nuncertainty: {miss_base: 0.1}\n", "uncertainty.miss_base",
         "listed under 'parameters'");
  expect(head + "parameters: {disp_sigma: 0.1}\nuncertainty: {disp_sigma: -1}\n", "uncertainty.disp_sigma",
         ">= 0");
  expect(head + "parameters: {disp_sigma: 0.1}\n---\nx: 1\n", "", "one YAML document");
  expect(head + "parameters: {disp_sigma: [\n", "", "valid YAML");
  expect("", "", "preset");
}

TEST(PresetFile, HeadSpecNeedsAPathOrAPresetName) {
  EXPECT_THROW(ParseHeadSourceSpec("synthetic:perfect"), InputError);
  EXPECT_EQ(ParseHeadSourceSpec("synthetic:p.yaml").preset_file, "p.yaml");
  EXPECT_EQ(ParseHeadSourceSpec("synthetic:dir/p").preset_file, "dir/p");
  EXPECT_EQ(ParseHeadSourceSpec("synthetic:hard").preset, "hard");
  // A missing file fails when the source is built, naming the file.
  try {
    MakeHeadSource(ParseHeadSourceSpec("synthetic:/nonexistent/p.yaml"), HeadSourceOptions{});
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/p.yaml"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cpsim
