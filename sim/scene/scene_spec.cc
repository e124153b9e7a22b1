#include "sim/scene/scene_spec.h"

#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/text.h"
#include "sim/scene/assets.h"
#include "sim/scene/yaml_reader.h"

namespace cpsim::sim {
namespace {

using internal::MarkTable;
using internal::YamlMap;

const std::vector<std::string> kTextureNames = {"none",  "checker",     "stripes",
                                                "noise", "label_bands", "image"};
const std::vector<std::string> kLightTypes = {"directional", "point", "area"};
const std::vector<std::string> kPrimitiveNames = {"box", "cylinder", "sphere", "capsule", "torus", "frustum"};

// ---------------------------------------------------------------- validation

class Checker {
 public:
  explicit Checker(const std::string& source) : source_(source) {}
  [[noreturn]] void Fail(const std::string& path, const std::string& expectation) const {
    throw InputError(source_, "key '" + path + "'", "expected " + expectation);
  }
  void Value(const std::string& path, double v, double lo, double hi) const {
    if (!(std::isfinite(v) && v >= lo && v <= hi)) {
      Fail(path,
           "a number in [" + FormatShortest(lo) + ", " + FormatShortest(hi) + "], got " + FormatShortest(v));
    }
  }
  void Positive(const std::string& path, double v, double hi) const {
    if (!(std::isfinite(v) && v > 0.0 && v <= hi))
      Fail(path, "a number in (0, " + FormatShortest(hi) + "], got " + FormatShortest(v));
  }
  void IntValue(const std::string& path, long long v, long long lo, long long hi) const {
    if (v < lo || v > hi) {
      Fail(path, "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                     std::to_string(v));
    }
  }
  void RangeIn(const std::string& path, const Range& r, double lo, double hi) const {
    if (!(std::isfinite(r.lo) && std::isfinite(r.hi) && lo <= r.lo && r.lo <= r.hi && r.hi <= hi)) {
      Fail(path, "a range [lo, hi] with " + FormatShortest(lo) + " <= lo <= hi <= " + FormatShortest(hi) +
                     ", got [" + FormatShortest(r.lo) + ", " + FormatShortest(r.hi) + "]");
    }
  }
  void IntRangeIn(const std::string& path, const IntRange& r, long long lo, long long hi) const {
    if (!(lo <= r.lo && r.lo <= r.hi && r.hi <= hi)) {
      Fail(path, "an integer range [lo, hi] with " + std::to_string(lo) +
                     " <= lo <= hi <= " + std::to_string(hi) + ", got [" + std::to_string(r.lo) + ", " +
                     std::to_string(r.hi) + "]");
    }
  }
  // Names in `allowed`, weights finite >= 0, sum > 0 when `need_positive`.
  void WeightsIn(const std::string& path, const Weights& w, const std::vector<std::string>& allowed,
                 bool need_positive) const {
    double sum = 0.0;
    for (const auto& [name, weight] : w) {
      bool ok = false;
      for (const std::string& a : allowed) ok = ok || a == name;
      if (!ok) Fail(path + "." + name, "a weight name among " + Join(allowed, ", "));
      if (!(std::isfinite(weight) && weight >= 0.0 && weight <= 1e6)) {
        Fail(path + "." + name, "a weight in [0, 1e6], got " + FormatShortest(weight));
      }
      sum += weight;
    }
    if (need_positive && !(sum > 0.0)) Fail(path, "at least one positive weight");
  }

 private:
  const std::string& source_;
};

double WeightOf(const Weights& w, const std::string& name) {
  const auto it = w.find(name);
  return it == w.end() ? 0.0 : it->second;
}

void CheckImages(const Checker& c, const SceneSpec& s, const std::string& path,
                 const std::vector<std::string>& refs) {
  for (std::size_t i = 0; i < refs.size(); ++i) {
    if (s.assets.images.count(refs[i]) == 0) {
      c.Fail(path + "[" + std::to_string(i) + "]",
             "an asset loaded by LoadSceneAssets, got '" + refs[i] + "'");
    }
  }
}

// ---------------------------------------------------------------- defaults

SceneSpec DefaultsFor(const CategoryInfo& info) {
  SceneSpec s;
  s.name = info.name;
  s.category = info.name;
  for (const ShapeParamInfo& p : info.params) s.shape[p.name] = p.default_range;
  s.shape_mesh = info.default_mesh;
  for (const std::string& c : CategoryNames()) {
    if (c != info.name) s.distractors.categories.push_back(c);
  }
  return s;
}

// ---------------------------------------------------------------- parsing

void ParseMaterial(YamlMap& m, MaterialOptions* o) {
  m.RangeOf("saturation", &o->saturation);
  m.RangeOf("value", &o->value);
  m.RangeOf("specular", &o->specular);
  m.RangeOf("shininess", &o->shininess);
  m.RangeOf("texture_scale", &o->texture_scale);
  m.WeightMap("textures", kTextureNames, &o->textures);
  m.StringList("images", &o->images);
}

// Reads the "image" section into *s.
void ParseImage(YamlMap& root, SceneSpec* s) {
  YamlMap m = root.Child("image");
  ImageOptions& im = s->image;
  m.Int("width", &im.width);
  m.Int("height", &im.height);
  // Intrinsics default to the Objectron portrait frame scaled to the image size.
  im.fx = im.fy = 663.03 * im.height / 800.0;
  im.cx = 300.28 * im.width / 600.0;
  im.cy = 395.00 * im.height / 800.0;
  m.Number("fx", &im.fx);
  m.Number("fy", &im.fy);
  m.Number("cx", &im.cx);
  m.Number("cy", &im.cy);
  m.Finish();
}

// Reads the "shape" section into *s.
void ParseShape(YamlMap& root, const CategoryInfo& info, SceneSpec* s) {
  YamlMap m = root.Child("shape");
  for (const ShapeParamInfo& p : info.params) {
    if (!m.Has(p.name)) continue;
    if (p.kind == ShapeParamInfo::Kind::kProbability) {
      double x = 0.0;
      m.Number(p.name, &x);
      s->shape[p.name] = Range{x, x};
    } else {
      m.RangeOf(p.name, &s->shape[p.name]);
    }
  }
  if (!info.default_mesh.empty()) m.String("mesh", &s->shape_mesh);
  m.Finish();
}

// Reads the "camera" section into *s.
void ParseCamera(YamlMap& root, SceneSpec* s) {
  YamlMap m = root.Child("camera");
  CameraOptions& c = s->camera;
  std::string mode = CameraModeName(c.mode);
  m.Enum("mode", {"orbit", "sequence"}, &mode);
  c.mode = mode == "sequence" ? CameraOptions::Mode::kSequence : CameraOptions::Mode::kOrbit;
  m.RangeOf("azimuth_deg", &c.azimuth_deg);
  m.RangeOf("elevation_deg", &c.elevation_deg);
  m.RangeOf("height_fraction", &c.height_fraction);
  m.Number("center_jitter", &c.center_jitter);
  m.Number("clearance", &c.clearance);
  YamlMap q = m.Child("sequence");
  q.Int("frames", &c.sequence.frames);
  q.RangeOf("azimuth_span_deg", &c.sequence.azimuth_span_deg);
  q.RangeOf("elevation_amplitude_deg", &c.sequence.elevation_amplitude_deg);
  q.RangeOf("height_fraction_amplitude", &c.sequence.height_fraction_amplitude);
  q.Finish();
  m.Finish();
}

// Reads the "targets" section into *s.
void ParseTargets(YamlMap& root, SceneSpec* s) {
  YamlMap m = root.Child("targets");
  TargetOptions& t = s->targets;
  m.IntRangeOf("count", &t.count.lo, &t.count.hi);
  m.RangeOf("yaw_deg", &t.yaw_deg);
  m.RangeOf("gap", &t.gap);
  m.RangeOf("depth_offset", &t.depth_offset);
  m.Bool("in_view", &t.in_view);
  m.Finish();
}

// Reads the "distractors" section into *s.
void ParseDistractors(YamlMap& root, SceneSpec* s) {
  YamlMap m = root.Child("distractors");
  DistractorOptions& d = s->distractors;
  m.IntRangeOf("count", &d.count.lo, &d.count.hi);
  m.Number("category_probability", &d.category_probability);
  m.StringList("categories", &d.categories);
  m.StringList("primitives", &d.primitives);
  m.RangeOf("height_fraction", &d.height_fraction);
  m.Number("occluder_probability", &d.occluder_probability);
  m.Number("max_occlusion", &d.max_occlusion);
  m.RangeOf("around_distance", &d.around_distance);
  m.Int("attempts", &d.attempts);
  m.Finish();
}

// Reads the "ground" section into *s.
void ParseGround(YamlMap& root, SceneSpec* s) {
  YamlMap m = root.Child("ground");
  m.Bool("enabled", &s->ground.enabled);
  m.Number("half_size", &s->ground.half_size);
  YamlMap mat = m.Child("material");
  ParseMaterial(mat, &s->ground.material);
  mat.Finish();
  m.Finish();
}

// Reads the "backdrop" section into *s.
void ParseBackdrop(YamlMap& root, SceneSpec* s) {
  YamlMap m = root.Child("backdrop");
  m.Bool("enabled", &s->backdrop.enabled);
  m.RangeOf("distance", &s->backdrop.distance);
  m.Number("half_width", &s->backdrop.half_width);
  m.Number("height", &s->backdrop.height);
  YamlMap mat = m.Child("material");
  ParseMaterial(mat, &s->backdrop.material);
  mat.Finish();
  m.Finish();
}

// Reads the "materials" section into *s.
void ParseObjectMaterials(YamlMap& root, SceneSpec* s) {
  YamlMap m = root.Child("materials");
  ParseMaterial(m, &s->materials.base);
  m.StringList("label_images", &s->materials.label_images);
  m.StringList("fabric_images", &s->materials.fabric_images);
  m.Finish();
}

// Reads the "lights" section into *s.
void ParseLights(YamlMap& root, SceneSpec* s) {
  YamlMap m = root.Child("lights");
  LightOptions& l = s->lights;
  m.IntRangeOf("count", &l.count.lo, &l.count.hi);
  m.WeightMap("types", kLightTypes, &l.types);
  m.RangeOf("irradiance", &l.irradiance);
  m.RangeOf("elevation_deg", &l.elevation_deg);
  m.RangeOf("azimuth_deg", &l.azimuth_deg);
  m.RangeOf("distance", &l.distance);
  m.Number("color_jitter", &l.color_jitter);
  m.RangeOf("angular_radius_deg", &l.angular_radius_deg);
  m.RangeOf("point_radius", &l.point_radius);
  m.RangeOf("area_size", &l.area_size);
  m.Finish();
}

// Reads the "environment" section into *s.
void ParseEnvironment(YamlMap& root, SceneSpec* s) {
  YamlMap m = root.Child("environment");
  EnvironmentOptions& e = s->environment;
  m.Number("map_probability", &e.map_probability);
  m.StringList("maps", &e.maps);
  m.RangeOf("color_value", &e.color_value);
  m.Number("color_jitter", &e.color_jitter);
  m.RangeOf("map_intensity", &e.map_intensity);
  m.Bool("visible", &e.visible);
  m.Finish();
}

// Reads the "render" section into *s.
void ParseRender(YamlMap& root, SceneSpec* s) {
  YamlMap m = root.Child("render");
  SceneRenderOptions& r = s->render;
  m.Int("samples_per_pixel", &r.samples_per_pixel);
  m.Bool("shadows", &r.shadows);
  m.Int("light_samples", &r.light_samples);
  m.Bool("ambient_occlusion", &r.ambient_occlusion);
  m.Number("exposure", &r.exposure);
  m.RangeOf("noise_sigma", &r.noise_sigma);
  m.RangeOf("blur_sigma", &r.blur_sigma);
  m.Bool("normals", &r.normals);
  m.Finish();
}

void ParseAll(YamlMap& root, const CategoryInfo& info, SceneSpec* s) {
  root.String("name", &s->name);
  root.Uint64("seed", &s->seed);
  ParseImage(root, s);
  ParseShape(root, info, s);
  ParseCamera(root, s);
  ParseTargets(root, s);
  ParseDistractors(root, s);
  ParseGround(root, s);
  ParseBackdrop(root, s);
  ParseObjectMaterials(root, s);
  ParseLights(root, s);
  ParseEnvironment(root, s);
  ParseRender(root, s);
  root.Finish();
}

// Re-throws an InputError located at "key 'path'" at the path's line and column
// (or the nearest recorded ancestor's).
[[noreturn]] void Relocate(const InputError& e, const MarkTable& marks, const std::string& source) {
  const std::string& loc = e.location();
  if (loc.size() > 6 && loc.starts_with("key '") && loc.back() == '\'') {
    const std::string path = loc.substr(5, loc.size() - 6);
    std::string p = path;
    while (true) {
      const auto it = marks.find(p);
      if (it != marks.end()) throw InputError(source, internal::Where(it->second, path), e.expectation());
      const auto cut = p.find_last_of(".[");
      if (cut == std::string::npos) break;
      p = p.substr(0, cut);
    }
    throw InputError(source, "1:1 (key '" + path + "')", e.expectation());
  }
  throw e;
}

// ---------------------------------------------------------------- writing

class YamlWriter {
 public:
  void Key(const std::string& key) { os_ << Indent() << key << ":\n"; }
  void Open(const std::string& key) {
    Key(key);
    ++depth_;
  }
  void Close() { --depth_; }
  void Raw(const std::string& key, const std::string& value) {
    os_ << Indent() << key << ": " << value << "\n";
  }
  void Number(const std::string& key, double v) { Raw(key, FormatShortest(v)); }
  void Int(const std::string& key, long long v) { Raw(key, std::to_string(v)); }
  void Bool(const std::string& key, bool v) { Raw(key, v ? "true" : "false"); }
  void String(const std::string& key, const std::string& v) { Raw(key, Quote(v)); }
  void RangeOf(const std::string& key, const Range& r) {
    Raw(key, "[" + FormatShortest(r.lo) + ", " + FormatShortest(r.hi) + "]");
  }
  void IntRangeOf(const std::string& key, const IntRange& r) {
    Raw(key, "[" + std::to_string(r.lo) + ", " + std::to_string(r.hi) + "]");
  }
  void List(const std::string& key, const std::vector<std::string>& v) {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + Quote(v[i]);
    Raw(key, s + "]");
  }
  void WeightsOf(const std::string& key, const Weights& w) {
    std::string s = "{";
    bool first = true;
    for (const auto& [name, weight] : w) {
      s += (first ? "" : ", ") + name + ": " + FormatShortest(weight);
      first = false;
    }
    Raw(key, s + "}");
  }
  void Comment(const std::string& text) { os_ << "# " << text << "\n"; }
  std::string str() const { return os_.str(); }

