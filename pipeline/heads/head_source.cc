#include "pipeline/heads/head_source.h"

#include <algorithm>

#include "pipeline/core/dataset_index.h"
#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/heads/npy_io.h"
#include "pipeline/heads/onnx_model.h"
#include "pipeline/heads/synthetic_network.h"

namespace cpsim {

std::string HeadSourceSpec::ToString() const {
  switch (kind) {
    case Kind::kOracle:
      return "oracle";
    case Kind::kSynthetic:
      return "synthetic:" + (preset_file.empty() ? preset : preset_file.string());
    case Kind::kNpy:
      return "npy:" + path.string();
    case Kind::kOnnx:
      return "onnx:" + path.string();
  }
  return "oracle";
}

HeadSourceSpec ParseHeadSourceSpec(const std::string& text, const std::string& source) {
  const std::string where = "'" + text + "'";
  const std::string forms =
      "one of oracle, synthetic, synthetic:PRESET (oracle, clean, typical, hard), npy:DIR, onnx:MODEL";
  const size_t colon = text.find(':');
  const std::string kind = text.substr(0, colon);
  const bool has_arg = colon != std::string::npos;
  const std::string arg = has_arg ? text.substr(colon + 1) : "";
  HeadSourceSpec spec;
  if (kind == "oracle") {
    if (has_arg) throw InputError(source, where, "expected 'oracle' with nothing after it");
    spec.kind = HeadSourceSpec::Kind::kOracle;
  } else if (kind == "synthetic") {
    spec.kind = HeadSourceSpec::Kind::kSynthetic;
    spec.preset = has_arg ? arg : "typical";
    const auto& names = SyntheticPresetNames();
    auto ends_with = [&](const std::string& suffix) {
      return arg.size() > suffix.size() &&
             arg.compare(arg.size() - suffix.size(), suffix.size(), suffix) == 0;
    };
    if (std::find(names.begin(), names.end(), spec.preset) == names.end()) {
      if (arg.find('/') == std::string::npos && !ends_with(".yaml") && !ends_with(".yml")) {
        throw InputError(
            source, where,
            "expected a synthetic preset among oracle, clean, typical, hard, or a preset file (a path "
            "with a '/' or ending in .yaml), got '" +
                spec.preset + "'");
      }
      spec.preset.clear();
      spec.preset_file = arg;
    }
  } else if (kind == "npy" || kind == "onnx") {
    spec.kind = kind == "npy" ? HeadSourceSpec::Kind::kNpy : HeadSourceSpec::Kind::kOnnx;
    if (arg.empty()) {
      throw InputError(source, where,
                       kind == "npy" ? "expected npy:DIR with a folder of head files"
                                     : "expected onnx:MODEL with the path of an .onnx file");
    }
    spec.path = arg;
  } else {
    throw InputError(source, where, "expected " + forms);
  }
  return spec;
}

void HeadSourceOptions::Check() const {
  const std::string src = "head source options";
  auto side = [&](int v, const char* key) {
    if (v < kInputMultiple || v > kMaxInputSide || v % kInputMultiple != 0) {
      throw InputError(src, std::string("key '") + key + "'",
                       "expected a positive multiple of 32 up to " + std::to_string(kMaxInputSide) +
                           ", got " + std::to_string(v));
    }
  };
  side(input_width, "input_width");
  side(input_height, "input_height");
  try {
    oracle.Check();
  } catch (const InputError& e) {
    throw InputError(src, e.location(), e.expectation());
  }
}

LetterboxTransform HeadSourceOptions::TransformFor(int image_width, int image_height) const {
  return LetterboxTransform::Make(image_width, image_height, input_width, input_height, resize);
}

std::filesystem::path HeadsDumpDir(const std::filesystem::path& root, const std::string& dataset,
                                   long long frame_index) {
  // The dataset name comes from data (a manifest): it must not lead outside `root`.
  CheckNameComponent(dataset, DisplayPath(root), "dataset '" + dataset.substr(0, 60) + "'");
  return root / dataset / FrameStem(frame_index);
}

namespace {

const FrameAnnotation& NeedAnnotation(const HeadRequest& r, const std::string& who) {
  if (r.annotation == nullptr)
    throw InputError(who, "", "expected a frame annotation (ground truth) for this head source");
  return *r.annotation;
}

OrderedJson BaseInfo(const HeadSourceSpec& spec, const HeadSourceOptions& o) {
  OrderedJson j;
  j["spec"] = spec.ToString();
  j["input_width"] = o.input_width;
  j["input_height"] = o.input_height;
  j["resize"] = ResizeModeName(o.resize);
  return j;
}

class OracleSource : public HeadSource {
 public:
  OracleSource(HeadSourceSpec spec, HeadSourceOptions o) : spec_(std::move(spec)), o_(std::move(o)) {}
  Heads Produce(const HeadRequest& r) const override {
    const FrameAnnotation& f = NeedAnnotation(r, "oracle heads");
    return EncodeOracle(f, o_.TransformFor(f.intrinsics.width, f.intrinsics.height), o_.oracle);
  }
  OrderedJson Info() const override {
    OrderedJson j = BaseInfo(spec_, o_);
    j["reference_truncation"] = o_.oracle.reference_truncation;
    j["min_overlap"] = o_.oracle.min_overlap;
    j["fill_radius"] = o_.oracle.fill_radius;
    return j;
  }

