#include "sim/scene/sampler.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "pipeline/core/cuboid.h"
#include "pipeline/core/error.h"
#include "pipeline/core/random.h"
#include "sim/scene/assets.h"
#include "sim/scene/geometry.h"

namespace cpsim::sim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
// Sequences longer than this check collisions and occlusion on this many evenly
// spaced frames, with the clearance grown by the largest step between them.
constexpr int kMaxCheckedCameras = 256;

using Q = Eigen::Quaterniond;

// Every stream of a frame: SeedFor(seed, purpose, {category hash, ids...}), so
// that scenes of different categories with the same seed are not correlated.
struct Streams {
  std::uint64_t seed;
  std::uint64_t category;
  Rng operator()(std::string_view purpose, std::uint64_t a) const {
    return Rng(SeedFor(seed, purpose, {category, a}));
  }
  Rng operator()(std::string_view purpose, std::uint64_t a, std::uint64_t b) const {
    return Rng(SeedFor(seed, purpose, {category, a, b}));
  }
  Rng operator()(std::string_view purpose, std::uint64_t a, std::uint64_t b, std::uint64_t c) const {
    return Rng(SeedFor(seed, purpose, {category, a, b, c}));
  }
};

long long UniformCount(Rng& rng, const IntRange& r) {
  return r.lo + static_cast<long long>(rng.UniformInt(static_cast<std::uint32_t>(r.hi - r.lo + 1)));
}

double HorizontalRadius(const Vec3& dims) { return 0.5 * std::hypot(dims.x(), dims.z()); }

// Upright pose: yaw about world y, cuboid bottom on the ground at (x, z).
Rigid3 Upright(double yaw, double x, double z, const Vec3& dims) {
  return Rigid3(Q(Eigen::AngleAxisd(yaw, Vec3::UnitY())), Vec3(x, 0.5 * dims.y(), z));
}

// Linear RGB albedo from HSV (hue in [0, 1), values as display sRGB).
Vec3 HsvToLinear(double h, double s, double v) {
  const double c = v * s, hp = 6.0 * (h - std::floor(h));
  const double x = c * (1.0 - std::abs(std::fmod(hp, 2.0) - 1.0));
  Vec3 rgb;
  if (hp < 1)
    rgb = Vec3(c, x, 0);
  else if (hp < 2)
    rgb = Vec3(x, c, 0);
  else if (hp < 3)
    rgb = Vec3(0, c, x);
  else if (hp < 4)
    rgb = Vec3(0, x, c);
  else if (hp < 5)
    rgb = Vec3(x, 0, c);
  else
    rgb = Vec3(c, 0, x);
  rgb += Vec3::Constant(v - c);
  return Vec3(SrgbDecode(rgb.x()), SrgbDecode(rgb.y()), SrgbDecode(rgb.z()));
}

std::string PickWeighted(Rng& rng, const Weights& w) {
  double total = 0.0;
  for (const auto& [name, weight] : w) total += weight;
  const double u = rng.Uniform() * total;
  double acc = 0.0;
  std::string last;
  for (const auto& [name, weight] : w) {
    if (weight <= 0.0) continue;
    acc += weight;
    last = name;
    if (u < acc) return name;
  }
  return last;
}

template <typename T>
const T& PickUniform(Rng& rng, const std::vector<T>& v) {
  return v[rng.UniformInt(static_cast<std::uint32_t>(v.size()))];
}

Vec3 RandomColor(Rng& rng, const MaterialOptions& m) {
  const double h = rng.Uniform();
  const double s = m.saturation.Sample(rng);
  const double v = m.value.Sample(rng);
  return HsvToLinear(h, s, v);
}

std::shared_ptr<const ImageRgb> ImageOf(const SceneSpec& spec, const std::string& ref) {
  const auto it = spec.assets.images.find(ref);
  CPSIM_CHECK(it != spec.assets.images.end(), "image asset '" + ref + "' not loaded (Check() guards this)");
  return it->second;
}

// A material of the scene's random kind (MaterialOptions).
Material RandomMaterial(Rng& rng, const SceneSpec& spec, const MaterialOptions& m) {
  Material mat;
  mat.albedo = RandomColor(rng, m);
  mat.specular = m.specular.Sample(rng);
  mat.shininess = m.shininess.Sample(rng);
  const std::string kind = PickWeighted(rng, m.textures);
  Texture& t = mat.texture;
  t.color_a = mat.albedo;
  t.color_b = RandomColor(rng, m);
  t.scale = m.texture_scale.Sample(rng);
  t.noise_seed = rng.NextU32();
  const int axis = static_cast<int>(rng.UniformInt(3));
  t.axis = Vec3::Unit(axis);
  if (kind == "checker") {
    t.type = Texture::Type::kChecker;
  } else if (kind == "stripes") {
    t.type = Texture::Type::kStripes;
  } else if (kind == "noise") {
    t.type = Texture::Type::kNoise;
  } else if (kind == "label_bands") {
    t.type = Texture::Type::kLabelBands;
    t.axis = Vec3::UnitY();
    t.band_low = rng.Uniform(0.15, 0.4);
    t.band_high = rng.Uniform(0.6, 0.85);
  } else if (kind == "image" && !m.images.empty()) {
    t.type = Texture::Type::kImage;
    t.image = ImageOf(spec, PickUniform(rng, m.images));
    t.color_a = Vec3::Ones();
  }
  return mat;
}