  static std::string Quote(const std::string& s) {
    std::string q = "\"";
    for (char c : s) {
      if (c == '"' || c == '\\') {
        q += '\\';
        q += c;
      } else if (c == '\n') {
        q += "\\n";
      } else if (static_cast<unsigned char>(c) < 0x20) {
        char buf[8];
        std::snprintf(buf, sizeof(buf), "\\x%02x", static_cast<unsigned char>(c));
        q += buf;
      } else {
        q += c;
      }
    }
    return q + "\"";
  }

 private:
  std::string Indent() const { return std::string(static_cast<std::size_t>(2 * depth_), ' '); }
  std::ostringstream os_;
  int depth_ = 0;
};

void WriteMaterial(YamlWriter& w, const MaterialOptions& m) {
  w.RangeOf("saturation", m.saturation);
  w.RangeOf("value", m.value);
  w.RangeOf("specular", m.specular);
  w.RangeOf("shininess", m.shininess);
  w.RangeOf("texture_scale", m.texture_scale);
  w.WeightsOf("textures", m.textures);
  w.List("images", m.images);
}

}  // namespace

std::string CameraModeName(CameraOptions::Mode mode) {
  return mode == CameraOptions::Mode::kSequence ? "sequence" : "orbit";
}

Intrinsics ImageOptions::ToIntrinsics() const {
  Intrinsics k;
  k.fx = fx;
  k.fy = fy;
  k.cx = cx;
  k.cy = cy;
  k.width = width;
  k.height = height;
  return k;
}

bool SceneSpec::operator==(const SceneSpec& o) const {
  return version == o.version && name == o.name && category == o.category && seed == o.seed &&
         image == o.image && shape == o.shape && shape_mesh == o.shape_mesh && camera == o.camera &&
         targets == o.targets && distractors == o.distractors && ground == o.ground &&
         backdrop == o.backdrop && materials == o.materials && lights == o.lights &&
         environment == o.environment && render == o.render;
}

void ImageOptions::Check(const std::string& source) const {
  const Checker c(source);
  c.IntValue("image.width", width, 1, kMaxImageSide);
  c.IntValue("image.height", height, 1, kMaxImageSide);
  if (static_cast<long long>(width) * height > kMaxImagePixels) {
    c.Fail("image", "at most " + std::to_string(kMaxImagePixels) + " pixels, got " + std::to_string(width) +
                        "x" + std::to_string(height));
  }
  // Focal lengths from a 169 degree to a 0.6 degree field of view, the principal
  // point inside the image: what cameras have and what the sampler and the
  // renderer are tested on (a 1e-300 focal length sent rays of 1e300 to Embree).
  const double side = std::max(width, height);
  c.Value("image.fx", fx, kMinFocalPerSide * side, kMaxFocalPerSide * side);
  c.Value("image.fy", fy, kMinFocalPerSide * side, kMaxFocalPerSide * side);
  c.Value("image.cx", cx, 0.0, width);
  c.Value("image.cy", cy, 0.0, height);
}

void SequenceOptions::Check(const std::string& source) const {
  const Checker c(source);
  c.IntValue("camera.sequence.frames", frames, 2, kMaxSequenceFrames);
  c.RangeIn("camera.sequence.azimuth_span_deg", azimuth_span_deg, 0.0, 360.0);
  c.RangeIn("camera.sequence.elevation_amplitude_deg", elevation_amplitude_deg, 0.0, 30.0);
  c.RangeIn("camera.sequence.height_fraction_amplitude", height_fraction_amplitude, 0.0, 0.3);
}

void CameraOptions::Check(const std::string& source) const {
  const Checker c(source);
  c.RangeIn("camera.azimuth_deg", azimuth_deg, -360.0, 720.0);
  c.RangeIn("camera.elevation_deg", elevation_deg, 1.0, 89.0);
  c.RangeIn("camera.height_fraction", height_fraction, 0.02, 1.5);
  c.Value("camera.center_jitter", center_jitter, 0.0, 0.45);
  c.Value("camera.clearance", clearance, 0.001, 10.0);
  sequence.Check(source);
}

void MaterialOptions::Check(const std::string& source, const std::string& p) const {
  const Checker c(source);
  c.RangeIn(p + ".saturation", saturation, 0.0, 1.0);
  c.RangeIn(p + ".value", value, 0.0, 1.0);
  c.RangeIn(p + ".specular", specular, 0.0, 1.0);
  c.RangeIn(p + ".shininess", shininess, 1.0, 10000.0);
  c.RangeIn(p + ".texture_scale", texture_scale, 1e-4, 100.0);
  c.WeightsIn(p + ".textures", textures, kTextureNames, true);
  if (WeightOf(textures, "image") > 0.0 && images.empty()) {
    c.Fail(p + ".images", "at least one image asset (the 'image' texture has a positive weight)");
  }
}

void ObjectMaterialOptions::Check(const std::string& source) const { base.Check(source, "materials"); }

void TargetOptions::Check(const std::string& source) const {
  const Checker c(source);
  c.IntRangeIn("targets.count", count, 1, kMaxTargets);
  c.RangeIn("targets.yaw_deg", yaw_deg, -360.0, 720.0);
  c.RangeIn("targets.gap", gap, 0.0, 10.0);
  c.RangeIn("targets.depth_offset", depth_offset, -10.0, 10.0);
}

void DistractorOptions::Check(const std::string& source, const std::string& target_category) const {
  const Checker c(source);
  c.IntRangeIn("distractors.count", count, 0, kMaxDistractors);
  c.Value("distractors.category_probability", category_probability, 0.0, 1.0);
  for (std::size_t i = 0; i < categories.size(); ++i) {
    const std::string p = "distractors.categories[" + std::to_string(i) + "]";
    const std::string& d = categories[i];
    if (FindCategory(d) == nullptr) c.Fail(p, "one of " + Join(CategoryNames(), ", ") + ", got '" + d + "'");
    if (d == target_category) {
      c.Fail(p, "a category other than the target '" + target_category + "' (use targets.count)");
    }
  }
  if (count.hi > 0 && category_probability > 0.0 && categories.empty()) {
    c.Fail("distractors.categories", "at least one category (category_probability > 0)");
  }
  for (std::size_t i = 0; i < primitives.size(); ++i) {
    bool ok = false;
    for (const std::string& n : kPrimitiveNames) ok = ok || n == primitives[i];
    if (!ok) {
      c.Fail("distractors.primitives[" + std::to_string(i) + "]",
             "one of " + Join(kPrimitiveNames, ", ") + ", got '" + primitives[i] + "'");
    }
  }
  if (count.hi > 0 && category_probability < 1.0 && primitives.empty()) {
    c.Fail("distractors.primitives", "at least one primitive type (category_probability < 1)");
  }
  c.RangeIn("distractors.height_fraction", height_fraction, 0.01, 10.0);
  c.Value("distractors.occluder_probability", occluder_probability, 0.0, 1.0);
  c.Value("distractors.max_occlusion", max_occlusion, 1e-6, 1.0);
  c.RangeIn("distractors.around_distance", around_distance, 0.0, 100.0);
  c.IntValue("distractors.attempts", attempts, 1, kMaxPlacementAttempts);
}

void GroundOptions::Check(const std::string& source) const {
  Checker(source).Value("ground.half_size", half_size, 0.1, 10000.0);
  material.Check(source, "ground.material");
}

void BackdropOptions::Check(const std::string& source) const {
  const Checker c(source);
  c.RangeIn("backdrop.distance", distance, 0.0, 1000.0);
  c.Value("backdrop.half_width", half_width, 0.1, 10000.0);
  c.Value("backdrop.height", height, 0.1, 10000.0);
  material.Check(source, "backdrop.material");
}

void LightOptions::Check(const std::string& source) const {
  const Checker c(source);
  c.IntRangeIn("lights.count", count, 0, kMaxLights);
  c.WeightsIn("lights.types", types, kLightTypes, count.hi > 0);
  c.RangeIn("lights.irradiance", irradiance, 0.0, 1000.0);
  c.RangeIn("lights.elevation_deg", elevation_deg, 1.0, 90.0);
  c.RangeIn("lights.azimuth_deg", azimuth_deg, -180.0, 180.0);
  c.RangeIn("lights.distance", distance, 0.05, 1000.0);
  c.Value("lights.color_jitter", color_jitter, 0.0, 0.9);
  c.RangeIn("lights.angular_radius_deg", angular_radius_deg, 0.0, 30.0);
  c.RangeIn("lights.point_radius", point_radius, 0.0, 10.0);
  c.RangeIn("lights.area_size", area_size, 0.01, 100.0);
}

void EnvironmentOptions::Check(const std::string& source) const {
  const Checker c(source);
  c.Value("environment.map_probability", map_probability, 0.0, 1.0);
  if (map_probability > 0.0 && maps.empty()) {
    c.Fail("environment.maps", "at least one environment map (map_probability > 0)");
  }
  c.RangeIn("environment.color_value", color_value, 0.0, 100.0);
  c.Value("environment.color_jitter", color_jitter, 0.0, 0.9);
  c.RangeIn("environment.map_intensity", map_intensity, 0.0, 100.0);
}

void SceneRenderOptions::Check(const std::string& source) const {
  const Checker c(source);
  c.IntValue("render.samples_per_pixel", samples_per_pixel, 1, kMaxSamplesPerPixel);
  c.IntValue("render.light_samples", light_samples, 1, kMaxLightSamples);
  c.Positive("render.exposure", exposure, 1000.0);
  c.RangeIn("render.noise_sigma", noise_sigma, 0.0, 0.5);
  c.RangeIn("render.blur_sigma", blur_sigma, 0.0, 50.0);
}

void SceneSpec::Check() const {
  const Checker c(source);
  if (version != kSceneVersion) {
    c.Fail("version", "version " + std::to_string(kSceneVersion) + ", got " + std::to_string(version));
  }
  if (name.empty()) c.Fail("name", "a non-empty scene name");
  // The name becomes folder and file names (datasets in a suite, --dump-heads).
  if (!IsValidNameComponent(name)) {
    c.Fail("name",
           "a scene name of 1 to 128 characters from [A-Za-z0-9._-], not starting with '.' (it becomes a "
           "folder name; a scene without 'name' takes its file name), got '" +
               name.substr(0, 60) + "'");
  }
  const CategoryInfo* info = FindCategory(category);
  if (info == nullptr)
    c.Fail("category", "one of " + Join(CategoryNames(), ", ") + ", got '" + category + "'");
  image.Check(source);

  // Shape.
  for (const auto& [pname, range] : shape) {
    const ShapeParamInfo* p = info->FindParam(pname);
    if (p == nullptr) c.Fail("shape." + pname, "a shape parameter of '" + category + "'");
    if (p->kind == ShapeParamInfo::Kind::kProbability) {
      if (range.lo != range.hi) c.Fail("shape." + pname, "a single probability");
      c.Value("shape." + pname, range.lo, 0.0, 1.0);
    } else {
      c.RangeIn("shape." + pname, range, p->min, p->max);
    }
  }
  for (const ShapeParamInfo& p : info->params) {
    if (shape.count(p.name) == 0) c.Fail("shape." + p.name, "a value for every shape parameter");
  }
  if (info->default_mesh.empty() && !shape_mesh.empty())
    c.Fail("shape.mesh", "no mesh for '" + category + "'");
  if (!info->default_mesh.empty()) {
    if (shape_mesh.empty()) c.Fail("shape.mesh", "a mesh asset for '" + category + "'");
    if (!assets.mesh) c.Fail("shape.mesh", "a mesh loaded by LoadSceneAssets");
    const BuildResult built = BuildCategoryObject(category, DefaultShape(*info), assets.mesh);
    if (!built.ok())
      c.Fail("shape.mesh", "a mesh the '" + category + "' model can use (" + built.message + ")");
  }

  camera.Check(source);
  targets.Check(source);
  distractors.Check(source, category);
  if (targets.count.hi + distractors.count.hi > kMaxObjectsPerFrame) {
    c.Fail("distractors.count",
           "at most " + std::to_string(kMaxObjectsPerFrame) +
               " objects per frame (targets.count + distractors.count upper bounds), got " +
               std::to_string(targets.count.hi + distractors.count.hi));
  }
  for (std::size_t i = 0; i < distractors.categories.size(); ++i) {
    const std::string& d = distractors.categories[i];
    if (!GetCategory(d).default_mesh.empty() && assets.distractor_meshes.count(d) == 0) {
      c.Fail("distractors.categories[" + std::to_string(i) + "]",
             "a mesh-based category whose mesh LoadSceneAssets loaded");
    }
  }
  ground.Check(source);
  backdrop.Check(source);
  materials.Check(source);
  lights.Check(source);
  environment.Check(source);
  render.Check(source);

  // Every referenced asset is loaded.
  CheckImages(c, *this, "ground.material.images", ground.material.images);
  CheckImages(c, *this, "backdrop.material.images", backdrop.material.images);
  CheckImages(c, *this, "materials.images", materials.base.images);
  CheckImages(c, *this, "materials.label_images", materials.label_images);
  CheckImages(c, *this, "materials.fabric_images", materials.fabric_images);
  for (std::size_t i = 0; i < environment.maps.size(); ++i) {
    if (assets.environments.count(environment.maps[i]) == 0) {
      c.Fail("environment.maps[" + std::to_string(i) + "]",
             "an asset loaded by LoadSceneAssets, got '" + environment.maps[i] + "'");
    }
  }
}

SceneSpec DefaultScene(const std::string& category) {
  const CategoryInfo* info = FindCategory(category);
  if (info == nullptr) {
    throw InputError("<default scene>", "key 'category'",
                     "expected one of " + Join(CategoryNames(), ", ") + ", got '" + category + "'");
  }
  SceneSpec s = DefaultsFor(*info);
  s.source = "<default scene " + category + ">";
  LoadSceneAssets(&s);
  s.Check();
  return s;
}

void LoadSceneAssets(SceneSpec* s) {
  // A list may name one asset many times: each reference is resolved once, so
  // that a long list of repeats stays fast (a 60 KB list took seconds in
  // fuzz/fuzz_scene).
  std::map<std::string, std::string> resolved;  // reference as written -> resolved reference
  auto images = [&](const std::string& path, std::vector<std::string>* refs) {
    for (std::size_t i = 0; i < refs->size(); ++i) {
      const auto hit = resolved.find((*refs)[i]);
      if (hit != resolved.end()) {
        (*refs)[i] = hit->second;
        continue;
      }
      const std::string loc = "key '" + path + "[" + std::to_string(i) + "]'";
      const ResolvedAsset a = ResolveAsset((*refs)[i], s->base_dir, s->source, loc);
      resolved[(*refs)[i]] = a.reference;
      (*refs)[i] = a.reference;
      if (s->assets.images.count(a.reference) == 0)
        s->assets.images[a.reference] = LoadImageAsset(a, s->source, loc);
    }
  };
  images("materials.images", &s->materials.base.images);
  images("materials.label_images", &s->materials.label_images);
  images("materials.fabric_images", &s->materials.fabric_images);
  images("ground.material.images", &s->ground.material.images);
  images("backdrop.material.images", &s->backdrop.material.images);
  resolved.clear();  // environment maps are loaded as EXR, not as images
  for (std::size_t i = 0; i < s->environment.maps.size(); ++i) {
    const auto hit = resolved.find(s->environment.maps[i]);
    if (hit != resolved.end()) {
      s->environment.maps[i] = hit->second;
      continue;
    }
    const std::string loc = "key 'environment.maps[" + std::to_string(i) + "]'";
    const ResolvedAsset a = ResolveAsset(s->environment.maps[i], s->base_dir, s->source, loc);
    resolved[s->environment.maps[i]] = a.reference;
    s->environment.maps[i] = a.reference;
    if (s->assets.environments.count(a.reference) == 0) {
      s->assets.environments[a.reference] = LoadEnvironmentAsset(a, s->source, loc);
    }
  }
  s->assets.mesh = nullptr;
  if (!s->shape_mesh.empty()) {
    const ResolvedAsset a = ResolveAsset(s->shape_mesh, s->base_dir, s->source, "key 'shape.mesh'");
    s->shape_mesh = a.reference;
    s->assets.mesh = LoadMeshAsset(a, s->source, "key 'shape.mesh'");
  }
  s->assets.distractor_meshes.clear();
  for (std::size_t i = 0; i < s->distractors.categories.size(); ++i) {
    const CategoryInfo* info = FindCategory(s->distractors.categories[i]);
    if (info == nullptr || info->default_mesh.empty()) continue;
    if (s->assets.distractor_meshes.count(info->name) != 0) continue;  // listed before
    const std::string loc = "key 'distractors.categories[" + std::to_string(i) + "]'";
    const ResolvedAsset a = ResolveAsset("builtin:" + info->default_mesh, {}, s->source, loc);
    s->assets.distractor_meshes[info->name] = LoadMeshAsset(a, s->source, loc);
  }
}

namespace {

// Records where documents start, ignoring their content.
class DocumentCounter : public YAML::EventHandler {
 public:
  std::vector<YAML::Mark> starts;
  void OnDocumentStart(const YAML::Mark& mark) override { starts.push_back(mark); }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override {}
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t, const std::string&) override {}
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {}
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {
  }
  void OnMapEnd() override {}
};

// The first document of `text`, and the start of a second one if there is one.
// Not YAML::LoadAll: yaml-cpp 0.7's LoadAll never returns on some inputs (a
// document starting with ',' yields empty documents forever, allocating each:
// found by fuzz/fuzz_scene). At most two documents are looked at here.
YAML::Node LoadFirstDocument(const std::string& text, std::optional<YAML::Mark>* second) {
  std::istringstream in(text);
  YAML::Parser parser(in);
  DocumentCounter counter;
  for (int k = 0; k < 2 && parser.HandleNextDocument(counter); ++k) {
  }
  if (counter.starts.size() > 1) *second = counter.starts[1];
  return YAML::Load(text);
}

}  // namespace

SceneSpec ParseScene(const std::string& yaml_text, const std::string& source,
                     const std::filesystem::path& base_dir, const std::string& default_name) {
  YAML::Node first;
  std::optional<YAML::Mark> second;
  try {
    first = LoadFirstDocument(yaml_text, &second);
  } catch (const YAML::Exception& e) {
    // Name the key on the offending line, when there is one.
    std::string near;
    std::istringstream lines(yaml_text);
    std::string line;
    for (int i = 0; std::getline(lines, line); ++i) {
      if (i != e.mark.line) continue;
      const auto start = line.find_first_not_of(" \t-");
      const auto colon = line.find(':');
      if (start != std::string::npos && colon != std::string::npos && colon > start) {
        near = line.substr(start, colon - start);
      }
    }
    std::string loc = std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1);
    if (!near.empty()) loc += " (near key '" + near + "')";
    throw InputError(source, loc, "expected valid YAML (" + e.msg + ")");
  }
  if (!first.IsDefined() || first.IsNull()) {
    const bool blank = yaml_text.find_first_not_of(" \t\r\n") == std::string::npos;
    throw InputError(source, "1:1",
                     blank ? "expected a scene (the file is empty)"
                           : "expected a scene (a YAML mapping of keys), got no YAML document");
  }
  if (second) {
    throw InputError(source, std::to_string(second->line + 1) + ":" + std::to_string(second->column + 1),
                     "expected one YAML document (a second one starts here)");
  }
  const YAML::Node& doc = first;

