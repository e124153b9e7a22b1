// Scene files (docs/scene-format.md): the YAML description of how frames of one
// target category are sampled, its parsed form SceneSpec, and the resolved scene
// (every option written out, defaults filled in, assets resolved, the seed).
//
// Units: metres, degrees where a key ends in _deg, linear RGB in [0, 1]; world
// frame y up with the ground at y = 0 (scene_instance.h).
//
// Errors: every problem in a scene file is an InputError whose what() reads
//   "<file>:<line>:<column> (key '<a.b.c>'): expected <...>"
// (line and column 1-based, from yaml-cpp marks; for a missing key, the mark of
// the mapping that lacks it). SceneSpec::Check() applies the same rules to a
// spec built in code and names the key path without a line.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/core/camera.h"
#include "sim/scene/categories.h"
#include "sim/scene/scene_instance.h"

namespace cpsim::sim {

inline constexpr int kSceneVersion = 1;
// Guards against absurd requests (InputError beyond these).
inline constexpr int kMaxTargets = 16;          // target instances per frame
inline constexpr int kMaxDistractors = 32;      // distractors per frame
inline constexpr int kMaxObjectsPerFrame = 40;  // targets + distractors (upper bounds of the counts)
inline constexpr int kMaxLights = 16;
inline constexpr int kMaxSequenceFrames = 100000;
inline constexpr int kMaxSamplesPerPixel = 1024;
inline constexpr int kMaxLightSamples = 64;
inline constexpr int kMaxPlacementAttempts = 1000;

// An integer interval [lo, hi] sampled uniformly.
struct IntRange {
  long long lo = 0;
  long long hi = 0;
  bool operator==(const IntRange&) const = default;
};

// Non-negative weights by name; a choice is drawn with probability w / sum(w).
// Parsed maps list every allowed name (names a file leaves out get weight 0).
using Weights = std::map<std::string, double>;

// Focal lengths allowed, per pixel of the image's longer side: fields of view
// from 169 degrees (0.05) to 0.6 degrees (100) along that side.
inline constexpr double kMinFocalPerSide = 0.05;
inline constexpr double kMaxFocalPerSide = 100.0;

// Image size and pinhole intrinsics (OpenCV convention of pipeline/core/camera.h).
struct ImageOptions {
  int width = 600;     // pixels, [1, kMaxImageSide], width*height <= kMaxImagePixels
  int height = 800;    // pixels
  double fx = 663.03;  // focal lengths, pixels, in [kMin, kMax]FocalPerSide x max(width, height).
  double fy = 663.03;  //   In a file, defaults scale with the image size: fx = fy = 663.03 * height / 800
  double cx =
      300.28;  // principal point, pixels, in [0, width] x [0, height]; in a file default 300.28 * width / 600
  double cy = 395.00;  //   and 395.00 * height / 800 (CenterPose/Objectron portrait frame,
                       //   docs/reference.md#annotation-format)
  Intrinsics ToIntrinsics() const;
  bool operator==(const ImageOptions&) const = default;
  // Throws InputError(source, "key 'image.<field>'", ...) naming the violated option.
  void Check(const std::string& source) const;
};

struct SequenceOptions {
  int frames = 30;                             // frames per sequence, [2, kMaxSequenceFrames]
  Range azimuth_span_deg{90.0, 180.0};         // azimuth swept over a sequence, in [0, 360]
  Range elevation_amplitude_deg{0.0, 10.0};    // sinusoidal elevation swing, in [0, 30]
  Range height_fraction_amplitude{0.0, 0.08};  // sinusoidal swing of the fill fraction, in [0, 0.3]
  bool operator==(const SequenceOptions&) const = default;
  // Throws InputError naming 'camera.sequence.<field>'.
  void Check(const std::string& source) const;
};

// Camera placement relative to the primary target (target instance 0).
struct CameraOptions {
  enum class Mode {
    kOrbit,     // every frame independent: a random viewpoint on the orbit
    kSequence,  // video-like: frames_per_sequence consecutive frames circle a static scene
  };
  Mode mode = Mode::kOrbit;
  Range azimuth_deg{0.0, 360.0};    // viewpoint azimuth atan2(z, x) in the target's frame, [-360, 720]
                                    // (docs/reference.md#metrics)
  Range elevation_deg{10.0, 70.0};  // viewpoint elevation above the target's horizontal, in [1, 89]
  Range height_fraction{0.2, 0.6};  // target's projected cuboid height / image height, in [0.02, 1.5]
  double center_jitter = 0.1;       // max offset of the target centre's projection from the image
                                    // centre, fraction of the image size per axis, [0, 0.45]
  double clearance = 0.05;          // min distance from the camera to any object's cuboid, m, [0.001, 10]
  SequenceOptions sequence;         // used when mode = sequence
  bool operator==(const CameraOptions&) const = default;
  // Throws InputError naming 'camera.<field>' (and the sequence's fields).
  void Check(const std::string& source) const;
};

// Colours and textures drawn for a surface.
struct MaterialOptions {
  Range saturation{0.1, 0.8};       // HSV saturation of the albedo, [0, 1] (hue is uniform)
  Range value{0.25, 0.85};          // HSV value of the albedo, [0, 1]
  Range specular{0.0, 0.3};         // Blinn-Phong weight, [0, 1]
  Range shininess{8.0, 96.0};       // Blinn-Phong exponent, [1, 10000]
  Range texture_scale{0.01, 0.06};  // pattern period, m, [1e-4, 100]
  Weights textures{{"none", 0.4},   {"checker", 0.1},     {"stripes", 0.15},
                   {"noise", 0.15}, {"label_bands", 0.1}, {"image", 0.1}};  // texture type weights
  std::vector<std::string> images{"wood.png", "fabric.png", "label.png"};   // image textures (assets)
  bool operator==(const MaterialOptions&) const = default;
  // Throws InputError naming '<key_prefix>.<field>' (asset loading is checked by SceneSpec::Check).
  void Check(const std::string& source, const std::string& key_prefix) const;
};

// Object materials: MaterialOptions for kRandom slots, plus the image lists of the
// label and fabric styles (categories.h MaterialStyle).
struct ObjectMaterialOptions {
  MaterialOptions base;                                  // the keys of MaterialOptions
  std::vector<std::string> label_images{"label.png"};    // label style: one of these, or label bands
  std::vector<std::string> fabric_images{"fabric.png"};  // fabric style: one of these, or noise
  bool operator==(const ObjectMaterialOptions&) const = default;
  // Throws InputError naming 'materials.<field>'.
  void Check(const std::string& source) const;
};

struct TargetOptions {
  IntRange count{1, 1};           // target instances per frame, [1, kMaxTargets]
  Range yaw_deg{0.0, 360.0};      // yaw of each target about world y, [-360, 720]
  Range gap{0.02, 0.3};           // clearance between neighbouring targets, m, [0, 10]
  Range depth_offset{-0.2, 0.2};  // secondary targets' offset along the view direction, m, [-10, 10]
  // Secondary targets only where every camera of the frame (all frames of a
  // sequence) sees them in front, with the projected centre and at least 5 of the
  // 8 projected corners inside the image (CenterPose's training targets skip
  // objects with the centre outside and <= 4 corners inside, docs/reference.md#training-targets; such an
  // object is then undetectable even for a perfect network).
  bool in_view = true;
  bool operator==(const TargetOptions&) const = default;
  // Throws InputError naming 'targets.<field>'.
  void Check(const std::string& source) const;
};

struct DistractorOptions {
  IntRange count{0, 2};                 // distractors per frame, [0, kMaxDistractors]
  double category_probability = 0.5;    // P(an object of another category) vs a plain primitive, [0, 1]
  std::vector<std::string> categories;  // candidate categories (default: all but the target)
  std::vector<std::string> primitives{"box", "cylinder", "sphere", "capsule", "torus", "frustum"};
  Range height_fraction{0.3, 1.0};    // distractor height / primary target height, [0.01, 10]
  double occluder_probability = 0.5;  // P(placed between camera and target) vs around it, [0, 1]
  double max_occlusion = 0.6;         // max fraction of the target's projected box an occluder's
                                      // projected box may cover, (0, 1]
  Range around_distance{0.05, 0.6};   // clearance of "around" distractors from the target, m, [0, 100]
  int attempts = 20;                  // placement tries per distractor before it is dropped, [1, 1000]
  bool operator==(const DistractorOptions&) const = default;
  // Throws InputError naming 'distractors.<field>'; the target category may not be a distractor.
  void Check(const std::string& source, const std::string& target_category) const;
};

struct GroundOptions {
  bool enabled = true;     // a textured ground quad at y = 0 (the supporting plane is y = 0 either way)
  double half_size = 6.0;  // half side of the ground quad, m, [0.1, 10000]
  MaterialOptions material{Range{0.0, 0.5},
                           Range{0.3, 0.8},
                           Range{0.0, 0.15},
                           Range{8.0, 32.0},
                           Range{0.1, 0.6},
                           Weights{{"none", 0.15},
                                   {"checker", 0.2},
                                   {"stripes", 0.1},
                                   {"noise", 0.2},
                                   {"label_bands", 0.0},
                                   {"image", 0.35}},
                           {"wood.png", "fabric.png"}};
  bool operator==(const GroundOptions&) const = default;
  // Throws InputError naming 'ground.<field>'.
  void Check(const std::string& source) const;
};

struct BackdropOptions {
  bool enabled = true;       // a vertical quad behind the objects, facing the camera
  Range distance{0.5, 2.5};  // distance behind the farthest object, m, [0, 1000]
  double half_width = 6.0;   // m, [0.1, 10000]
  double height = 4.0;       // m, [0.1, 10000]
  MaterialOptions material{Range{0.0, 0.4},
                           Range{0.3, 0.85},
                           Range{0.0, 0.05},
                           Range{8.0, 16.0},
                           Range{0.2, 1.0},
                           Weights{{"none", 0.4},
                                   {"checker", 0.1},
                                   {"stripes", 0.2},
                                   {"noise", 0.2},
                                   {"label_bands", 0.0},
                                   {"image", 0.1}},
                           {"wood.png", "fabric.png"}};
  bool operator==(const BackdropOptions&) const = default;
  // Throws InputError naming 'backdrop.<field>'.
  void Check(const std::string& source) const;
};

// Lights (units of scene_instance.h: E for directional, I for point, L for area).
struct LightOptions {
  IntRange count{1, 3};                                                // lights per frame, [0, kMaxLights]
  Weights types{{"directional", 0.5}, {"point", 0.3}, {"area", 0.2}};  // type weights
  Range irradiance{2.0, 4.0};          // total irradiance E at the target from all lights, [0, 1000]
  Range elevation_deg{25.0, 80.0};     // light direction elevation, [1, 90]
  Range azimuth_deg{-110.0, 110.0};    // light azimuth relative to the camera's side of the target
                                       // (0 = from the camera's direction), [-180, 180]
  Range distance{1.5, 4.0};            // point/area light distance from the target, m, [0.05, 1000]
  double color_jitter = 0.15;          // per-channel tint, colour = 1 + U[-j, j], [0, 0.9]
  Range angular_radius_deg{0.0, 3.0};  // directional light disc radius, [0, 30]
  Range point_radius{0.0, 0.05};       // spherical point light radius, m, [0, 10]
  Range area_size{0.3, 1.0};           // side of the square area light, m, [0.01, 100]
  bool operator==(const LightOptions&) const = default;
  // Throws InputError naming 'lights.<field>'.
  void Check(const std::string& source) const;
};

struct EnvironmentOptions {
  double map_probability = 0.5;  // P(an environment map) vs a uniform colour, [0, 1]
  std::vector<std::string> maps{"sky.exr", "studio.exr"};  // equirectangular EXR assets
  Range color_value{0.15, 0.4};   // uniform environment radiance (grey level), [0, 100]
  double color_jitter = 0.1;      // per-channel tint of the uniform colour, [0, 0.9]
  Range map_intensity{0.5, 1.5};  // multiplier of the map, [0, 100]
  bool visible = true;            // seen directly where primary rays escape
  bool operator==(const EnvironmentOptions&) const = default;
  // Throws InputError naming 'environment.<field>'.
  void Check(const std::string& source) const;
};

// RenderSettings of scene_instance.h; noise and blur are drawn per frame.
struct SceneRenderOptions {
  int samples_per_pixel = 4;  // [1, kMaxSamplesPerPixel]
  bool shadows = true;
  int light_samples = 1;  // [1, kMaxLightSamples]
  bool ambient_occlusion = false;
  double exposure = 1.0;        // (0, 1000]
  Range noise_sigma{0.0, 0.0};  // sensor noise sd, sRGB units, [0, 0.5]
  Range blur_sigma{0.0, 0.0};   // Gaussian blur, pixels, [0, 50]
  bool normals = false;         // write_normals
  bool operator==(const SceneRenderOptions&) const = default;
  // Throws InputError naming 'render.<field>'.
  void Check(const std::string& source) const;
};

// Assets loaded for a scene (by resolved reference: "builtin:NAME" or an absolute path).
struct SceneAssets {
  std::map<std::string, std::shared_ptr<const ImageRgb>> images;        // textures
  std::map<std::string, std::shared_ptr<const ImageRgb>> environments;  // EXR maps
  std::shared_ptr<const MeshAsset> mesh;                                // the category's mesh, if any
  std::map<std::string, std::shared_ptr<const MeshAsset>>
      distractor_meshes;  // by category (builtin default mesh)
};

struct SceneSpec {
  int version = kSceneVersion;
  std::string name;        // scene name (default: the file stem)
  std::string category;    // target category (categories.h), required in files
  std::uint64_t seed = 0;  // default seed of the dataset (the CLI may override it)
  ImageOptions image;
  ShapeRanges shape;       // every parameter of the category (defaults filled in)
  std::string shape_mesh;  // mesh asset of mesh-based categories (shoe), else ""
  CameraOptions camera;
  TargetOptions targets;  // (yaw_deg applies to every target, the primary one included)
  DistractorOptions distractors;
  GroundOptions ground;
  BackdropOptions backdrop;
  ObjectMaterialOptions materials;
  LightOptions lights;
  EnvironmentOptions environment;
  SceneRenderOptions render;