Material StyledMaterial(Rng& rng, const SceneSpec& spec, MaterialStyle style) {
  const ObjectMaterialOptions& o = spec.materials;
  Material mat;
  switch (style) {
    case MaterialStyle::kRandom:
      return RandomMaterial(rng, spec, o.base);
    case MaterialStyle::kLabel: {
      mat = RandomMaterial(rng, spec, o.base);
      const bool image = !o.label_images.empty() && rng.Bernoulli(0.5);
      Texture& t = mat.texture;
      if (image) {
        t.type = Texture::Type::kImage;
        t.image = ImageOf(spec, PickUniform(rng, o.label_images));
      } else {
        t.type = Texture::Type::kLabelBands;
        t.axis = Vec3::UnitY();
        t.color_b = RandomColor(rng, o.base);
        t.band_low = rng.Uniform(0.15, 0.4);
        t.band_high = rng.Uniform(0.6, 0.85);
      }
      return mat;
    }
    case MaterialStyle::kFabric: {
      mat = RandomMaterial(rng, spec, o.base);
      mat.specular = rng.Uniform(0.0, 0.05);
      Texture& t = mat.texture;
      if (!o.fabric_images.empty() && rng.Bernoulli(0.6)) {
        t.type = Texture::Type::kImage;
        t.image = ImageOf(spec, PickUniform(rng, o.fabric_images));
      } else {
        t.type = Texture::Type::kNoise;
        t.color_b = mat.albedo * rng.Uniform(0.5, 0.8);
        t.scale = rng.Uniform(0.002, 0.01);
      }
      return mat;
    }
    case MaterialStyle::kDark: {
      const double g = rng.Uniform(0.015, 0.06);
      mat.albedo = Vec3::Constant(g);
      mat.specular = rng.Uniform(0.3, 0.6);
      mat.shininess = rng.Uniform(32.0, 256.0);
      return mat;
    }
    case MaterialStyle::kMetal: {
      const double g = rng.Uniform(0.35, 0.75);
      mat.albedo = Vec3(g * rng.Uniform(0.95, 1.05), g, g * rng.Uniform(0.95, 1.08));
      mat.specular = rng.Uniform(0.4, 0.8);
      mat.shininess = rng.Uniform(64.0, 512.0);
      return mat;
    }
    case MaterialStyle::kPaper: {
      const double g = rng.Uniform(0.7, 0.88);
      mat.albedo = Vec3(g, g * rng.Uniform(0.96, 1.0), g * rng.Uniform(0.85, 0.97));
      mat.specular = 0.02;
      mat.shininess = 8.0;
      return mat;
    }
    case MaterialStyle::kRubber: {
      const double g = rng.Uniform(0.02, 0.35);
      mat.albedo = Vec3::Constant(g);
      mat.specular = rng.Uniform(0.0, 0.1);
      mat.shininess = rng.Uniform(8.0, 32.0);
      return mat;
    }
    case MaterialStyle::kInside: {
      const double g = rng.Uniform(0.02, 0.1);
      mat.albedo = Vec3(g, g * rng.Uniform(0.7, 1.0), g * rng.Uniform(0.5, 1.0));
      mat.specular = 0.05;
      mat.shininess = 16.0;
      return mat;
    }
  }
  return mat;
}

// ---------------------------------------------------------------- cameras

struct CameraPlacement {
  Rigid3 cam_from_world;
  Vec3 center = Vec3::Zero();  // world
  double fraction = 0.0;       // achieved
  bool exact = true;
};

// The camera on the ray from the target's cuboid centre at (azimuth, elevation)
// in the target's frame, rotated so that the centre projects to the image centre
// plus `jitter_px`, at the distance giving `fraction` (see sampler.h).
CameraPlacement PlaceCamera(const Intrinsics& k, const Rigid3& world_from_target, const Vec3& dims,
                            double az_deg, double el_deg, double fraction, const Vec2& jitter_px,
                            double clearance) {
  const Vec3 ct = world_from_target.translation;
  const double az = az_deg * kDeg, el = el_deg * kDeg;
  const Vec3 u = world_from_target.rotation *
                 Vec3(std::cos(el) * std::cos(az), std::sin(el), std::cos(el) * std::sin(az));
  const Mat3 look = LookRotation(-u, Vec3::UnitY());
  const Vec2 target_px(0.5 * (k.width - 1) + jitter_px.x(), 0.5 * (k.height - 1) + jitter_px.y());
  const Vec3 d = k.Unproject(target_px).normalized();
  const Mat3 world_from_cam = look * Q::FromTwoVectors(Vec3::UnitZ(), d).inverse().toRotationMatrix();
  auto pose_at = [&](double s) { return Rigid3(world_from_cam, ct + s * u).Inverse(); };
  auto frac = [&](double s) { return ProjectedHeightFraction(k, pose_at(s), world_from_target, dims); };
  CameraPlacement out;
  double lo = 0.5 * dims.norm() + clearance;
  double s = lo;
  if (frac(lo) < fraction) {
    out.exact = false;
  } else {
    double hi = 2.0 * lo;
    for (int i = 0; i < 200 && frac(hi) > fraction; ++i) {
      lo = hi;
      hi *= 2.0;
    }
    for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
      const double mid = 0.5 * (lo + hi);
      (frac(mid) > fraction ? lo : hi) = mid;
    }
    s = 0.5 * (lo + hi);
  }
  out.cam_from_world = pose_at(s);
  out.center = ct + s * u;
  out.fraction = frac(s);
  return out;
}

struct Viewpoint {
  double az_deg, el_deg, fraction;
  Vec2 jitter;  // pixels
};

// Smooth trajectory of one sequence (sampler.h): t in [0, 1].
struct Trajectory {
  double az0, span, dir, el_c, el_amp, el_phase, f_c, f_amp, f_phase;
  double jx0, jy0, jx_amp, jy_amp, jx_phase, jy_phase;

  Viewpoint At(double t, const Intrinsics& k) const {
    Viewpoint v;
    v.az_deg = az0 + dir * span * (t - 0.5);
    v.el_deg = el_c + el_amp * std::sin(2.0 * kPi * t + el_phase);
    v.fraction = f_c + f_amp * std::sin(2.0 * kPi * t + f_phase);
    v.jitter = Vec2((jx0 + jx_amp * std::sin(kPi * t + jx_phase)) * k.width,
                    (jy0 + jy_amp * std::sin(kPi * t + jy_phase)) * k.height);
    return v;
  }
};

// Centre and amplitude of a sinusoid that stays inside `range`.
void CenteredSwing(Rng& rng, const Range& range, const Range& amplitude, double* center, double* amp) {
  const double half = 0.5 * (range.hi - range.lo);
  *amp = std::min(amplitude.Sample(rng), half);
  *center = rng.Uniform(range.lo + *amp, range.hi - *amp);
}