 private:
  HeadSourceSpec spec_;
  HeadSourceOptions o_;
};

class SyntheticSource : public HeadSource {
 public:
  SyntheticSource(HeadSourceSpec spec, HeadSourceOptions o)
      : spec_(std::move(spec)), o_(std::move(o)), net_(MakeOptions(spec_, o_)) {}
  Heads Produce(const HeadRequest& r) const override {
    const FrameAnnotation& f = NeedAnnotation(r, "synthetic heads");
    return net_.Run(f, o_.TransformFor(f.intrinsics.width, f.intrinsics.height));
  }
  OrderedJson Info() const override {
    OrderedJson j = BaseInfo(spec_, o_);
    j["preset"] = spec_.preset_file.empty() ? spec_.preset : spec_.preset_file.string();
    j["overrides"] = o_.synthetic_overrides;
    j["parameters"] = net_.options().ToJson();
    return j;
  }

 private:
  static SyntheticNetworkOptions MakeOptions(const HeadSourceSpec& spec, const HeadSourceOptions& o) {
    return SyntheticOptionsFor(spec, o);
  }
  HeadSourceSpec spec_;
  HeadSourceOptions o_;
  SyntheticNetwork net_;
};

class NpySource : public HeadSource {
 public:
  NpySource(HeadSourceSpec spec, HeadSourceOptions o) : spec_(std::move(spec)), o_(std::move(o)) {
    std::error_code ec;
    if (!std::filesystem::is_directory(spec_.path, ec)) {
      throw InputError(spec_.path.string(), "", "expected a folder of head files (npy:DIR)");
    }
  }
  Heads Produce(const HeadRequest& r) const override {
    std::optional<LetterboxTransform> fallback;
    if (r.annotation != nullptr)
      fallback = o_.TransformFor(r.annotation->intrinsics.width, r.annotation->intrinsics.height);
    const std::string stem = FrameStem(r.frame_index);
    std::error_code ec;
    for (const auto& dir : {spec_.path / r.dataset / stem, spec_.path / stem}) {
      if (std::filesystem::is_directory(dir, ec)) return ReadHeadsNpy(dir, fallback);
    }
    if (std::filesystem::exists(spec_.path / "hm.npy", ec)) return ReadHeadsNpy(spec_.path, fallback);
    throw InputError(spec_.path.string(), "frame " + stem,
                     "expected head files in " + (spec_.path / r.dataset / stem).string() + ", " +
                         (spec_.path / stem).string() + " or " + spec_.path.string());
  }
  OrderedJson Info() const override { return BaseInfo(spec_, o_); }

 private:
  HeadSourceSpec spec_;
  HeadSourceOptions o_;
};

class OnnxSource : public HeadSource {
 public:
  OnnxSource(HeadSourceSpec spec, HeadSourceOptions o)
      : spec_(std::move(spec)), o_(std::move(o)), model_(MakeOptions(spec_, o_)) {}
  Heads Produce(const HeadRequest& r) const override {
    if (r.image_bgr == nullptr || r.image_bgr->empty()) {
      throw InputError(spec_.path.string(), "", "expected the frame's image for the ONNX head source");
    }
    return model_.Run(*r.image_bgr);
  }
  bool NeedsImage() const override { return true; }
  OrderedJson Info() const override {
    OrderedJson j = BaseInfo(spec_, o_);
    j["outputs_by_name"] = model_.outputs_by_name();
    return j;
  }

 private:
  static OnnxModelOptions MakeOptions(const HeadSourceSpec& spec, const HeadSourceOptions& o) {
    OnnxModelOptions m;
    m.model = spec.path;
    m.input_width = o.input_width;
    m.input_height = o.input_height;
    m.resize = o.resize;
    return m;
  }
  HeadSourceSpec spec_;
  HeadSourceOptions o_;
  OnnxHeadModel model_;
};

}  // namespace

SyntheticNetworkOptions SyntheticOptionsFor(const HeadSourceSpec& spec, const HeadSourceOptions& o) {
  CPSIM_CHECK(spec.kind == HeadSourceSpec::Kind::kSynthetic, "a synthetic head source");
  SyntheticNetworkOptions s = spec.preset_file.empty() ? SyntheticPreset(spec.preset, "--heads")
                                                       : ReadSyntheticPresetFile(spec.preset_file).options;
  s.seed = o.seed;
  s.oracle = o.oracle;
  ApplySyntheticOverrides(o.synthetic_overrides, &s, "synthetic overrides");
  return s;
}

std::unique_ptr<HeadSource> MakeHeadSource(const HeadSourceSpec& spec, const HeadSourceOptions& options) {
  options.Check();
  switch (spec.kind) {
    case HeadSourceSpec::Kind::kOracle:
      return std::make_unique<OracleSource>(spec, options);
    case HeadSourceSpec::Kind::kSynthetic:
      return std::make_unique<SyntheticSource>(spec, options);
    case HeadSourceSpec::Kind::kNpy:
      return std::make_unique<NpySource>(spec, options);
    case HeadSourceSpec::Kind::kOnnx:
      return std::make_unique<OnnxSource>(spec, options);
  }
  CPSIM_CHECK(false, "unknown head source kind");
  return nullptr;
}

}  // namespace cpsim