  // Where it was read from (error messages, relative asset paths); not part of the scene.
  std::string source;
  std::filesystem::path base_dir;  // folder of the file ("" for builtin scenes)
  SceneAssets assets;

  // The scene content, without source/base_dir/assets.
  bool operator==(const SceneSpec& other) const;

  // Throws InputError(source, "key '<path>'", ...) naming the first violated option:
  // every section's Check(), the shape ranges against the category's limits, the
  // object count limit, and that every referenced asset was loaded
  // (LoadSceneAssets) and a mesh-based category's mesh builds a valid object.
  void Check() const;
};

// A SceneSpec for `category` with every default filled in (the "defaults"
// distractor categories, the category's shape ranges and mesh) and assets loaded;
// throws InputError for an unknown category.
SceneSpec DefaultScene(const std::string& category);

// Parses scene-file text. `source` names it in errors; `base_dir` is where
// relative asset paths are looked up ("" = builtin assets only); `default_name`
// is the scene name when the text sets none. Loads the assets and runs Check().
SceneSpec ParseScene(const std::string& yaml_text, const std::string& source,
                     const std::filesystem::path& base_dir = {}, const std::string& default_name = "scene");
// Reads and parses a scene file (name from the stem unless the file sets one).
SceneSpec ReadSceneFile(const std::filesystem::path& file);
// One of the 10 scenes compiled into the library ("mug", ... = CategoryNames()).
// Throws InputError listing the names if there is none.
SceneSpec BuiltinScene(const std::string& name);
// Text of a builtin scene file; empty if there is none.
std::string BuiltinSceneText(const std::string& name);
// Name or path: an argument that names an existing file, contains a '/' or ends
// in .yaml/.yml is read as a file; otherwise it must be a builtin scene name.
SceneSpec LoadScene(const std::string& name_or_path);

// Resolves every asset reference of the spec (materials, ground, backdrop,
// environment maps, shape mesh) to "builtin:NAME" or an absolute path and loads
// them into spec->assets, with the builtin default mesh of every mesh-based
// distractor category. Throws InputError naming the key of a missing asset.
void LoadSceneAssets(SceneSpec* spec);

// The resolved scene: YAML with every key written (defaults filled in, asset
// references resolved, numbers with round-trip precision, the seed). Parsing it
// gives a SceneSpec equal to `spec` and hence the same frames.
std::string ResolvedSceneYaml(const SceneSpec& spec);
// Writes ResolvedSceneYaml atomically.
void WriteResolvedScene(const std::filesystem::path& file, const SceneSpec& spec);

std::string CameraModeName(CameraOptions::Mode mode);

}  // namespace cpsim::sim