Trajectory SampleTrajectory(Rng& rng, const CameraOptions& c) {
  Trajectory t{};
  t.az0 = c.azimuth_deg.Sample(rng);
  t.span = c.sequence.azimuth_span_deg.Sample(rng);
  t.dir = rng.Bernoulli(0.5) ? 1.0 : -1.0;
  CenteredSwing(rng, c.elevation_deg, c.sequence.elevation_amplitude_deg, &t.el_c, &t.el_amp);
  t.el_phase = rng.Uniform(0.0, 2.0 * kPi);
  CenteredSwing(rng, c.height_fraction, c.sequence.height_fraction_amplitude, &t.f_c, &t.f_amp);
  t.f_phase = rng.Uniform(0.0, 2.0 * kPi);
  const double j = c.center_jitter;
  t.jx0 = rng.Uniform(-0.5 * j, 0.5 * j);
  t.jy0 = rng.Uniform(-0.5 * j, 0.5 * j);
  t.jx_amp = rng.Uniform(0.0, 0.5 * j);
  t.jy_amp = rng.Uniform(0.0, 0.5 * j);
  t.jx_phase = rng.Uniform(0.0, 2.0 * kPi);
  t.jy_phase = rng.Uniform(0.0, 2.0 * kPi);
  return t;
}

// ---------------------------------------------------------------- objects

// Fraction of the target's projected box covered by the occluder's projected
// box (0 if the occluder lies entirely behind the target); +inf if a corner of
// the occluder is within `near` of the camera plane.
double OcclusionFraction(const Intrinsics& k, const Rigid3& cam_from_world, const Rigid3& world_from_target,
                         const Vec3& target_dims, const Rigid3& world_from_occluder,
                         const Vec3& occluder_dims, double near) {
  auto project = [&](const Rigid3& world_from_box, const Vec3& dims, Box2* box, double* zmin, double* zmax) {
    const Keypoints3 kps = CuboidKeypoints(dims);
    *box = Box2{1e300, 1e300, -1e300, -1e300};
    *zmin = 1e300;
    *zmax = -1e300;
    for (int i = 1; i < kNumKeypoints; ++i) {
      const Vec3 p = cam_from_world * (world_from_box * kps[static_cast<size_t>(i)]);
      *zmin = std::min(*zmin, p.z());
      *zmax = std::max(*zmax, p.z());
      if (p.z() < near) return false;
      const Vec2 px = k.Project(p);
      box->x_min = std::min(box->x_min, px.x());
      box->x_max = std::max(box->x_max, px.x());
      box->y_min = std::min(box->y_min, px.y());
      box->y_max = std::max(box->y_max, px.y());
    }
    return true;
  };
  Box2 tb, ob;
  double tz0, tz1, oz0, oz1;
  if (!project(world_from_occluder, occluder_dims, &ob, &oz0, &oz1))
    return std::numeric_limits<double>::infinity();
  if (!project(world_from_target, target_dims, &tb, &tz0, &tz1)) return 0.0;
  if (oz0 >= tz1) return 0.0;
  const double w = std::min(tb.x_max, ob.x_max) - std::max(tb.x_min, ob.x_min);
  const double h = std::min(tb.y_max, ob.y_max) - std::max(tb.y_min, ob.y_min);
  if (w <= 0.0 || h <= 0.0) return 0.0;
  return (w * h) / std::max(tb.Width() * tb.Height(), 1e-12);
}

ObjectInstance PrimitiveDistractor(Rng& rng, const std::string& kind, double height) {
  ObjectInstance o;
  o.category = "distractor";
  o.attributes = OrderedJson::object();
  o.attributes["primitive"] = kind;
  Primitive p;
  p.material_index = 0;
  if (kind == "box") {
    p.type = Primitive::Type::kBox;
    p.half_extents = 0.5 * Vec3(height * rng.Uniform(0.4, 1.5), height, height * rng.Uniform(0.4, 1.5));
  } else if (kind == "cylinder") {
    p.type = Primitive::Type::kCylinder;
    p.radius = height * rng.Uniform(0.15, 0.6);
    p.half_height = 0.5 * height;
  } else if (kind == "sphere") {
    p.type = Primitive::Type::kSphere;
    p.radius = 0.5 * height;
  } else if (kind == "capsule") {
    p.type = Primitive::Type::kCapsule;
    p.radius = height * rng.Uniform(0.1, 0.3);
    p.half_height = 0.5 * height - p.radius;
  } else if (kind == "torus") {
    p.type = Primitive::Type::kTorus;  // lying flat on the ground
    p.minor_radius = 0.5 * height;
    p.radius = p.minor_radius * rng.Uniform(1.5, 4.0);
  } else {  // frustum (a cone when the top radius is 0)
    p.type = Primitive::Type::kFrustum;
    p.radius = height * rng.Uniform(0.2, 0.6);
    p.radius_top = rng.Bernoulli(0.3) ? 0.0 : p.radius * rng.Uniform(0.2, 1.0);
    p.half_height = 0.5 * height;
  }
  o.parts.push_back(p);
  CenterOnCuboid(&o);
  return o;
}

struct Placed {
  ObjectInstance object;
  std::vector<MaterialSlot> slots;
  std::uint64_t material_id = 0;  // stable id for the "materials" stream
};

bool ClearOfCameras(const Rigid3& pose, const Vec3& dims, const std::vector<Vec3>& cameras,
                    double clearance) {
  for (const Vec3& c : cameras) {
    if (PointInBox(pose, dims, c, clearance)) return false;
  }
  return true;
}

bool ClearOfObjects(const Rigid3& pose, const Vec3& dims, const std::vector<Placed>& placed) {
  for (const Placed& p : placed) {
    if (OrientedBoxesOverlap(pose, dims, p.object.world_from_object, p.object.dims, 0.002)) return false;
  }
  return true;
}

// True iff every camera sees the box in front, with its projected centre and at
// least 5 of its 8 projected corners inside the image (TargetOptions::in_view).
bool InView(const Intrinsics& k, const Rigid3& world_from_object, const Vec3& dims,
            const std::vector<CameraPlacement>& cameras) {
  const Keypoints3 kps = CuboidKeypoints(dims);
  for (const CameraPlacement& c : cameras) {
    int corners_inside = 0;
    for (int i = 0; i < kNumKeypoints; ++i) {
      const Vec3 p = c.cam_from_world * (world_from_object * kps[i]);
      if (!(p.z() > 0.0)) return false;
      const bool inside = k.Contains(k.Project(p));
      if (i == 0 && !inside) return false;
      if (i > 0 && inside) ++corners_inside;
    }
    if (corners_inside < 5) return false;
  }
  return true;
}

// ---------------------------------------------------------------- frame sections