  MarkTable marks;
  YamlMap root(doc, "", source, doc.Mark(), &marks);
  if (!root.Has("version")) root.Fail("version", "a 'version: " + std::to_string(kSceneVersion) + "' entry");
  int version = 0;
  root.Int("version", &version);
  if (version != kSceneVersion) {
    root.Fail("version", "version " + std::to_string(kSceneVersion) +
                             " (the scene format this cpsim reads), got " + std::to_string(version));
  }
  if (!root.Has("category"))
    root.Fail("category", "a 'category' entry (one of " + Join(CategoryNames(), ", ") + ")");
  std::string category;
  root.Enum("category", CategoryNames(), &category);
  const CategoryInfo& info = GetCategory(category);

  SceneSpec s = DefaultsFor(info);
  s.name = default_name;
  s.source = source;
  s.base_dir = base_dir;
  ParseAll(root, info, &s);
  try {
    LoadSceneAssets(&s);
    s.Check();
  } catch (const InputError& e) {
    Relocate(e, marks, source);
  }
  return s;
}

SceneSpec ReadSceneFile(const std::filesystem::path& file) {
  const std::string text = ReadFileBytes(file, kMaxSceneBytes, "expected a readable scene file");
  std::error_code ec;
  const std::filesystem::path dir = std::filesystem::absolute(file, ec).parent_path();
  return ParseScene(text, DisplayPath(file), dir, file.stem().string());
}

