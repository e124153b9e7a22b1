#include "pipeline/core/annotation.h"

#include <cmath>

#include "pipeline/core/checksum.h"
#include "pipeline/core/cuboid.h"
#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/text.h"

namespace cpsim {

std::string Symmetry::TypeName() const {
  switch (type) {
    case Type::kNone:
      return "none";
    case Type::kContinuousY:
      return "continuous_y";
    case Type::kDiscreteY:
      return "discrete_y";
  }
  return "none";
}

Symmetry::Type Symmetry::ParseType(const std::string& name, const JsonPath& at) {
  if (name == "none") return Type::kNone;
  if (name == "continuous_y") return Type::kContinuousY;
  if (name == "discrete_y") return Type::kDiscreteY;
  at.Fail("one of none, continuous_y, discrete_y, got '" + name + "'");
}

std::vector<const ObjectAnnotation*> FrameAnnotation::Targets() const {
  std::vector<const ObjectAnnotation*> out;
  for (const auto& o : objects) {
    if (o.is_target) out.push_back(&o);
  }
  return out;
}

namespace {

// Plausibility bounds of the reader (docs/formats.md, "Bounds and consistency"):
// far beyond any real scene, low enough that products and squares of these
// values (volumes, squared distances) stay finite downstream.
constexpr double kMaxMetres = 1e6;      // |coordinate| of any 3D point or translation, metres
constexpr double kMaxObjectSize = 1e3;  // largest cuboid side, metres
constexpr double kMaxPixels = 1e15;     // |coordinate| of a 2D keypoint or box, pixels
// Relative tolerance of the consistency checks between redundant fields.
constexpr double kConsistencyTolerance = 1e-4;

// Messages print numbers with 9 significant digits (every float).
std::string Num(double x) { return FormatNumber(x, 9); }

void CheckMagnitude(const Vec3& v, double bound, const JsonPath& at, const char* what) {
  if (!(v.cwiseAbs().maxCoeff() <= bound))
    at.Fail(std::string(what) + " with coordinates within +-" + Num(bound));
}

template <typename Array>
void CheckMagnitudes(const Array& pts, double bound, const JsonPath& at, const char* what) {
  for (size_t i = 0; i < pts.size(); ++i) {
    if (!(pts[i].cwiseAbs().maxCoeff() <= bound))
      at[i].Fail(std::string(what) + " with coordinates within +-" + Num(bound));
  }
}

OrderedJson BoxToJson(const Box2& b) { return OrderedJson::array({b.x_min, b.y_min, b.x_max, b.y_max}); }

Box2 BoxFromJson(const Json& v, const JsonPath& at) {
  const auto x = GetNumbers(v, at, 4);
  Box2 b{x[0], x[1], x[2], x[3]};
  if (b.x_max < b.x_min || b.y_max < b.y_min) at.Fail("a box [x_min, y_min, x_max, y_max] with min <= max");
  for (double v : x) {
    if (!(std::abs(v) <= kMaxPixels))
      at.Fail("a box with coordinates within +-" + Num(kMaxPixels) + " pixels");
  }
  return b;
}

OrderedJson PlaneToJson(const Plane& p) {
  OrderedJson j;
  j["point"] = ToJson(p.point);
  j["normal"] = ToJson(p.normal);
  return j;
}

Plane PlaneFromJson(const Json& v, const JsonPath& at) {
  CheckKeys(v, {"point", "normal"}, at);
  Plane p;
  p.point = GetVec3(Member(v, "point", at), at / "point");
  p.normal = GetVec3(Member(v, "normal", at), at / "normal");
  if (std::abs(p.normal.norm() - 1.0) > 1e-6) (at / "normal").Fail("a unit normal");
  CheckMagnitude(p.point, kMaxMetres, at / "point", "a point (metres)");
  return p;
}

OrderedJson FlagsToJson(const std::array<KeypointFlags, kNumKeypoints>& flags) {
  OrderedJson j;
  OrderedJson in_image = OrderedJson::array(), occluded = OrderedJson::array(),
              self_occluded = OrderedJson::array(), supported = OrderedJson::array();
  for (const auto& f : flags) {
    in_image.push_back(f.in_image);
    occluded.push_back(f.occluded);
    self_occluded.push_back(f.self_occluded);
    supported.push_back(f.supported);
  }
  j["in_image"] = in_image;
  j["occluded"] = occluded;
  j["self_occluded"] = self_occluded;
  j["supported"] = supported;
  return j;
}

std::array<KeypointFlags, kNumKeypoints> FlagsFromJson(const Json& v, const JsonPath& at) {
  CheckKeys(v, {"in_image", "occluded", "self_occluded", "supported"}, at);
  std::array<KeypointFlags, kNumKeypoints> flags{};
  auto read = [&](const char* key, bool KeypointFlags::*field) {
    const Json& a = Member(v, key, at);
    const JsonPath p = at / key;
    if (!a.is_array() || a.size() != kNumKeypoints) p.Fail("a list of 9 booleans");
    for (int i = 0; i < kNumKeypoints; ++i) flags[i].*field = GetBool(a[i], p[i]);
  };
  read("in_image", &KeypointFlags::in_image);
  read("occluded", &KeypointFlags::occluded);
  read("self_occluded", &KeypointFlags::self_occluded);
  read("supported", &KeypointFlags::supported);
  return flags;
}

OrderedJson ObjectToJson(const ObjectAnnotation& o) {
  OrderedJson j;
  j["category"] = o.category;
  j["instance_id"] = o.instance_id;
  j["is_target"] = o.is_target;
  j["symmetry"] = {{"type", o.symmetry.TypeName()},
                   {"order", o.symmetry.order},
                   {"training_rotations", o.symmetry.training_rotations}};
  j["cam_from_object"] = ToJson(o.cam_from_object);
  j["dims"] = ToJson(o.dims);
  j["relative_dims"] = ToJson(o.relative_dims);
  j["keypoints_3d"] = ToJson(o.keypoints_3d);
  j["keypoints_2d"] = ToJson(o.keypoints_2d);
  j["keypoint_flags"] = FlagsToJson(o.keypoint_flags);
  j["visible_fraction"] = o.visible_fraction;
  j["truncation_fraction"] = o.truncation_fraction;
  j["visibility_exact"] = o.visibility_exact;
  j["visible_pixels"] = o.visible_pixels;
  j["bbox_modal"] = BoxToJson(o.bbox_modal);
  j["bbox_amodal"] = BoxToJson(o.bbox_amodal);
  j["bbox_centerpose"] = BoxToJson(o.bbox_centerpose);
  j["supporting_plane"] = PlaneToJson(o.supporting_plane);
  j["attributes"] = o.attributes;
  return j;
}

Symmetry SymmetryFromJson(const Json& s, const JsonPath& sp) {
  CheckKeys(s, {"type", "order", "training_rotations"}, sp);
  Symmetry out;
  out.type = Symmetry::ParseType(GetString(Member(s, "type", sp), sp / "type"), sp / "type");
  out.order = static_cast<int>(GetInt(Member(s, "order", sp), sp / "order", 1, 100000));
  out.training_rotations =
      static_cast<int>(GetInt(Member(s, "training_rotations", sp), sp / "training_rotations", 1, 1000));
  return out;
}

// dims (metres, positive, at most kMaxObjectSize) and relative_dims (consistent with them).
void ReadDims(const Json& v, const JsonPath& at, ObjectAnnotation* o) {
  o->dims = GetVec3(Member(v, "dims", at), at / "dims");
  if (!(o->dims.minCoeff() > 0.0)) (at / "dims").Fail("positive dims (x, y, z) in metres");
  if (!(o->dims.maxCoeff() <= kMaxObjectSize)) {
    (at / "dims")
        .Fail("dims (x, y, z) of at most " + Num(kMaxObjectSize) + " m, got [" + Num(o->dims.x()) + ", " +
              Num(o->dims.y()) + ", " + Num(o->dims.z()) + "]");
  }
  o->relative_dims = GetVec3(Member(v, "relative_dims", at), at / "relative_dims");
  if (!(o->relative_dims.minCoeff() > 0.0)) (at / "relative_dims").Fail("positive relative dims");
  const Vec3 r = RelativeDims(o->dims);
  if (!((o->relative_dims - r).cwiseAbs().maxCoeff() <= kConsistencyTolerance * r.cwiseAbs().maxCoeff())) {
    (at / "relative_dims")
        .Fail("relative dims (x/y, 1, z/y) of 'dims', i.e. [" + Num(r.x()) + ", 1, " + Num(r.z()) + "]");
  }
}

// keypoints_3d (the cuboid of cam_from_object and dims) and keypoints_2d (their
// projections where in front of the camera).
void ReadKeypoints(const Json& v, const JsonPath& at, const Intrinsics& intrinsics, ObjectAnnotation* o) {
  o->keypoints_3d = GetKeypoints3(Member(v, "keypoints_3d", at), at / "keypoints_3d");
  {
    // keypoints_3d must be the cuboid of (cam_from_object, dims) in Objectron order.
    const Keypoints3 expected = TransformKeypoints(o->cam_from_object, CuboidKeypoints(o->dims));
    const double tol =
        kConsistencyTolerance * (o->dims.norm() + o->cam_from_object.translation.norm()) + 1e-9;
    for (int i = 0; i < kNumKeypoints; ++i) {
      if (!((o->keypoints_3d[i] - expected[i]).norm() <= tol)) {
        ((at / "keypoints_3d")[static_cast<size_t>(i)])
            .Fail("keypoint " + std::to_string(i) +
                  " of the cuboid given by 'cam_from_object' and 'dims' (Objectron order, camera frame), "
                  "i.e. [" +
                  Num(expected[i].x()) + ", " + Num(expected[i].y()) + ", " + Num(expected[i].z()) + "]");
      }
    }
  }
  o->keypoints_2d = GetKeypoints2(Member(v, "keypoints_2d", at), at / "keypoints_2d");
  CheckMagnitudes(o->keypoints_2d, kMaxPixels, at / "keypoints_2d", "a keypoint (pixels)");
  for (int i = 0; i < kNumKeypoints; ++i) {
    // In front of the camera the 2D keypoint is the projection of the 3D one.
    const Vec3& p = o->keypoints_3d[static_cast<size_t>(i)];
    if (!(p.z() > 1e-6)) continue;
    const Vec2 expected = intrinsics.Project(p);
    if (!((o->keypoints_2d[i] - expected).norm() <= kConsistencyTolerance * (1.0 + expected.norm()))) {
      ((at / "keypoints_2d")[static_cast<size_t>(i)])
          .Fail("the projection of keypoints_3d[" + std::to_string(i) +
                "] with the frame's intrinsics, i.e. [" + Num(expected.x()) + ", " + Num(expected.y()) + "]");
    }
  }
}

ObjectAnnotation ObjectFromJson(const Json& v, const JsonPath& at, const Intrinsics& intrinsics) {
  CheckKeys(v,
            {"category", "instance_id", "is_target", "symmetry", "cam_from_object", "dims", "relative_dims",
             "keypoints_3d", "keypoints_2d", "keypoint_flags", "visible_fraction", "truncation_fraction",
             "visibility_exact", "visible_pixels", "bbox_modal", "bbox_amodal", "bbox_centerpose",
             "supporting_plane", "attributes"},
            at);
  ObjectAnnotation o;
  o.category = GetString(Member(v, "category", at), at / "category");
  if (o.category.empty()) (at / "category").Fail("a non-empty category name");
  o.instance_id = static_cast<int>(GetInt(Member(v, "instance_id", at), at / "instance_id", 1, 1 << 24));
  o.is_target = GetBool(Member(v, "is_target", at), at / "is_target");
  o.symmetry = SymmetryFromJson(Member(v, "symmetry", at), at / "symmetry");
  o.cam_from_object = GetRigid3(Member(v, "cam_from_object", at), at / "cam_from_object");
  CheckMagnitude(o.cam_from_object.translation, kMaxMetres, at / "cam_from_object" / "translation",
                 "a translation (metres)");
  ReadDims(v, at, &o);
  ReadKeypoints(v, at, intrinsics, &o);
  o.keypoint_flags = FlagsFromJson(Member(v, "keypoint_flags", at), at / "keypoint_flags");
  o.visible_fraction = GetNumber(Member(v, "visible_fraction", at), at / "visible_fraction", 0.0, 1.0);
  o.truncation_fraction =
      GetNumber(Member(v, "truncation_fraction", at), at / "truncation_fraction", 0.0, 1.0);
  o.visibility_exact =
      HasMember(v, "visibility_exact") && GetBool(Member(v, "visibility_exact", at), at / "visibility_exact");
  o.visible_pixels = GetInt(Member(v, "visible_pixels", at), at / "visible_pixels", 0, 1LL << 40);
  o.bbox_modal = BoxFromJson(Member(v, "bbox_modal", at), at / "bbox_modal");
  o.bbox_amodal = BoxFromJson(Member(v, "bbox_amodal", at), at / "bbox_amodal");
  o.bbox_centerpose = BoxFromJson(Member(v, "bbox_centerpose", at), at / "bbox_centerpose");
  o.supporting_plane = PlaneFromJson(Member(v, "supporting_plane", at), at / "supporting_plane");
  const Json& a = Member(v, "attributes", at);
  if (!a.is_object()) (at / "attributes").Fail("an object");
  o.attributes = OrderedJson::parse(a.dump());
  return o;
}

// The image keys whose files may carry a CRC-32, in the order they are written.
const char* const kImageFileKeys[] = {"rgb", "depth", "instance", "normals"};

// "image.crc32" (optional): {key: eight hex digits} for files the annotation names.
void ReadFileCrcs(const Json& im, const JsonPath& ip, FrameAnnotation* f) {
  if (!im.contains("crc32")) return;
  const Json& c = im.at("crc32");
  const JsonPath cp = ip / "crc32";
  if (!c.is_object()) cp.Fail("an object {rgb, depth, instance, normals: CRC-32 as 8 hex digits}");
  CheckKeys(c, {"rgb", "depth", "instance", "normals"}, cp);
  for (const char* key : kImageFileKeys) {
    if (!c.contains(key)) continue;
    const std::optional<std::uint32_t> crc = ParseCrc32Hex(GetString(c.at(key), cp / key));
    if (!crc) (cp / key).Fail("a CRC-32 as 8 hexadecimal digits");
    if (ImageFileName(*f, key).empty())
      (cp / key).Fail(std::string("no CRC-32 (image.") + key + " names no file)");
    f->file_crc32[key] = *crc;
  }
}

}  // namespace

const std::string& ImageFileName(const FrameAnnotation& f, const std::string& key) {
  if (key == "rgb") return f.rgb_file;
  if (key == "depth") return f.depth_file;
  if (key == "instance") return f.instance_file;
  CPSIM_CHECK(key == "normals", "ImageFileName: unknown image key " + key);
  return f.normals_file;
}

OrderedJson ToJson(const FrameAnnotation& f) {
  OrderedJson j;
  j["format"] = "cpsim-frame";
  j["version"] = f.version;
  j["scene"] = f.scene;
  j["category"] = f.category;
  j["seed"] = f.seed;
  j["frame_index"] = f.frame_index;
  j["sequence_index"] = f.sequence_index;
  j["image"] = {{"width", f.intrinsics.width}, {"height", f.intrinsics.height}, {"rgb", f.rgb_file},
                {"depth", f.depth_file},       {"instance", f.instance_file},   {"normals", f.normals_file}};
  if (!f.file_crc32.empty()) {
    OrderedJson crcs = OrderedJson::object();
    for (const char* key : kImageFileKeys) {
      const auto it = f.file_crc32.find(key);
      if (it != f.file_crc32.end()) crcs[key] = Crc32Hex(it->second);
    }
    j["image"]["crc32"] = crcs;
  }
  j["intrinsics"] = {
      {"fx", f.intrinsics.fx}, {"fy", f.intrinsics.fy}, {"cx", f.intrinsics.cx}, {"cy", f.intrinsics.cy}};
  j["cam_from_world"] = ToJson(f.cam_from_world);
  j["ground_plane"] = PlaneToJson(f.ground_plane);
  OrderedJson objects = OrderedJson::array();
  for (const auto& o : f.objects) objects.push_back(ObjectToJson(o));
  j["objects"] = objects;
  return j;
}

FrameAnnotation FrameAnnotationFromJson(const Json& j, const JsonPath& at) {
  CheckKeys(j,
            {"format", "version", "scene", "category", "seed", "frame_index", "sequence_index", "image",
             "intrinsics", "cam_from_world", "ground_plane", "objects"},
            at);
  if (GetString(Member(j, "format", at), at / "format") != "cpsim-frame")
    (at / "format").Fail("\"cpsim-frame\"");
  FrameAnnotation f;
  f.version = static_cast<int>(GetInt(Member(j, "version", at), at / "version", 1, 1000));
  if (f.version != kAnnotationVersion) {
    (at / "version")
        .Fail("annotation version " + std::to_string(kAnnotationVersion) + ", got " +
              std::to_string(f.version));
  }
  f.scene = GetString(Member(j, "scene", at), at / "scene");
  f.category = GetString(Member(j, "category", at), at / "category");
  {
    const Json& s = Member(j, "seed", at);
    if (!s.is_number_unsigned() && !(s.is_number_integer() && s.get<long long>() >= 0))
      (at / "seed").Fail("a non-negative integer seed");
    f.seed = s.get<unsigned long long>();
  }
  f.frame_index = GetInt(Member(j, "frame_index", at), at / "frame_index", 0, 1LL << 40);
  f.sequence_index = GetInt(Member(j, "sequence_index", at), at / "sequence_index", -1, 1LL << 40);
  {
    const Json& im = Member(j, "image", at);
    const JsonPath ip = at / "image";
    CheckKeys(im, {"width", "height", "rgb", "depth", "instance", "normals", "crc32"}, ip);
    f.intrinsics.width = static_cast<int>(GetInt(Member(im, "width", ip), ip / "width", 1, kMaxImageSide));
    f.intrinsics.height = static_cast<int>(GetInt(Member(im, "height", ip), ip / "height", 1, kMaxImageSide));
    // Image files are names inside the frames folder: a path that climbs out of
    // it ("../../x", "/dev/zero") is refused here, where it is read.
    // Empty means "none" (an annotation made without images).
    auto file_name = [&](const char* key, bool required) {
      std::string name = GetString(Member(im, key, ip), ip / key);
      if ((required || !name.empty()) && !IsValidNameComponent(name)) {
        (ip / key).Fail(
            "a file name inside the frames folder (one path component of [A-Za-z0-9._-], not "
            "starting with '.')");
      }
      return name;
    };
    f.rgb_file = file_name("rgb", false);
    f.depth_file = file_name("depth", false);
    f.instance_file = file_name("instance", false);
    f.normals_file = file_name("normals", false);
    ReadFileCrcs(im, ip, &f);
  }
  {
    const Json& k = Member(j, "intrinsics", at);
    const JsonPath kp = at / "intrinsics";
    CheckKeys(k, {"fx", "fy", "cx", "cy"}, kp);
    f.intrinsics.fx = GetNumber(Member(k, "fx", kp), kp / "fx");
    f.intrinsics.fy = GetNumber(Member(k, "fy", kp), kp / "fy");
    f.intrinsics.cx = GetNumber(Member(k, "cx", kp), kp / "cx");
    f.intrinsics.cy = GetNumber(Member(k, "cy", kp), kp / "cy");
    f.intrinsics.Check(at.file(), "intrinsics");
  }
  f.cam_from_world = GetRigid3(Member(j, "cam_from_world", at), at / "cam_from_world");
  CheckMagnitude(f.cam_from_world.translation, kMaxMetres, at / "cam_from_world" / "translation",
                 "a translation (metres)");
  f.ground_plane = PlaneFromJson(Member(j, "ground_plane", at), at / "ground_plane");
  const Json& objects = Member(j, "objects", at);
  if (!objects.is_array()) (at / "objects").Fail("a list of objects");
  for (size_t i = 0; i < objects.size(); ++i)
    f.objects.push_back(ObjectFromJson(objects[i], (at / "objects")[i], f.intrinsics));
  return f;
}

FrameAnnotation ReadFrameAnnotation(const std::filesystem::path& file) {
  return FrameAnnotationFromJson(ReadJsonFile(file), JsonPath(file.string()));
}

void WriteFrameAnnotation(const std::filesystem::path& file, const FrameAnnotation& frame) {
  WriteFileAtomic(file, DumpJson(ToJson(frame)));
}

}  // namespace cpsim