// SampleFrameWithReport draws each section below from its own streams
// (sampler.h); the order and number of the draws within each stream are part
// of the sampled scenes, so a change here changes every frame.

// What every section of one frame reads.
struct FrameContext {
  const SceneSpec& spec;
  const CategoryInfo& info;
  Intrinsics k;
  Streams stream;
  std::uint64_t key;  // the frame index (orbit) or the sequence index (sequence)
};

// The targets in their cuboid frames, with their layout draws (one per target).
struct TargetDraws {
  std::vector<double> yaws, gaps, depths;
  std::vector<ObjectInstance> objects;
};

// Targets: count, yaws, gaps and depth offsets ("target_layout"), then the
// shape of each ("target_shape").
TargetDraws SampleTargets(const FrameContext& f, SampleReport& report) {
  const SceneSpec& spec = f.spec;
  TargetDraws t;
  Rng layout = f.stream("target_layout", f.key);
  const long long n_targets = UniformCount(layout, spec.targets.count);
  for (long long i = 0; i < n_targets; ++i) {
    t.yaws.push_back(spec.targets.yaw_deg.Sample(layout) * kDeg);
    t.gaps.push_back(spec.targets.gap.Sample(layout));
    t.depths.push_back(spec.targets.depth_offset.Sample(layout));
  }
  report.targets_requested = static_cast<int>(n_targets);
  for (long long i = 0; i < n_targets; ++i) {
    Rng rng = f.stream("target_shape", f.key, static_cast<std::uint64_t>(i));
    const ShapeValues values = SampleShape(f.info, spec.shape, rng);
    BuildResult built = BuildCategoryObject(spec.category, values, spec.assets.mesh);
    CPSIM_CHECK(built.ok(), "category model failed on checked parameters: " + built.message);
    t.objects.push_back(std::move(built.object));
  }
  return t;
}

// The cameras of a frame: this frame's, a reference one (the layout's view
// direction), the ones checked for occlusion and the centres to keep clear.
struct CameraSet {
  CameraPlacement camera, reference;
  std::vector<CameraPlacement> checked;
  std::vector<Vec3> keep_clear;
  double clearance = 0.0;  // camera.clearance, plus the largest step between checked cameras
};

// Orbit mode ("camera"): viewpoints drawn until one is exact, at most 16.
CameraSet SampleOrbitCamera(const FrameContext& f, const Rigid3& world_from_primary, const Vec3& primary_dims,
                            SampleReport& report) {
  const SceneSpec& spec = f.spec;
  const Intrinsics& k = f.k;
  Rng cam_rng = f.stream("camera", f.key);
  CameraSet c;
  c.clearance = spec.camera.clearance;
  Viewpoint v{};
  for (int attempt = 0; attempt < 16; ++attempt) {
    v.az_deg = spec.camera.azimuth_deg.Sample(cam_rng);
    v.el_deg = spec.camera.elevation_deg.Sample(cam_rng);
    v.fraction = spec.camera.height_fraction.Sample(cam_rng);
    v.jitter = Vec2(cam_rng.Uniform(-1.0, 1.0) * spec.camera.center_jitter * k.width,
                    cam_rng.Uniform(-1.0, 1.0) * spec.camera.center_jitter * k.height);
    c.camera = PlaceCamera(k, world_from_primary, primary_dims, v.az_deg, v.el_deg, v.fraction, v.jitter,
                           c.clearance);
    // With targets.in_view the primary target must be detectable too: a wide
    // object (bike, laptop) at a large height fraction can overflow the
    // portrait frame's width, so such a draw is redrawn.
    if (c.camera.exact && (!spec.targets.in_view || InView(k, world_from_primary, primary_dims, {c.camera})))
      break;
  }
  report.requested_height_fraction = v.fraction;
  c.reference = c.camera;
  c.keep_clear.push_back(c.camera.center);
  c.checked.push_back(c.camera);
  return c;
}

// Sequence mode ("camera": the trajectory): this frame's camera, the middle one
// as the reference, and up to kMaxCheckedCameras evenly spaced checked ones.
CameraSet SampleSequenceCameras(const FrameContext& f, long long frame_in_sequence,
                                const Rigid3& world_from_primary, const Vec3& primary_dims,
                                SampleReport& report) {
  const SceneSpec& spec = f.spec;
  const Intrinsics& k = f.k;
  const long long n_frames = spec.camera.sequence.frames;
  Rng cam_rng = f.stream("camera", f.key);
  CameraSet c;
  c.clearance = spec.camera.clearance;
  const Trajectory traj = SampleTrajectory(cam_rng, spec.camera);
  auto at = [&](double t) {
    const Viewpoint v = traj.At(t, k);
    return PlaceCamera(k, world_from_primary, primary_dims, v.az_deg, v.el_deg, v.fraction, v.jitter,
                       c.clearance);
  };
  const double t_frame = static_cast<double>(frame_in_sequence) / static_cast<double>(n_frames - 1);
  c.camera = at(t_frame);
  report.requested_height_fraction = traj.At(t_frame, k).fraction;
  c.reference = at(0.5);
  const int n_check = static_cast<int>(std::min<long long>(n_frames, kMaxCheckedCameras));
  for (int i = 0; i < n_check; ++i) c.checked.push_back(at(static_cast<double>(i) / (n_check - 1)));
  double step = 0.0;
  if (n_check < n_frames) {
    for (int i = 1; i < n_check; ++i)
      step = std::max(step, (c.checked[i].center - c.checked[i - 1].center).norm());
  }
  c.clearance += step;
  for (const CameraPlacement& p : c.checked) c.keep_clear.push_back(p.center);
  c.keep_clear.push_back(c.camera.center);
  return c;
}