std::string BuiltinSceneText(const std::string& name) {
  const EmbeddedFile* f = FindEmbeddedFile("scenes/" + name + ".yaml");
  return f == nullptr ? std::string() : std::string(f->Text());
}

SceneSpec BuiltinScene(const std::string& name) {
  const std::string text = BuiltinSceneText(name);
  if (text.empty()) {
    std::vector<std::string> names;
    for (const EmbeddedFile& f : EmbeddedFiles()) {
      if (f.path.starts_with("scenes/") && f.path.ends_with(".yaml")) {
        names.emplace_back(f.path.substr(7, f.path.size() - 12));
      }
    }
    throw InputError(DisplayPath(name), "",
                     "expected a builtin scene name (" + Join(names, ", ") + ") or a scene file path");
  }
  return ParseScene(text, "builtin:scenes/" + name + ".yaml", {}, name);
}

SceneSpec LoadScene(const std::string& name_or_path) {
  std::error_code ec;
  const bool is_file = std::filesystem::is_regular_file(name_or_path, ec);
  if (is_file || name_or_path.find('/') != std::string::npos || name_or_path.ends_with(".yaml") ||
      name_or_path.ends_with(".yml")) {
    return ReadSceneFile(name_or_path);
  }
  return BuiltinScene(name_or_path);
}

