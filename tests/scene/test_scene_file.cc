// Scene files (sim/scene/scene_spec.h): validation with file/line/key, the
// resolved scene round trip, builtin scenes and name/path/asset resolution.
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>
#include <opencv2/imgcodecs.hpp>

#include "pipeline/core/error.h"
#include "sim/scene/assets.h"
#include "sim/scene/sampler.h"
#include "sim/scene/scene_spec.h"
#include "tests/testing/matchers.h"

namespace cpsim::sim {

// Readable failures: a spec prints as its resolved YAML.
void PrintTo(const SceneSpec& s, std::ostream* os) { *os << "\n" << ResolvedSceneYaml(s); }

namespace {

namespace fs = std::filesystem;

std::string ReadText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct BadScene {
  std::string name;
  std::string yaml;
  int line;             // expected 1-based line in the message
  std::string key;      // expected key path in the message
  std::string expects;  // a fragment of the expectation
};

// "version: 1\ncategory: mug\n" is prepended unless the case starts with '!'.
const std::vector<BadScene>& BadScenes() {
  static const std::vector<BadScene> cases = {
      {"unknown key", "camera:\n  elevaton_deg: [10, 70]\n", 4, "camera.elevaton_deg", "unknown key"},
      {"unknown top-level key", "ligths:\n  count: 2\n", 3, "ligths", "unknown key"},
      {"unknown shape key of another category", "shape:\n  hinge_angle_deg: [60, 90]\n", 4,
       "shape.hinge_angle_deg", "unknown key"},
      {"wrong type: word for an integer", "image:\n  width: wide\n", 4, "image.width", "an integer"},
      {"wrong type: fraction for an integer", "render:\n  samples_per_pixel: 2.5\n", 4,
       "render.samples_per_pixel", "an integer"},
      {"wrong type: list for a bool", "render:\n  shadows: [1]\n", 4, "render.shadows", "true or false"},
      {"wrong type: quoted number", "camera:\n  center_jitter: \"0.1\"\n", 4, "camera.center_jitter",
       "a number"},
      {"wrong type: mapping for a range", "camera:\n  elevation_deg: {lo: 10}\n", 4, "camera.elevation_deg",
       "a number or a list"},
      {"wrong type: section is a scalar", "camera: 5\n", 3, "camera", "a mapping"},
      {"not finite", "camera:\n  center_jitter: .nan\n", 4, "camera.center_jitter", "a number"},
      {"out of range", "camera:\n  elevation_deg: [10, 95]\n", 4, "camera.elevation_deg", "hi <= 89"},
      {"reversed range", "camera:\n  height_fraction: [0.6, 0.2]\n", 4, "camera.height_fraction", "lo <= hi"},
      {"range of three", "camera:\n  height_fraction: [0.2, 0.4, 0.6]\n", 4, "camera.height_fraction",
       "list of 3"},
      {"shape beyond hard limits", "shape:\n  body_radius: [0.01, 5]\n", 4, "shape.body_radius", "hi <= 0.2"},
      {"probability out of range", "!version: 1\ncategory: book\nshape:\n  standing: 1.5\n", 4,
       "shape.standing", "[0, 1]"},
      {"missing version", "!category: mug\n", 1, "version", "'version: 1'"},
      {"wrong version", "!version: 2\ncategory: mug\n", 1, "version", "version 1"},
      {"missing category", "!version: 1\nseed: 3\n", 1, "category", "'category'"},
      {"unknown category", "!version: 1\ncategory: sofa\n", 2, "category", "one of bike"},
      // yaml-cpp detects the unclosed list where the next key starts (line 5).
      {"bad YAML syntax", "camera:\n  azimuth_deg: [0, 360\nlights:\n  count: 2\n", 5, "", "valid YAML"},
      {"bad YAML indentation", "camera:\n  mode: orbit\n   frames: 3\n", 5, "", "valid YAML"},
      {"too many distractors", "distractors:\n  count: 100000\n", 4, "distractors.count", "hi <= 32"},
      {"too many objects in all", "targets:\n  count: 16\ndistractors:\n  count: [0, 30]\n", 6,
       "distractors.count", "at most 40 objects"},
      {"too many lights", "lights:\n  count: 500\n", 4, "lights.count", "hi <= 16"},
      {"huge image side", "image:\n  width: 100000\n  height: 100000\n", 4, "image.width", "[1, 16384]"},
      {"huge image area", "image:\n  width: 16000\n  height: 16000\n", 4, "image", "67108864 pixels"},
      {"samples per pixel", "render:\n  samples_per_pixel: 100000\n", 4, "render.samples_per_pixel",
       "[1, 1024]"},
      {"sequence too short", "camera:\n  sequence:\n    frames: 1\n", 5, "camera.sequence.frames",
       "[2, 100000]"},
      {"negative seed", "seed: -1\n", 3, "seed", "non-negative integer"},
      {"bad enum", "camera:\n  mode: spiral\n", 4, "camera.mode", "one of orbit, sequence"},
      {"duplicate key", "camera:\n  mode: orbit\n  mode: sequence\n", 5, "camera.mode", "duplicate"},
      {"distractor is the target category", "distractors:\n  categories: [cup, mug]\n", 4,
       "distractors.categories[1]", "other than the target"},
      {"unknown distractor category", "distractors:\n  categories: [sofa]\n", 4, "distractors.categories[0]",
       "one of bike"},
      {"unknown texture name", "materials:\n  textures: {none: 1, plaid: 2}\n", 4, "materials.textures.plaid",
       "unknown key"},
      {"all weights zero", "lights:\n  types: {directional: 0, point: 0}\n", 4, "lights.types",
       "positive weight"},
      {"missing asset", "materials:\n  images: [wood.png, no_such_texture.png]\n", 4, "materials.images[1]",
       "builtin asset"},
      {"missing builtin asset", "environment:\n  maps: [\"builtin:moon.exr\"]\n", 4, "environment.maps[0]",
       "a builtin asset"},
      {"wrong asset kind", "environment:\n  maps: [wood.png]\n", 4, "environment.maps[0]", "OpenEXR"},
      {"image texture weight without images", "materials:\n  images: []\n", 4, "materials.images",
       "at least one image"},
      {"not a mapping", "!- version\n- 1\n", 1, "", "a mapping"},
      {"empty file", "!", 1, "", "empty"},
  };
  return cases;
}

TEST(SceneFile, MalformedFilesGiveInputErrorWithFileLineAndKey) {
  for (const BadScene& c : BadScenes()) {
    SCOPED_TRACE(c.name);
    const std::string text = c.yaml[0] == '!' ? c.yaml.substr(1) : "version: 1\ncategory: mug\n" + c.yaml;
    try {
      ParseScene(text, "scenes/bad.yaml");
      ADD_FAILURE() << "no InputError";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
      EXPECT_EQ(what.rfind("scenes/bad.yaml:" + std::to_string(c.line) + ":", 0), 0u) << what;
      if (!c.key.empty()) {
        EXPECT_NE(what.find("(key '" + c.key + "')"), std::string::npos) << what;
      }
      EXPECT_NE(what.find(c.expects), std::string::npos) << what;
    }
  }
}

TEST(SceneFile, SyntaxErrorNamesTheKeyOnItsLine) {
  try {
    ParseScene("version: 1\ncategory: mug\nlights:\n  count: [1, 3\n", "x.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("x.yaml:"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("valid YAML"), std::string::npos);
  }
  // A syntax error whose mark lands on a "key: value" line names that key.
  try {
    ParseScene("version: 1\ncategory: mug\ncamera:\n  mode: orbit\n   frames: 3\n", "x.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("near key"), std::string::npos) << e.what();
  }
}

TEST(SceneFile, MinimalFileGetsEveryDefault) {
  const SceneSpec s = ParseScene("version: 1\ncategory: laptop\n", "min.yaml", {}, "min");
  SceneSpec d = DefaultScene("laptop");
  d.name = "min";
  EXPECT_EQ(s, d);
  EXPECT_EQ(s.image.width, 600);
  EXPECT_DOUBLE_EQ(s.image.fx, 663.03);
  EXPECT_DOUBLE_EQ(s.image.cx, 300.28);
  EXPECT_DOUBLE_EQ(s.image.cy, 395.00);
  EXPECT_EQ(s.shape.at("hinge_angle_deg"), (Range{60.0, 130.0}));
  // Intrinsics default to the Objectron frame scaled with the image size.
  const SceneSpec half =
      ParseScene("version: 1\ncategory: cup\nimage: {width: 300, height: 400}\n", "h.yaml");
  EXPECT_DOUBLE_EQ(half.image.fx, 663.03 / 2);
  EXPECT_DOUBLE_EQ(half.image.cx, 300.28 / 2);
  EXPECT_DOUBLE_EQ(half.image.cy, 395.00 / 2);
  // A scalar range is a constant.
  const SceneSpec c = ParseScene("version: 1\ncategory: cup\ncamera: {elevation_deg: 30}\n", "c.yaml");
  EXPECT_EQ(c.camera.elevation_deg, (Range{30.0, 30.0}));
}

TEST(SceneFile, CheckNamesTheOptionOfSpecsBuiltInCode) {
  SceneSpec s = DefaultScene("mug");
  s.lights.count = IntRange{0, 99};
  try {
    s.Check();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.location(), "key 'lights.count'");
  }
  s = DefaultScene("mug");
  s.materials.base.images.push_back("not-loaded.png");
  EXPECT_THROW(s.Check(), InputError);
}

std::string FrameDigest(const SceneSpec& spec, long long frame) {
  return SceneInstanceToJson(SampleFrame(spec, 99, frame)).dump();
}

// The resolved scene re-parses to the same spec, is a fixed point of
// write-read-write, and samples the same frames.
TEST(SceneFile, ResolvedSceneRoundTrip) {
  for (const std::string& name : CategoryNames()) {
    SCOPED_TRACE(name);
    const SceneSpec spec = BuiltinScene(name);
    const std::string text = ResolvedSceneYaml(spec);
    const SceneSpec again = ParseScene(text, "resolved.yaml");
    EXPECT_EQ(again, spec);
    EXPECT_EQ(ResolvedSceneYaml(again), text);
    for (long long f : {0LL, 7LL}) EXPECT_EQ(FrameDigest(again, f), FrameDigest(spec, f));
  }
}

TEST(SceneFile, ResolvedSceneRoundTripThroughAFileWithUnusualValues) {
  const fs::path dir = cpsim::testing::TestTempDir();
  const std::string text = R"(version: 1
name: "1e3"
category: shoe
seed: 18446744073709551615
image: {width: 641, height: 479, fx: 512.3456789012345, cx: 320.1}
shape:
  length: [0.2500000000000001, 0.3]
camera:
  mode: sequence
  elevation_deg: [12.5, 12.5]
  height_fraction: [0.1, 0.30000000000000004]
  center_jitter: 0
  sequence: {frames: 7, azimuth_span_deg: 45}
targets: {count: [1, 3], gap: 0.1}
distractors: {count: 4, category_probability: 1, categories: [cup], primitives: []}
lights: {count: [0, 2], types: {area: 1}, irradiance: 1e-3}
environment: {map_probability: 0, maps: []}
render: {samples_per_pixel: 16, noise_sigma: [0, 0.02], normals: true}
)";
  const SceneSpec spec = ParseScene(text, "odd.yaml", dir);
  EXPECT_EQ(spec.name, "1e3");  // a name that reads as a number unless the writer quotes it
  // A name becomes a folder name: quotes, spaces, ':' and '#' are refused where it is read.
  std::string odd = text;
  odd.replace(odd.find("\"1e3\""), 5, "\"odd \\\"name\\\" : with # chars\"");
  EXPECT_THROW(ParseScene(odd, "odd.yaml", dir), InputError);
  EXPECT_EQ(spec.seed, 18446744073709551615ULL);
  const fs::path file = dir / "resolved.yaml";
  WriteResolvedScene(file, spec);
  const SceneSpec again = ReadSceneFile(file);
  EXPECT_EQ(again, spec);
  EXPECT_EQ(ResolvedSceneYaml(again), ResolvedSceneYaml(spec));
  for (long long f : {0LL, 6LL, 7LL}) EXPECT_EQ(FrameDigest(again, f), FrameDigest(spec, f));
}

// Every key the resolved scene writes is documented in docs/scene-format.md.
TEST(SceneFile, EveryResolvedKeyIsDocumented) {
  const std::string doc = ReadText(fs::path(CPSIM_SOURCE_DIR) / "docs" / "scene-format.md");
  ASSERT_FALSE(doc.empty());
  std::set<std::string> keys;
  std::function<void(const YAML::Node&, const std::string&)> walk = [&](const YAML::Node& n,
                                                                        const std::string& p) {
    if (!n.IsMap()) return;
    for (auto it = n.begin(); it != n.end(); ++it) {
      const std::string k = p.empty() ? it->first.Scalar() : p + "." + it->first.Scalar();
      // Weight names (textures, light types) are documented with their map.
      if (p.ends_with("textures") || p.ends_with("types")) continue;
      keys.insert(k);
      walk(it->second, k);
    }
  };
  for (const char* name : {"mug", "shoe", "book"})
    walk(YAML::Load(ResolvedSceneYaml(BuiltinScene(name))), "");
  for (const std::string& k : keys) {
    EXPECT_NE(doc.find("`" + k + "`"), std::string::npos) << "docs/scene-format.md lacks `" << k << "`";
  }
}

TEST(SceneFile, BuiltinScenesAreTheSourceFiles) {
  for (const std::string& name : CategoryNames()) {
    const fs::path file = fs::path(CPSIM_SOURCE_DIR) / "scenes" / (name + ".yaml");
    EXPECT_EQ(BuiltinSceneText(name), ReadText(file)) << "rebuild: the embedded " << name << ".yaml is stale";
    const SceneSpec builtin = BuiltinScene(name);
    const SceneSpec from_file = ReadSceneFile(file);
    EXPECT_EQ(builtin, from_file);
    EXPECT_EQ(builtin.category, name);
    EXPECT_EQ(builtin.source, "builtin:scenes/" + name + ".yaml");
  }
}

TEST(SceneFile, NameVersusPathResolution) {
  EXPECT_EQ(LoadScene("mug").source, "builtin:scenes/mug.yaml");
  const fs::path dir = cpsim::testing::TestTempDir();
  const fs::path file = dir / "my_bottles.yaml";
  std::ofstream(file) << "version: 1\ncategory: bottle\n";
  const SceneSpec s = LoadScene(file.string());
  EXPECT_EQ(s.name, "my_bottles");
  EXPECT_EQ(s.source, file.string());
  try {
    LoadScene("sofa");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("builtin scene name (bike, book"), std::string::npos) << e.what();
  }
  EXPECT_THROW(LoadScene("no_such_dir/mug.yaml"), InputError);  // a path: never a builtin
  EXPECT_THROW(LoadScene("mug.yml"), InputError);
}

TEST(SceneFile, AssetsResolveRelativeToTheSceneThenBuiltin) {
  const fs::path dir = cpsim::testing::TestTempDir();
  cv::Mat img(2, 2, CV_8UC3, cv::Scalar(0, 0, 255));  // BGR: pure red
  img.at<cv::Vec3b>(1, 1) = cv::Vec3b(128, 128, 128);
  ASSERT_TRUE(cv::imwrite((dir / "tex.png").string(), img));
  const fs::path file = dir / "scene.yaml";
  std::ofstream(file)
      << "version: 1\ncategory: cup\nmaterials:\n  images: [tex.png, wood.png, \"builtin:label.png\"]\n";
  const SceneSpec s = ReadSceneFile(file);
  const auto& refs = s.materials.base.images;
  ASSERT_EQ(refs.size(), 3u);
  EXPECT_EQ(refs[0], (dir / "tex.png").lexically_normal().string());
  EXPECT_EQ(refs[1], "builtin:wood.png");
  EXPECT_EQ(refs[2], "builtin:label.png");
  const ImageRgb& t = *s.assets.images.at(refs[0]);
  ASSERT_EQ(t.width, 2);
  EXPECT_FLOAT_EQ(t.rgb[0], 1.0f);  // red channel first
  EXPECT_FLOAT_EQ(t.rgb[1], 0.0f);
  EXPECT_FLOAT_EQ(t.rgb[2], 0.0f);
  EXPECT_NEAR(t.rgb[9], SrgbDecode(128.0 / 255.0), 1e-6);  // pixel (1, 1), sRGB -> linear
  // The resolved scene names the absolute path, so it loads from anywhere.
  const SceneSpec again = ParseScene(ResolvedSceneYaml(s), "elsewhere.yaml", fs::temp_directory_path());
  EXPECT_EQ(again, s);
  // A file next to the scene shadows a builtin asset of the same name.
  ASSERT_TRUE(cv::imwrite((dir / "wood.png").string(), img));
  EXPECT_EQ(ReadSceneFile(file).materials.base.images[1], (dir / "wood.png").lexically_normal().string());
}

// A custom shoe mesh is an asset like any other; one the model cannot use (flat
// along an axis, or not a mesh) is an InputError at its key, not a crash.
TEST(SceneFile, CustomMeshesAreCheckedAtLoad) {
  const fs::path dir = cpsim::testing::TestTempDir();
  std::ofstream(dir / "box.obj")
      << "v -1 0 -1\nv 1 0 -1\nv 1 2 1\nv -1 2 1\nv 0 1 3\nf 1 2 3 4\nf 1 2 5\nf 3 4 5\n";
  std::ofstream(dir / "flat.obj") << "v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 3\n";
  std::ofstream(dir / "text.obj") << "hello\n";
  auto scene = [&](const std::string& mesh) {
    const fs::path f = dir / "shoes.yaml";
    std::ofstream(f) << "version: 1\ncategory: shoe\nshape:\n  mesh: " << mesh << "\n";
    return f;
  };
  const SceneSpec ok = ReadSceneFile(scene("box.obj"));
  EXPECT_EQ(ok.shape_mesh, (dir / "box.obj").lexically_normal().string());
  const SceneInstance s = SampleFrame(ok, 0, 0);
  EXPECT_EQ(s.objects[0].parts.size(), 1u);  // the OBJ has no groups: one part, the "upper" slot
  for (const char* bad : {"flat.obj", "text.obj", "missing.obj"}) {
    try {
      ReadSceneFile(scene(bad));
      ADD_FAILURE() << bad;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("shoes.yaml:4:"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("(key 'shape.mesh')"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace cpsim::sim