// The primary target (already posed) and targets 1.. beside it, alternately
// right and left of the view direction; a target not clear of the cameras and
// the placed objects (or, with targets.in_view, not in view) is left out.
std::vector<Placed> PlaceTargets(const FrameContext& f, TargetDraws& targets, const CameraSet& cams,
                                 const Vec3& h, const Vec3& lateral, SampleReport& report) {
  const Vec3 primary_dims = targets.objects[0].dims;
  std::vector<Placed> placed;
  placed.push_back({targets.objects[0], f.info.material_slots, 0});
  double extent[2] = {HorizontalRadius(primary_dims), HorizontalRadius(primary_dims)};
  const auto n_targets = static_cast<long long>(targets.objects.size());
  for (long long i = 1; i < n_targets; ++i) {
    ObjectInstance& o = targets.objects[static_cast<size_t>(i)];
    const int side = i % 2 == 1 ? 0 : 1;
    const double r = HorizontalRadius(o.dims);
    const double offset = extent[side] + targets.gaps[static_cast<size_t>(i)] + r;
    const Vec3 p = (side == 0 ? 1.0 : -1.0) * offset * lateral + targets.depths[static_cast<size_t>(i)] * h;
    const Rigid3 pose = Upright(targets.yaws[static_cast<size_t>(i)], p.x(), p.z(), o.dims);
    if (!ClearOfCameras(pose, o.dims, cams.keep_clear, cams.clearance) ||
        !ClearOfObjects(pose, o.dims, placed))
      continue;
    if (f.spec.targets.in_view) {
      std::vector<CameraPlacement> views = cams.checked;
      views.push_back(cams.camera);
      if (!InView(f.k, pose, o.dims, views)) continue;
    }
    extent[side] = offset + r;
    o.world_from_object = pose;
    placed.push_back({o, f.info.material_slots, static_cast<std::uint64_t>(i)});
  }
  report.targets_placed = static_cast<int>(placed.size());
  return placed;
}

// Distractor j in its cuboid frame ("distractor_shape"): a model of another
// category scaled to the drawn height, or a plain primitive.
Placed SampleDistractor(const FrameContext& f, long long j, const Vec3& primary_dims) {
  const SceneSpec& spec = f.spec;
  const DistractorOptions& dopt = spec.distractors;
  Rng shape_rng = f.stream("distractor_shape", f.key, static_cast<std::uint64_t>(j));
  const double height = dopt.height_fraction.Sample(shape_rng) * primary_dims.y();
  const bool as_category = !dopt.categories.empty() && shape_rng.Uniform() < dopt.category_probability;
  Placed d;
  d.material_id = 1000 + static_cast<std::uint64_t>(j);
  if (as_category) {
    const std::string& cat = PickUniform(shape_rng, dopt.categories);
    const CategoryInfo& dinfo = GetCategory(cat);
    const ShapeValues values = SampleShape(dinfo, {}, shape_rng);
    const auto mesh_it = spec.assets.distractor_meshes.find(cat);
    BuildResult built = BuildCategoryObject(
        cat, values, mesh_it == spec.assets.distractor_meshes.end() ? nullptr : mesh_it->second);
    CPSIM_CHECK(built.ok(), "distractor model failed: " + built.message);
    d.object = std::move(built.object);
    const double scale = height / d.object.dims.y();
    ScaleParts(scale, &d.object.parts);
    CenterOnCuboid(&d.object);
    d.object.attributes["scale"] = scale;
    d.slots = dinfo.material_slots;
  } else {
    d.object = PrimitiveDistractor(shape_rng, PickUniform(shape_rng, dopt.primitives), height);
    d.slots = {MaterialSlot{"surface", MaterialStyle::kRandom}};
  }
  d.object.is_target = false;
  return d;
}

// Placement attempts for distractor j ("distractor_layout"): in front of the
// primary target (an occluder) or around it, until one is clear of the placed
// objects and the cameras and hides at most max_occlusion of the primary
// target from every checked camera. False (d unchanged) after `attempts`.
bool PlaceDistractor(const FrameContext& f, long long j, const CameraSet& cams,
                     const Rigid3& world_from_primary, const Vec3& lateral, const std::vector<Placed>& placed,
                     Placed* d) {
  const DistractorOptions& dopt = f.spec.distractors;
  const Vec3 primary_dims = placed[0].object.dims;  // placed[0]: the primary target
  const Vec3 ct = world_from_primary.translation;
  const Vec3 ref_h(cams.reference.center.x(), 0.0, cams.reference.center.z());
  const double r_target = HorizontalRadius(primary_dims);
  const Vec3 dims = d->object.dims;
  const double r_d = HorizontalRadius(dims);
  Rng place_rng = f.stream("distractor_layout", f.key, static_cast<std::uint64_t>(j));
  for (int attempt = 0; attempt < dopt.attempts; ++attempt) {
    const bool occluder = place_rng.Uniform() < dopt.occluder_probability;
    const double yaw = place_rng.Uniform(0.0, 2.0 * kPi);
    Vec3 p;
    if (occluder) {
      const double alpha = place_rng.Uniform(0.3, 0.7);
      const double side = place_rng.Uniform(-1.0, 1.0) * (r_target + r_d);
      p = Vec3(ct.x(), 0.0, ct.z()) + alpha * (ref_h - Vec3(ct.x(), 0.0, ct.z())) + side * lateral;
    } else {
      const double dist = r_target + r_d + dopt.around_distance.Sample(place_rng);
      const double ang = place_rng.Uniform(0.0, 2.0 * kPi);
      p = Vec3(ct.x() + dist * std::cos(ang), 0.0, ct.z() + dist * std::sin(ang));
    }
    const Rigid3 pose = Upright(yaw, p.x(), p.z(), dims);
    if (!ClearOfObjects(pose, dims, placed) || !ClearOfCameras(pose, dims, cams.keep_clear, cams.clearance))
      continue;
    bool visible_enough = true;
    for (const CameraPlacement& c : cams.checked) {
      if (OcclusionFraction(f.k, c.cam_from_world, world_from_primary, primary_dims, pose, dims,
                            cams.clearance) > dopt.max_occlusion) {
        visible_enough = false;
        break;
      }
    }
    if (!visible_enough) continue;
    d->object.world_from_object = pose;
    return true;
  }
  return false;
}

// Distractors ("distractor_count", then each one's shape and layout streams),
// appended to `placed` after the targets.
void SampleDistractors(const FrameContext& f, const CameraSet& cams, const Rigid3& world_from_primary,
                       const Vec3& lateral, std::vector<Placed>* placed, SampleReport& report) {
  Rng count_rng = f.stream("distractor_count", f.key);
  const long long n_distractors = UniformCount(count_rng, f.spec.distractors.count);
  report.distractors_requested = static_cast<int>(n_distractors);
  const Vec3 primary_dims = (*placed)[0].object.dims;  // the primary target's
  for (long long j = 0; j < n_distractors; ++j) {
    Placed d = SampleDistractor(f, j, primary_dims);
    if (PlaceDistractor(f, j, cams, world_from_primary, lateral, *placed, &d))
      placed->push_back(std::move(d));
  }
  report.distractors_placed = static_cast<int>(placed->size()) - report.targets_placed;
}