namespace {

// Writes the "image" section of s.
void WriteImage(YamlWriter& w, const SceneSpec& s) {
  w.Open("image");
  w.Int("width", s.image.width);
  w.Int("height", s.image.height);
  w.Number("fx", s.image.fx);
  w.Number("fy", s.image.fy);
  w.Number("cx", s.image.cx);
  w.Number("cy", s.image.cy);
  w.Close();
}

// Writes the "shape" section of s.
void WriteShape(YamlWriter& w, const SceneSpec& s) {
  w.Open("shape");
  const CategoryInfo& info = GetCategory(s.category);
  for (const ShapeParamInfo& p : info.params) {
    const Range& r = s.shape.at(p.name);
    if (p.kind == ShapeParamInfo::Kind::kProbability) {
      w.Number(p.name, r.lo);
    } else {
      w.RangeOf(p.name, r);
    }
  }
  if (!info.default_mesh.empty()) w.String("mesh", s.shape_mesh);
  w.Close();
}

// Writes the "camera" section of s.
void WriteCamera(YamlWriter& w, const SceneSpec& s) {
  w.Open("camera");
  w.String("mode", CameraModeName(s.camera.mode));
  w.RangeOf("azimuth_deg", s.camera.azimuth_deg);
  w.RangeOf("elevation_deg", s.camera.elevation_deg);
  w.RangeOf("height_fraction", s.camera.height_fraction);
  w.Number("center_jitter", s.camera.center_jitter);
  w.Number("clearance", s.camera.clearance);
  w.Open("sequence");
  w.Int("frames", s.camera.sequence.frames);
  w.RangeOf("azimuth_span_deg", s.camera.sequence.azimuth_span_deg);
  w.RangeOf("elevation_amplitude_deg", s.camera.sequence.elevation_amplitude_deg);
  w.RangeOf("height_fraction_amplitude", s.camera.sequence.height_fraction_amplitude);
  w.Close();
  w.Close();
}

// Writes the "targets" section of s.
void WriteTargets(YamlWriter& w, const SceneSpec& s) {
  w.Open("targets");
  w.IntRangeOf("count", s.targets.count);
  w.RangeOf("yaw_deg", s.targets.yaw_deg);
  w.RangeOf("gap", s.targets.gap);
  w.RangeOf("depth_offset", s.targets.depth_offset);
  w.Bool("in_view", s.targets.in_view);
  w.Close();
}

// Writes the "distractors" section of s.
void WriteDistractors(YamlWriter& w, const SceneSpec& s) {
  w.Open("distractors");
  const DistractorOptions& d = s.distractors;
  w.IntRangeOf("count", d.count);
  w.Number("category_probability", d.category_probability);
  w.List("categories", d.categories);
  w.List("primitives", d.primitives);
  w.RangeOf("height_fraction", d.height_fraction);
  w.Number("occluder_probability", d.occluder_probability);
  w.Number("max_occlusion", d.max_occlusion);
  w.RangeOf("around_distance", d.around_distance);
  w.Int("attempts", d.attempts);
  w.Close();
}

// Writes the "ground" section of s.
void WriteGround(YamlWriter& w, const SceneSpec& s) {
  w.Open("ground");
  w.Bool("enabled", s.ground.enabled);
  w.Number("half_size", s.ground.half_size);
  w.Open("material");
  WriteMaterial(w, s.ground.material);
  w.Close();
  w.Close();
}

// Writes the "backdrop" section of s.
void WriteBackdrop(YamlWriter& w, const SceneSpec& s) {
  w.Open("backdrop");
  w.Bool("enabled", s.backdrop.enabled);
  w.RangeOf("distance", s.backdrop.distance);
  w.Number("half_width", s.backdrop.half_width);
  w.Number("height", s.backdrop.height);
  w.Open("material");
  WriteMaterial(w, s.backdrop.material);
  w.Close();
  w.Close();
}

// Writes the "materials" section of s.
void WriteObjectMaterials(YamlWriter& w, const SceneSpec& s) {
  w.Open("materials");
  WriteMaterial(w, s.materials.base);
  w.List("label_images", s.materials.label_images);
  w.List("fabric_images", s.materials.fabric_images);
  w.Close();
}

// Writes the "lights" section of s.
void WriteLights(YamlWriter& w, const SceneSpec& s) {
  w.Open("lights");
  const LightOptions& l = s.lights;
  w.IntRangeOf("count", l.count);
  w.WeightsOf("types", l.types);
  w.RangeOf("irradiance", l.irradiance);
  w.RangeOf("elevation_deg", l.elevation_deg);
  w.RangeOf("azimuth_deg", l.azimuth_deg);
  w.RangeOf("distance", l.distance);
  w.Number("color_jitter", l.color_jitter);
  w.RangeOf("angular_radius_deg", l.angular_radius_deg);
  w.RangeOf("point_radius", l.point_radius);
  w.RangeOf("area_size", l.area_size);
  w.Close();
}

// Writes the "environment" section of s.
void WriteEnvironment(YamlWriter& w, const SceneSpec& s) {
  w.Open("environment");
  const EnvironmentOptions& e = s.environment;
  w.Number("map_probability", e.map_probability);
  w.List("maps", e.maps);
  w.RangeOf("color_value", e.color_value);
  w.Number("color_jitter", e.color_jitter);
  w.RangeOf("map_intensity", e.map_intensity);
  w.Bool("visible", e.visible);
  w.Close();
}

// Writes the "render" section of s.
void WriteRender(YamlWriter& w, const SceneSpec& s) {
  w.Open("render");
  const SceneRenderOptions& r = s.render;
  w.Int("samples_per_pixel", r.samples_per_pixel);
  w.Bool("shadows", r.shadows);
  w.Int("light_samples", r.light_samples);
  w.Bool("ambient_occlusion", r.ambient_occlusion);
  w.Number("exposure", r.exposure);
  w.RangeOf("noise_sigma", r.noise_sigma);
  w.RangeOf("blur_sigma", r.blur_sigma);
  w.Bool("normals", r.normals);
  w.Close();
}

}  // namespace

std::string ResolvedSceneYaml(const SceneSpec& s) {
  YamlWriter w;
  w.Comment("Resolved cpsim scene: every option with its value, assets resolved (docs/scene-format.md).");
  w.Comment("Parsing this file gives the same scene and, with the same seed, the same frames.");
  w.Int("version", s.version);
  w.String("name", s.name);
  w.String("category", s.category);
  w.Raw("seed", std::to_string(s.seed));
  WriteImage(w, s);
  WriteShape(w, s);
  WriteCamera(w, s);
  WriteTargets(w, s);
  WriteDistractors(w, s);
  WriteGround(w, s);
  WriteBackdrop(w, s);
  WriteObjectMaterials(w, s);
  WriteLights(w, s);
  WriteEnvironment(w, s);
  WriteRender(w, s);
  return w.str();
}

void WriteResolvedScene(const std::filesystem::path& file, const SceneSpec& spec) {
  WriteFileAtomic(file, ResolvedSceneYaml(spec));
}

}  // namespace cpsim::sim