// The placed objects into the scene: one material per slot ("materials"),
// part material indices into scene.materials, instance ids 1.. in order.
void AddObjects(const FrameContext& f, std::vector<Placed>& placed, SceneInstance& scene) {
  for (std::size_t i = 0; i < placed.size(); ++i) {
    Placed& p = placed[i];
    const int offset = static_cast<int>(scene.materials.size());
    for (std::size_t s = 0; s < p.slots.size(); ++s) {
      Rng rng = f.stream("materials", f.key, p.material_id, static_cast<std::uint64_t>(s));
      scene.materials.push_back(StyledMaterial(rng, f.spec, p.slots[s].style));
    }
    for (Primitive& part : p.object.parts) {
      CPSIM_CHECK(part.material_index >= 0 && part.material_index < static_cast<int>(p.slots.size()),
                  "part material slot out of range");
      part.material_index += offset;
    }
    p.object.instance_id = static_cast<int>(i) + 1;
    p.object.supporting_plane = scene.ground_plane;
    scene.objects.push_back(std::move(p.object));
  }
}

// The ground quad under the primary target ("background" 0: its material).
void AddGround(const FrameContext& f, const Vec3& ct, SceneInstance& scene) {
  const SceneSpec& spec = f.spec;
  Rng rng = f.stream("background", f.key, 0);
  Primitive g;
  g.type = Primitive::Type::kQuad;
  g.object_from_primitive = Rigid3(Q::Identity(), Vec3(ct.x(), 0.0, ct.z()));
  g.half_extents = Vec3(spec.ground.half_size, 0.0, spec.ground.half_size);
  g.material_index = static_cast<int>(scene.materials.size());
  scene.materials.push_back(RandomMaterial(rng, spec, spec.ground.material));
  scene.background.push_back(g);
}

// The backdrop quad behind the objects and the kept-clear cameras, facing the
// camera side ("background" 1: its distance, then its material).
void AddBackdrop(const FrameContext& f, const CameraSet& cams, const Vec3& ct, const Vec3& h,
                 const Vec3& lateral, SceneInstance& scene) {
  const SceneSpec& spec = f.spec;
  Rng rng = f.stream("background", f.key, 1);
  double behind = 0.0;  // farthest object extent behind the target (along -h)
  for (const ObjectInstance& o : scene.objects) {
    behind = std::max(behind, -(o.world_from_object.translation - ct).dot(h) + HorizontalRadius(o.dims));
  }
  double dist = behind + spec.backdrop.distance.Sample(rng);
  for (const Vec3& c : cams.keep_clear) dist = std::max(dist, -(c - ct).dot(h) + cams.clearance + 0.05);
  Mat3 r;
  r.col(0) = lateral;
  r.col(1) = h;  // the quad's normal faces the camera side
  r.col(2) = lateral.cross(h);
  Primitive b;
  b.type = Primitive::Type::kQuad;
  b.object_from_primitive = Rigid3(r, Vec3(ct.x(), 0.5 * spec.backdrop.height, ct.z()) - dist * h);
  b.half_extents = Vec3(spec.backdrop.half_width, 0.0, 0.5 * spec.backdrop.height);
  b.material_index = static_cast<int>(scene.materials.size());
  scene.materials.push_back(RandomMaterial(rng, spec, spec.backdrop.material));
  scene.background.push_back(b);
}

// True iff `p` lies within 1 cm of an object's cuboid.
bool InsideAnObject(const std::vector<ObjectInstance>& objects, const Vec3& p) {
  for (const ObjectInstance& o : objects) {
    if (PointInBox(o.world_from_object, o.dims, p, 0.01)) return true;
  }
  return false;
}

// One light from the "lights" stream (type, direction, tint, distance, sizes),
// aimed at the primary target's centre `ct`; `e`: its irradiance there;
// view_az: the azimuth of the camera side. Pushed outwards out of the objects.
Light DrawLight(Rng& rng, const LightOptions& lo, double view_az, double e, const Vec3& ct,
                const std::vector<ObjectInstance>& objects) {
  Light l;
  const std::string type = PickWeighted(rng, lo.types);
  const double el = lo.elevation_deg.Sample(rng) * kDeg;
  const double az = view_az + lo.azimuth_deg.Sample(rng) * kDeg;
  const Vec3 to_light(std::cos(el) * std::cos(az), std::sin(el), std::cos(el) * std::sin(az));
  Vec3 tint(1.0 + rng.Uniform(-lo.color_jitter, lo.color_jitter),
            1.0 + rng.Uniform(-lo.color_jitter, lo.color_jitter),
            1.0 + rng.Uniform(-lo.color_jitter, lo.color_jitter));
  tint /= tint.mean();
  double dist = lo.distance.Sample(rng);
  const double angular = lo.angular_radius_deg.Sample(rng) * kDeg;
  const double point_radius = lo.point_radius.Sample(rng);
  const double side = lo.area_size.Sample(rng);
  for (int push = 0; push < 8 && InsideAnObject(objects, ct + dist * to_light); ++push) dist *= 1.5;
  if (type == "directional") {
    l.type = Light::Type::kDirectional;
    l.direction = -to_light;
    l.radiance = e * tint;
    l.angular_radius = angular;
  } else if (type == "point") {
    l.type = Light::Type::kPoint;
    l.position = ct + dist * to_light;
    l.radius = point_radius;
    l.radiance = e * dist * dist * tint;  // I = E d^2 at the target
  } else {
    l.type = Light::Type::kArea;
    const Vec3 n = -to_light;  // emitting toward the target
    const Vec3 cross_y = n.cross(Vec3::UnitY());
    const Vec3 a = cross_y.norm() > 1e-6 ? Vec3(cross_y.normalized()) : Vec3(Vec3::UnitX());
    const Vec3 b = a.cross(n);
    // Emission side is edge_u x edge_v: choose the order that points along n.
    l.edge_u = side * a;
    l.edge_v = side * b;
    if (l.edge_u.cross(l.edge_v).dot(n) < 0.0) std::swap(l.edge_u, l.edge_v);
    l.position = ct + dist * to_light - 0.5 * (l.edge_u + l.edge_v);
    l.radiance = e * dist * dist / (side * side) * tint;  // E ~ L A / d^2 for a small source
  }
  return l;
}

// The lights ("lights": count, total irradiance, relative weights, then each
// light), azimuths relative to the camera side `h` of the target.
void AddLights(const FrameContext& f, const Vec3& ct, const Vec3& h, SceneInstance& scene) {
  const LightOptions& lo = f.spec.lights;
  Rng rng = f.stream("lights", f.key);
  const long long n_lights = UniformCount(rng, lo.count);
  const double total = lo.irradiance.Sample(rng);
  std::vector<double> weights;
  double wsum = 0.0;
  for (long long i = 0; i < n_lights; ++i) {
    weights.push_back(i == 0 ? 1.0 : rng.Uniform(0.25, 0.6));
    wsum += weights.back();
  }
  const double view_az = std::atan2(h.z(), h.x());
  for (long long i = 0; i < n_lights; ++i) {
    const double e = total * weights[static_cast<size_t>(i)] / wsum;
    scene.lights.push_back(DrawLight(rng, lo, view_az, e, ct, scene.objects));
  }
}

// The environment ("environment"): a map with map_probability, else a uniform colour.
void SampleEnvironment(const FrameContext& f, Environment& env) {
  const SceneSpec& spec = f.spec;
  const EnvironmentOptions& eo = spec.environment;
  Rng rng = f.stream("environment", f.key);
  const bool map = !eo.maps.empty() && rng.Uniform() < eo.map_probability;
  env.visible = eo.visible;
  if (map) {
    env.type = Environment::Type::kMap;
    const std::string& ref = PickUniform(rng, eo.maps);
    env.map = spec.assets.environments.at(ref);
    env.rotation_y = rng.Uniform(0.0, 2.0 * kPi);
    env.color = Vec3::Constant(eo.map_intensity.Sample(rng));
  } else {
    env.type = Environment::Type::kUniform;
    const double v = eo.color_value.Sample(rng);
    Vec3 tint(1.0 + rng.Uniform(-eo.color_jitter, eo.color_jitter),
              1.0 + rng.Uniform(-eo.color_jitter, eo.color_jitter),
              1.0 + rng.Uniform(-eo.color_jitter, eo.color_jitter));
    env.color = v * tint / tint.mean();
  }
}

// The render settings, with this frame's noise and blur ("render", keyed by the frame index).
void SampleRenderSettings(const SceneSpec& spec, const Streams& stream, long long frame_index,
                          RenderSettings& s) {
  const SceneRenderOptions& ro = spec.render;
  Rng rng = stream("render", static_cast<std::uint64_t>(frame_index));
  s.samples_per_pixel = ro.samples_per_pixel;
  s.shadows = ro.shadows;
  s.light_samples = ro.light_samples;
  s.ambient_occlusion = ro.ambient_occlusion;
  s.exposure = ro.exposure;
  s.noise_sigma = ro.noise_sigma.Sample(rng);
  s.blur_sigma = ro.blur_sigma.Sample(rng);
  s.write_normals = ro.normals;
}

}  // namespace

double ProjectedHeightFraction(const Intrinsics& k, const Rigid3& cam_from_world,
                               const Rigid3& world_from_box, const Vec3& dims) {
  const Keypoints3 kps = CuboidKeypoints(dims);
  double vmin = 1e300, vmax = -1e300;
  for (int i = 1; i < kNumKeypoints; ++i) {
    const Vec3 p = cam_from_world * (world_from_box * kps[static_cast<size_t>(i)]);
    if (!(p.z() > 1e-3)) return std::numeric_limits<double>::infinity();
    const double v = k.fy * p.y() / p.z() + k.cy;
    vmin = std::min(vmin, v);
    vmax = std::max(vmax, v);
  }
  return (vmax - vmin) / k.height;
}

Vec2 ViewpointDegrees(const Rigid3& cam_from_world, const Rigid3& world_from_box) {
  const Vec3 c = world_from_box.Inverse() * cam_from_world.Inverse().translation;
  return Vec2(std::atan2(c.z(), c.x()) / kDeg, std::atan2(c.y(), std::hypot(c.x(), c.z())) / kDeg);
}

namespace {
OrderedJson ToJsonTexture(const Texture& t) {
  OrderedJson j;
  j["type"] = static_cast<int>(t.type);
  j["color_a"] = ToJson(t.color_a);
  j["color_b"] = ToJson(t.color_b);
  j["scale"] = t.scale;
  j["axis"] = ToJson(t.axis);
  j["band"] = {t.band_low, t.band_high};
  j["noise_seed"] = t.noise_seed;
  j["image"] = t.image ? OrderedJson{t.image->width, t.image->height} : OrderedJson();
  return j;
}
OrderedJson ToJsonPrimitive(const Primitive& p) {
  OrderedJson j;
  j["type"] = static_cast<int>(p.type);
  j["pose"] = ToJson(p.object_from_primitive);
  j["half_extents"] = ToJson(p.half_extents);
  j["radius"] = p.radius;
  j["radius_top"] = p.radius_top;
  j["minor_radius"] = p.minor_radius;
  j["half_height"] = p.half_height;
  j["mesh_triangles"] = p.mesh ? p.mesh->triangles.size() : 0;
  j["mesh_scale"] = ToJson(p.mesh_scale);
  j["material_index"] = p.material_index;
  return j;
}
}  // namespace

OrderedJson SceneInstanceToJson(const SceneInstance& s) {
  OrderedJson j;
  j["scene_name"] = s.scene_name;
  j["category"] = s.category;
  j["seed"] = s.seed;
  j["frame_index"] = s.frame_index;
  j["sequence_index"] = s.sequence_index;
  j["intrinsics"] = {s.intrinsics.fx, s.intrinsics.fy,    s.intrinsics.cx,
                     s.intrinsics.cy, s.intrinsics.width, s.intrinsics.height};
  j["cam_from_world"] = ToJson(s.cam_from_world);
  OrderedJson mats = OrderedJson::array();
  for (const Material& m : s.materials) {
    mats.push_back({{"albedo", ToJson(m.albedo)},
                    {"texture", ToJsonTexture(m.texture)},
                    {"specular", m.specular},
                    {"shininess", m.shininess}});
  }
  j["materials"] = mats;
  OrderedJson objs = OrderedJson::array();
  for (const ObjectInstance& o : s.objects) {
    OrderedJson oj;
    oj["category"] = o.category;
    oj["instance_id"] = o.instance_id;
    oj["is_target"] = o.is_target;
    oj["symmetry"] = {o.symmetry.TypeName(), o.symmetry.order, o.symmetry.training_rotations};
    oj["world_from_object"] = ToJson(o.world_from_object);
    oj["dims"] = ToJson(o.dims);
    oj["supporting_plane"] = {ToJson(o.supporting_plane.point), ToJson(o.supporting_plane.normal)};
    oj["attributes"] = o.attributes;
    OrderedJson parts = OrderedJson::array();
    for (const Primitive& p : o.parts) parts.push_back(ToJsonPrimitive(p));
    oj["parts"] = parts;
    objs.push_back(oj);
  }
  j["objects"] = objs;
  OrderedJson bg = OrderedJson::array();
  for (const Primitive& p : s.background) bg.push_back(ToJsonPrimitive(p));
  j["background"] = bg;
  j["ground_plane"] = {ToJson(s.ground_plane.point), ToJson(s.ground_plane.normal)};
  OrderedJson lights = OrderedJson::array();
  for (const Light& l : s.lights) {
    lights.push_back({{"type", static_cast<int>(l.type)},
                      {"radiance", ToJson(l.radiance)},
                      {"direction", ToJson(l.direction)},
                      {"angular_radius", l.angular_radius},
                      {"position", ToJson(l.position)},
                      {"radius", l.radius},
                      {"edge_u", ToJson(l.edge_u)},
                      {"edge_v", ToJson(l.edge_v)}});
  }
  j["lights"] = lights;
  j["environment"] = {
      {"type", static_cast<int>(s.environment.type)},
      {"color", ToJson(s.environment.color)},
      {"map",
       s.environment.map ? OrderedJson{s.environment.map->width, s.environment.map->height} : OrderedJson()},
      {"rotation_y", s.environment.rotation_y},
      {"visible", s.environment.visible}};
  const RenderSettings& r = s.settings;
  j["settings"] = {{"samples_per_pixel", r.samples_per_pixel},
                   {"shadows", r.shadows},
                   {"light_samples", r.light_samples},
                   {"ambient_occlusion", r.ambient_occlusion},
                   {"exposure", r.exposure},
                   {"noise_sigma", r.noise_sigma},
                   {"blur_sigma", r.blur_sigma},
                   {"write_normals", r.write_normals}};
  return j;
}

SceneInstance SampleFrame(const SceneSpec& spec, std::uint64_t seed, long long frame_index) {
  return SampleFrameWithReport(spec, seed, frame_index).scene;
}

SampledFrame SampleFrameWithReport(const SceneSpec& spec, std::uint64_t seed, long long frame_index) {
  if (frame_index < 0) {
    throw InputError(spec.source, "frame " + std::to_string(frame_index), "expected a frame index >= 0");
  }
  spec.Check();
  SampledFrame result;
  SampleReport& report = result.report;
  SceneInstance& scene = result.scene;
  const bool sequence = spec.camera.mode == CameraOptions::Mode::kSequence;
  const long long n_frames = spec.camera.sequence.frames;
  const auto key = static_cast<std::uint64_t>(sequence ? frame_index / n_frames : frame_index);
  const long long frame_in_sequence = sequence ? frame_index % n_frames : 0;
  const FrameContext f{spec, GetCategory(spec.category), spec.image.ToIntrinsics(),
                       Streams{seed, HashString(spec.category)}, key};

  scene.scene_name = spec.name;
  scene.category = spec.category;
  scene.seed = seed;
  scene.frame_index = frame_index;
  scene.sequence_index = sequence ? static_cast<long long>(key) : -1;
  scene.intrinsics = f.k;
  scene.ground_plane = Plane{Vec3::Zero(), Vec3::UnitY()};

  // ---- Targets: count, yaws, gaps, depth offsets; shapes.
  TargetDraws targets = SampleTargets(f, report);
  const Rigid3 world_from_primary = Upright(targets.yaws[0], 0.0, 0.0, targets.objects[0].dims);
  targets.objects[0].world_from_object = world_from_primary;
  const Vec3 primary_dims = targets.objects[0].dims;
  const Vec3 ct = world_from_primary.translation;

  // ---- Cameras: this frame's, a reference one (layout), the ones to keep clear.
  const CameraSet cams =
      sequence ? SampleSequenceCameras(f, frame_in_sequence, world_from_primary, primary_dims, report)
               : SampleOrbitCamera(f, world_from_primary, primary_dims, report);
  scene.cam_from_world = cams.camera.cam_from_world;
  report.camera_exact = cams.camera.exact;
  report.height_fraction = cams.camera.fraction;
  const Vec2 viewpoint = ViewpointDegrees(cams.camera.cam_from_world, world_from_primary);
  report.azimuth_deg = viewpoint.x();
  report.elevation_deg = viewpoint.y();

  // Horizontal view direction (target -> reference camera) and the lateral axis.
  Vec3 h = cams.reference.center - ct;
  h.y() = 0.0;
  h = h.norm() > 1e-9 ? Vec3(h.normalized()) : Vec3(Vec3::UnitZ());
  const Vec3 lateral(h.z(), 0.0, -h.x());

  // ---- Place the secondary targets beside the primary one.
  std::vector<Placed> placed = PlaceTargets(f, targets, cams, h, lateral, report);
  // ---- Distractors.
  SampleDistractors(f, cams, world_from_primary, lateral, &placed, report);
  // ---- Materials and instance ids.
  AddObjects(f, placed, scene);
  // ---- Background: ground quad and backdrop.
  if (spec.ground.enabled) AddGround(f, ct, scene);
  if (spec.backdrop.enabled) AddBackdrop(f, cams, ct, h, lateral, scene);
  // ---- Lights (azimuths relative to the camera side of the target).
  AddLights(f, ct, h, scene);
  // ---- Environment.
  SampleEnvironment(f, scene.environment);
  // ---- Render settings (noise and blur per frame).
  SampleRenderSettings(spec, f.stream, frame_index, scene.settings);
  return result;
}

}  // namespace cpsim::sim
