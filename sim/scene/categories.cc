#include "sim/scene/categories.h"

#include <cmath>
#include <numbers>
#include <sstream>

#include "pipeline/core/error.h"
#include "sim/scene/geometry.h"

namespace cpsim::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

using Q = Eigen::Quaterniond;
using Kind = ShapeParamInfo::Kind;

ShapeParamInfo P(std::string name, double lo, double hi, double min, double max, std::string unit,
                 std::string doc) {
  return ShapeParamInfo{std::move(name), Kind::kRange,  Range{lo, hi}, min, max,
                        std::move(unit), std::move(doc)};
}
ShapeParamInfo Prob(std::string name, double p, std::string doc) {
  return ShapeParamInfo{std::move(name), Kind::kProbability, Range{p, p}, 0.0, 1.0,
                        "probability",   std::move(doc)};
}

Symmetry NoSymmetry(int training_rotations = 1) {
  Symmetry s;
  s.type = Symmetry::Type::kNone;
  s.order = 1;
  s.training_rotations = training_rotations;
  return s;
}
Symmetry ContinuousY(int training_rotations) {
  Symmetry s;
  s.type = Symmetry::Type::kContinuousY;
  s.order = 1;
  s.training_rotations = training_rotations;
  return s;
}

// The table of the category models (docs/categories.md), one function per
// category; MakeCategories lists them in CategoryNames() order.
CategoryInfo BikeInfo() {
  using MS = MaterialStyle;
  return CategoryInfo{
      "bike",
      "two torus wheels (tyre, rim, spokes, hubs) and a capsule-tube diamond frame with fork, seat, stem, "
      "handlebar and crankset; length along z, front wheel at +z",
      {P("wheel_radius", 0.28, 0.36, 0.1, 0.6, "m", "outer tyre radius"),
       P("tyre_radius", 0.015, 0.03, 0.005, 0.05, "m", "tyre tube (torus minor) radius"),
       P("wheelbase", 0.95, 1.15, 0.5, 2.0, "m", "distance between the axles"),
       P("seat_height", 0.8, 1.1, 0.5, 1.5, "m", "top of the saddle above the ground"),
       P("handlebar_height", 0.92, 1.2, 0.6, 1.6, "m", "top of the handlebar above the ground"),
       P("handlebar_width", 0.4, 0.7, 0.25, 1.0, "m", "handlebar length along x"),
       P("tube_radius", 0.012, 0.02, 0.005, 0.04, "m", "frame tube radius")},
      {{"frame", MS::kRandom}, {"tyre", MS::kDark}, {"metal", MS::kMetal}, {"saddle", MS::kDark}},
      NoSymmetry(),
      Vec3(0.55, 1.0, 1.34),
      ""};
}

CategoryInfo BookInfo() {
  using MS = MaterialStyle;
  return CategoryInfo{
      "book",
      "page block between two cover boards and a spine (boxes); lying flat (long side along x, spine at -z) "
      "or "
      "standing on its bottom edge (long side up, spine facing +z)",
      {P("page_height", 0.15, 0.32, 0.05, 0.6, "m", "long side of the cover"),
       P("page_width", 0.1, 0.24, 0.04, 0.5, "m", "short side of the cover"),
       P("thickness", 0.01, 0.06, 0.006, 0.2, "m", "total thickness, covers included"),
       P("cover_thickness", 0.001, 0.003, 0.0005, 0.003, "m", "board thickness (at most thickness / 3)"),
       Prob("standing", 0.3, "probability that the book stands upright instead of lying flat")},
      {{"cover", MS::kRandom}, {"pages", MS::kPaper}},
      NoSymmetry(),
      Vec3(11.0, 1.0, 8.5),
      ""};
}

CategoryInfo BottleInfo() {
  using MS = MaterialStyle;
  return CategoryInfo{"bottle",
                      "cylindrical body, frustum shoulder, cylindrical neck and cap, axis y",
                      {P("body_radius", 0.025, 0.05, 0.01, 0.2, "m", "radius of the body"),
                       P("body_height", 0.1, 0.22, 0.03, 0.6, "m", "height of the cylindrical body"),
                       P("shoulder_height", 0.015, 0.05, 0.005, 0.2, "m", "height of the frustum shoulder"),
                       P("neck_radius_fraction", 0.3, 0.5, 0.1, 0.9, "ratio", "neck radius / body radius"),
                       P("neck_height", 0.01, 0.05, 0.002, 0.2, "m", "height of the neck below the cap"),
                       P("cap_height", 0.01, 0.025, 0.002, 0.08, "m", "height of the cap"),
                       P("cap_radius_fraction", 1.05, 1.25, 1.0, 1.6, "ratio", "cap radius / neck radius")},
                      {{"body", MS::kLabel}, {"cap", MS::kRandom}},
                      ContinuousY(12),
                      Vec3(0.31, 1.0, 0.27),
                      ""};
}

CategoryInfo CameraInfo() {
  using MS = MaterialStyle;
  return CategoryInfo{
      "camera",
      "box body, cylindrical lens barrel with front glass and metal ring along +z, viewfinder box and "
      "shutter "
      "button on top",
      {P("body_width", 0.09, 0.15, 0.04, 0.3, "m", "body size along x"),
       P("body_height", 0.055, 0.1, 0.03, 0.2, "m", "body size along y (without the viewfinder)"),
       P("body_depth", 0.02, 0.05, 0.01, 0.15, "m", "body size along z (without the lens)"),
       P("lens_radius_fraction", 0.25, 0.42, 0.1, 0.45, "ratio", "lens radius / body height"),
       P("lens_length", 0.004, 0.07, 0.002, 0.3, "m", "lens barrel length in front of the body"),
       P("lens_offset", -0.6, 0.6, -1.0, 1.0, "ratio",
         "lateral lens position (-1 .. 1 of the free half width)"),
       P("viewfinder_height", 0.004, 0.02, 0.004, 0.05, "m", "height of the viewfinder box above the body"),
       P("viewfinder_width_fraction", 0.2, 0.4, 0.05, 0.5, "ratio", "viewfinder width / body width")},
      {{"body", MS::kRandom}, {"lens", MS::kDark}, {"metal", MS::kMetal}},
      NoSymmetry(),
      Vec3(1.83, 1.0, 0.5),
      ""};
}

CategoryInfo CerealBoxInfo() {
  using MS = MaterialStyle;
  return CategoryInfo{"cereal_box",
                      "one box with label art",
                      {P("width", 0.14, 0.3, 0.03, 0.6, "m", "size along x (front face width)"),
                       P("height", 0.2, 0.4, 0.05, 0.8, "m", "size along y"),
                       P("depth", 0.04, 0.1, 0.01, 0.3, "m", "size along z")},
                      {{"box", MS::kLabel}},
                      NoSymmetry(),
                      Vec3(0.75, 1.0, 0.25),
                      ""};
}

CategoryInfo ChairInfo() {
  using MS = MaterialStyle;
  return CategoryInfo{
      "chair",
      "box seat, box back tilted about x, four splayed cylinder legs; front +z",
      {P("seat_width", 0.38, 0.55, 0.2, 1.0, "m", "seat size along x"),
       P("seat_depth", 0.38, 0.55, 0.2, 1.0, "m", "seat size along z"),
       P("seat_height", 0.4, 0.5, 0.15, 1.0, "m", "top of the seat above the ground"),
       P("seat_thickness", 0.02, 0.06, 0.01, 0.15, "m", "seat board thickness"),
       P("back_height", 0.3, 0.55, 0.1, 1.0, "m", "length of the back above the seat"),
       P("back_thickness", 0.015, 0.04, 0.005, 0.1, "m", "back board thickness"),
       P("back_tilt_deg", 0.0, 15.0, 0.0, 30.0, "deg", "backward tilt of the back from vertical"),
       P("leg_radius", 0.012, 0.025, 0.005, 0.05, "m", "leg radius"),
       P("leg_splay_deg", 0.0, 8.0, 0.0, 15.0, "deg", "outward tilt of the legs from vertical")},
      {{"seat", MS::kRandom}, {"legs", MS::kRandom}},
      NoSymmetry(4),
      Vec3(0.47, 1.0, 0.57),
      ""};
}

CategoryInfo CupInfo() {
  using MS = MaterialStyle;
  return CategoryInfo{
      "cup",
      "frustum (narrower at the bottom) with a torus rim and a dark inside disk; no handle",
      {P("top_radius", 0.03, 0.05, 0.01, 0.2, "m", "outer radius at the rim"),
       P("bottom_radius_fraction", 0.6, 0.95, 0.3, 1.0, "ratio", "bottom radius / top radius"),
       P("height", 0.06, 0.14, 0.02, 0.4, "m", "height of the frustum"),
       P("rim_radius", 0.0015, 0.004, 0.0005, 0.01, "m", "torus rim tube radius")},
      {{"body", MS::kRandom}, {"inside", MS::kInside}},
      ContinuousY(12),
      Vec3(0.82, 1.0, 0.82),
      ""};
}

CategoryInfo MugInfo() {
  using MS = MaterialStyle;
  return CategoryInfo{
      "mug",
      "cylinder with a torus rim, a dark inside disk and a torus handle on the +x side",
      {P("body_radius", 0.035, 0.05, 0.01, 0.2, "m", "outer radius of the body"),
       P("height", 0.07, 0.12, 0.03, 0.3, "m", "height of the body"),
       P("rim_radius", 0.0015, 0.004, 0.0005, 0.01, "m", "torus rim tube radius"),
       P("handle_radius_fraction", 0.25, 0.38, 0.1, 0.5, "ratio", "handle ring (major) radius / height"),
       P("handle_thickness", 0.004, 0.009, 0.002, 0.02, "m", "handle tube (minor) radius"),
       P("handle_offset", 0.2, 0.6, 0.0, 0.9, "ratio",
         "distance of the ring centre outside the body wall / ring radius"),
       P("handle_height_fraction", 0.45, 0.6, 0.3, 0.7, "ratio", "ring centre height / body height")},
      {{"body", MS::kRandom}, {"inside", MS::kInside}},
      NoSymmetry(),
      std::nullopt,
      ""};
}

CategoryInfo LaptopInfo() {
  using MS = MaterialStyle;
  return CategoryInfo{
      "laptop",
      "box base with keyboard quad, box lid with screen quad rotated about the back top edge of the base by "
      "the hinge angle (0 = closed, 90 = upright)",
      {P("width", 0.28, 0.4, 0.15, 0.6, "m", "size along x"),
       P("depth", 0.19, 0.28, 0.1, 0.45, "m", "base size along z"),
       P("base_thickness", 0.012, 0.025, 0.005, 0.05, "m", "base thickness"),
       P("lid_thickness", 0.004, 0.01, 0.002, 0.02, "m", "lid thickness (at most base_thickness)"),
       P("lid_length_fraction", 0.9, 1.0, 0.5, 1.0, "ratio", "lid length / depth"),
       P("hinge_angle_deg", 60.0, 130.0, 30.0, 150.0, "deg", "angle between base and lid")},
      {{"shell", MS::kMetal}, {"screen", MS::kDark}, {"keyboard", MS::kDark}},
      NoSymmetry(),
      Vec3(1.67, 1.0, 1.19),
      ""};
}

CategoryInfo ShoeInfo() {
  using MS = MaterialStyle;
  return CategoryInfo{
      "shoe",
      "triangle mesh asset (sole, heel, upper, toe cap) scaled per axis to the sampled length, width and "
      "height; toe at +z",
      {P("length", 0.22, 0.32, 0.08, 0.5, "m", "size along z"),
       P("width_ratio", 0.33, 0.42, 0.2, 0.6, "ratio", "width / length"),
       P("height_ratio", 0.32, 0.46, 0.15, 0.8, "ratio", "height / length")},
      {{"upper", MS::kFabric}, {"sole", MS::kRubber}, {"toe", MS::kRandom}, {"heel", MS::kRubber}},
      NoSymmetry(),
      Vec3(0.96, 1.0, 2.57),
      "shoe.obj"};
}

std::vector<CategoryInfo> MakeCategories() {
  return {BikeInfo(),  BookInfo(), BottleInfo(), CameraInfo(), CerealBoxInfo(),
          ChairInfo(), CupInfo(),  MugInfo(),    LaptopInfo(), ShoeInfo()};
}

const std::vector<CategoryInfo>& Categories() {
  static const std::vector<CategoryInfo> categories = MakeCategories();
  return categories;
}

// Part placement helpers (build frame: y = 0 is the ground, +z front).
class Parts {
 public:
  explicit Parts(std::vector<Primitive>* out) : out_(out) {}
  Primitive& Add(Primitive::Type type, const Rigid3& placement, int slot) {
    Primitive p;
    p.type = type;
    p.object_from_primitive = placement;
    p.material_index = slot;
    out_->push_back(p);
    return out_->back();
  }
  void Box(const Vec3& center, const Vec3& half, int slot, const Q& q = Q::Identity()) {
    Add(Primitive::Type::kBox, Rigid3(q, center), slot).half_extents = half;
  }
  void Cylinder(const Vec3& center, const Vec3& axis, double radius, double half_height, int slot) {
    Primitive& p = Add(Primitive::Type::kCylinder, Rigid3(RotationFromYTo(axis), center), slot);
    p.radius = radius;
    p.half_height = half_height;
  }
  void CylinderBetween(const Vec3& from, const Vec3& to, double radius, int slot) {
    Primitive& p = Add(Primitive::Type::kCylinder, SegmentPlacement(from, to), slot);
    p.radius = radius;
    p.half_height = 0.5 * (to - from).norm();
  }
  void Tube(const Vec3& from, const Vec3& to, double radius, int slot) {
    Primitive& p = Add(Primitive::Type::kCapsule, SegmentPlacement(from, to), slot);
    p.radius = radius;
    p.half_height = 0.5 * (to - from).norm();
  }
  // Capped frustum along +y from y = bottom_y (radius r0) to bottom_y + height (radius r1).
  void Frustum(const Vec3& bottom_center, double r0, double r1, double height, int slot) {
    Primitive& p =
        Add(Primitive::Type::kFrustum, Rigid3(Q::Identity(), bottom_center + Vec3(0, 0.5 * height, 0)), slot);
    p.radius = r0;
    p.radius_top = r1;
    p.half_height = 0.5 * height;
  }
  void Torus(const Vec3& center, const Vec3& axis, double major, double minor, int slot) {
    Primitive& p = Add(Primitive::Type::kTorus, Rigid3(RotationFromYTo(axis), center), slot);
    p.radius = major;
    p.minor_radius = minor;
  }
  void Quad(const Vec3& center, const Q& q, double half_x, double half_z, int slot) {
    Add(Primitive::Type::kQuad, Rigid3(q, center), slot).half_extents = Vec3(half_x, 0.0, half_z);
  }

 private:
  std::vector<Primitive>* out_;
};

double V(const ShapeValues& values, const char* name) { return values.at(name); }

void BuildBike(const ShapeValues& v, ObjectInstance* o) {
  enum { kFrame, kTyre, kMetal, kSaddle };
  Parts parts(&o->parts);
  const double rw = V(v, "wheel_radius"), rt = std::min(V(v, "tyre_radius"), 0.2 * rw);
  const double wb = V(v, "wheelbase");
  const double seat_h = V(v, "seat_height"), bar_h = V(v, "handlebar_height"),
               bar_w = V(v, "handlebar_width");
  const double tube = V(v, "tube_radius");
  const Vec3 x = Vec3::UnitX();
  const Vec3 rear(0, rw, -0.5 * wb), front(0, rw, 0.5 * wb);
  for (const Vec3& axle : {rear, front}) {
    parts.Torus(axle, x, rw - rt, rt, kTyre);                    // tyre
    parts.Torus(axle, x, rw - 2.0 * rt - 0.004, 0.005, kMetal);  // rim
    parts.Cylinder(axle, x, 0.022, 0.045, kMetal);               // hub
    for (int k = 0; k < 8; ++k) {                                // spokes
      const double a = (k + 0.5) * std::numbers::pi / 4.0;
      const Vec3 d(0, std::sin(a), std::cos(a));
      parts.Tube(axle + 0.02 * d, axle + (rw - 2.0 * rt - 0.004) * d, 0.0015, kMetal);
    }
  }
  const Vec3 bb(0, 0.8 * rw, -0.5 * wb + 0.42 * wb);
  const double cluster_y = std::max(seat_h - 0.07, bb.y() + 0.1);
  const Vec3 seat_cluster(0, cluster_y, bb.z() - 0.3 * (cluster_y - bb.y()));
  // Steering axis through the front axle, tilted back by 18 degrees.
  const Vec3 steer(0, std::cos(18.0 * kDeg), -std::sin(18.0 * kDeg));
  const Vec3 crown = front + (rw + 0.05) * steer;
  const Vec3 head_top = crown + 0.12 * steer;
  const double bar_r = 0.012;
  const Vec3 bar_center(0, bar_h - bar_r, head_top.z() - 0.06);
  // Stays and fork blades run parallel to the wheel plane, clear of the tyres,
  // joined by cross tubes at the bottom bracket, the seat cluster and the crown.
  const double stay_x = rt + tube + 0.006;
  const double fork_x = rt + 0.8 * tube + 0.004;
  parts.Tube(bb, seat_cluster, tube, kFrame);                   // seat tube
  parts.Tube(seat_cluster, crown + 0.1 * steer, tube, kFrame);  // top tube
  parts.Tube(bb, crown + 0.015 * steer, tube * 1.15, kFrame);   // down tube
  parts.CylinderBetween(crown, head_top, tube * 1.3, kFrame);   // head tube
  parts.Tube(seat_cluster + Vec3(-stay_x, -0.02, 0), seat_cluster + Vec3(stay_x, -0.02, 0), tube * 0.7,
             kFrame);
  parts.Tube(crown + Vec3(-fork_x, 0, 0), crown + Vec3(fork_x, 0, 0), tube * 0.9, kFrame);  // fork crown
  for (double s : {-1.0, 1.0}) {
    const Vec3 off(s * stay_x, 0, 0);
    parts.Tube(rear + off, bb + off, tube * 0.75, kFrame);                               // chain stay
    parts.Tube(rear + off, seat_cluster + off + Vec3(0, -0.02, 0), tube * 0.7, kFrame);  // seat stay
    parts.Tube(front + Vec3(s * fork_x, 0, 0), crown + Vec3(s * fork_x, 0, 0), tube * 0.8,
               kFrame);  // fork blade
  }
  parts.Tube(head_top, bar_center, 0.013, kMetal);            // stem
  parts.Cylinder(bar_center, x, bar_r, 0.5 * bar_w, kMetal);  // handlebar
  const Vec3 saddle_base(0, std::max(seat_h - 0.04, cluster_y + 0.01), seat_cluster.z() - 0.03);
  parts.CylinderBetween(seat_cluster, saddle_base, 0.013, kMetal);                             // seat post
  parts.Box(Vec3(0, seat_h - 0.02, saddle_base.z() - 0.02), Vec3(0.07, 0.02, 0.12), kSaddle);  // saddle
  // Crankset: chainring, horizontal crank arms, pedals.
  const double crank_x = stay_x + 0.03;
  parts.Cylinder(bb + Vec3(stay_x + 0.02, 0, 0), x, 0.09, 0.003, kMetal);
  parts.Cylinder(bb, x, 0.025, stay_x + 0.01, kMetal);  // bottom-bracket shell
  parts.Tube(bb + Vec3(crank_x, 0, 0), bb + Vec3(crank_x, 0, 0.17), 0.01, kMetal);
  parts.Tube(bb + Vec3(-crank_x, 0, 0), bb + Vec3(-crank_x, 0, -0.17), 0.01, kMetal);
  parts.Box(bb + Vec3(crank_x + 0.045, 0, 0.17), Vec3(0.035, 0.01, 0.045), kSaddle);
  parts.Box(bb + Vec3(-crank_x - 0.045, 0, -0.17), Vec3(0.035, 0.01, 0.045), kSaddle);
}

void BuildBook(const ShapeValues& v, ObjectInstance* o) {
  enum { kCover, kPages };
  Parts parts(&o->parts);
  const double ph = V(v, "page_height"), pw = V(v, "page_width"), t = V(v, "thickness");
  const double ct = std::min(V(v, "cover_thickness"), t / 3.0);
  const bool standing = V(v, "standing") >= 0.5;
  const double inset = std::min(0.003, 0.1 * pw);
  // Flat: long side along x, thickness along y, spine at -z.
  parts.Box(Vec3(0, 0.5 * ct, 0), Vec3(0.5 * ph, 0.5 * ct, 0.5 * pw), kCover);      // bottom board
  parts.Box(Vec3(0, t - 0.5 * ct, 0), Vec3(0.5 * ph, 0.5 * ct, 0.5 * pw), kCover);  // top board
  parts.Box(Vec3(0, 0.5 * t, -0.5 * pw + 0.5 * ct), Vec3(0.5 * ph, 0.5 * t, 0.5 * ct), kCover);  // spine
  const double pz0 = -0.5 * pw + ct, pz1 = 0.5 * pw - inset;
  parts.Box(Vec3(0, 0.5 * t, 0.5 * (pz0 + pz1)), Vec3(0.5 * ph - inset, 0.5 * t - ct, 0.5 * (pz1 - pz0)),
            kPages);
  if (standing) {
    // (x, y, z) -> (y, x, -z): long side up, thickness along x, spine facing +z.
    Mat3 r;
    r << 0, 1, 0, 1, 0, 0, 0, 0, -1;
    TransformParts(Rigid3(r, Vec3::Zero()), &o->parts);
  }
  o->attributes["pose"] = standing ? "standing" : "flat";
}

void BuildBottle(const ShapeValues& v, ObjectInstance* o) {
  enum { kBody, kCap };
  Parts parts(&o->parts);
  const double r = V(v, "body_radius"), bh = V(v, "body_height"), sh = V(v, "shoulder_height");
  const double rn = r * V(v, "neck_radius_fraction"), nh = V(v, "neck_height");
  const double ch = V(v, "cap_height"), rc = rn * V(v, "cap_radius_fraction");
  const Vec3 y = Vec3::UnitY();
  parts.Cylinder(Vec3(0, 0.5 * bh, 0), y, r, 0.5 * bh, kBody);
  parts.Frustum(Vec3(0, bh, 0), r, rn, sh, kBody);
  parts.Cylinder(Vec3(0, bh + sh + 0.5 * nh, 0), y, rn, 0.5 * nh, kBody);
  parts.Cylinder(Vec3(0, bh + sh + nh + 0.5 * ch, 0), y, rc, 0.5 * ch, kCap);
}

void BuildCamera(const ShapeValues& v, ObjectInstance* o) {
  enum { kBody, kLens, kMetal };
  Parts parts(&o->parts);
  const double bw = V(v, "body_width"), bh = V(v, "body_height"), bd = V(v, "body_depth");
  const double lr = bh * V(v, "lens_radius_fraction"), ll = V(v, "lens_length");
  const double vh = V(v, "viewfinder_height"), vw = bw * V(v, "viewfinder_width_fraction");
  const double lx = V(v, "lens_offset") * std::max(0.0, 0.5 * bw - lr - 0.003);
  const Vec3 z = Vec3::UnitZ();
  parts.Box(Vec3(0, 0.5 * bh, 0), Vec3(0.5 * bw, 0.5 * bh, 0.5 * bd), kBody);
  parts.Cylinder(Vec3(lx, 0.5 * bh, 0.5 * bd + 0.5 * ll), z, lr, 0.5 * ll, kLens);            // barrel
  parts.Cylinder(Vec3(lx, 0.5 * bh, 0.5 * bd + ll + 0.00075), z, 0.75 * lr, 0.00075, kLens);  // glass
  parts.Torus(Vec3(lx, 0.5 * bh, 0.5 * bd + ll), z, lr - 0.0015, 0.0015, kMetal);             // front ring
  parts.Box(Vec3(-0.25 * bw, bh + 0.5 * vh, -0.1 * bd), Vec3(0.5 * vw, 0.5 * vh, 0.3 * bd), kBody);
  parts.Cylinder(Vec3(0.3 * bw, bh + 0.002, 0), Vec3::UnitY(), 0.0055, 0.002, kMetal);  // button
}

void BuildCerealBox(const ShapeValues& v, ObjectInstance* o) {
  Parts parts(&o->parts);
  parts.Box(Vec3(0, 0.5 * V(v, "height"), 0), 0.5 * Vec3(V(v, "width"), V(v, "height"), V(v, "depth")), 0);
}

void BuildChair(const ShapeValues& v, ObjectInstance* o) {
  enum { kSeat, kLegs };
  Parts parts(&o->parts);
  const double sw = V(v, "seat_width"), sd = V(v, "seat_depth"), sh = V(v, "seat_height");
  const double st = std::min(V(v, "seat_thickness"), 0.5 * sh);
  const double bh = V(v, "back_height"), bt = V(v, "back_thickness"), tilt = V(v, "back_tilt_deg") * kDeg;
  const double lr = V(v, "leg_radius"), splay = V(v, "leg_splay_deg") * kDeg;
  parts.Box(Vec3(0, sh - 0.5 * st, 0), Vec3(0.5 * sw, 0.5 * st, 0.5 * sd), kSeat);
  // Back: its bottom edge on the seat top at the rear, leaning back (top toward -z).
  const Q q_back(Eigen::AngleAxisd(-tilt, Vec3::UnitX()));
  const Vec3 back_base(0, sh, -0.5 * sd + 0.5 * bt);
  parts.Box(back_base + q_back * Vec3(0, 0.5 * bh, 0), Vec3(0.45 * sw, 0.5 * bh, 0.5 * bt), kSeat, q_back);
  const double inset = lr + 0.015;
  const double leg_len = sh - st;
  const double out = leg_len * std::tan(splay) / std::sqrt(2.0);
  for (double sx : {-1.0, 1.0}) {
    for (double sz : {-1.0, 1.0}) {
      const Vec3 top(sx * (0.5 * sw - inset), sh - st, sz * (0.5 * sd - inset));
      const Vec3 bottom = top + Vec3(sx * out, -leg_len, sz * out);
      parts.CylinderBetween(bottom, top, lr, kLegs);
    }
  }
  o->attributes["symmetric"] = false;
}

void BuildCup(const ShapeValues& v, ObjectInstance* o) {
  enum { kBody, kInside };
  Parts parts(&o->parts);
  const double rt = V(v, "top_radius"), rb = rt * V(v, "bottom_radius_fraction"), h = V(v, "height");
  const double rim = std::min(V(v, "rim_radius"), 0.25 * rt);
  parts.Frustum(Vec3::Zero(), rb, rt, h, kBody);
  parts.Torus(Vec3(0, h, 0), Vec3::UnitY(), rt - rim, rim, kBody);
  parts.Cylinder(Vec3(0, h + 0.25 * rim, 0), Vec3::UnitY(), rt - 2.0 * rim, 0.25 * rim, kInside);
  o->attributes["mug"] = false;
}

void BuildMug(const ShapeValues& v, ObjectInstance* o) {
  enum { kBody, kInside };
  Parts parts(&o->parts);
  const double r = V(v, "body_radius"), h = V(v, "height"), rim = std::min(V(v, "rim_radius"), 0.25 * r);
  const double hr = h * V(v, "handle_radius_fraction"), ht = V(v, "handle_thickness");
  const double hc_x = r + V(v, "handle_offset") * hr, hc_y = h * V(v, "handle_height_fraction");
  parts.Cylinder(Vec3(0, 0.5 * h, 0), Vec3::UnitY(), r, 0.5 * h, kBody);
  parts.Torus(Vec3(0, h, 0), Vec3::UnitY(), r - rim, rim, kBody);
  parts.Cylinder(Vec3(0, h + 0.25 * rim, 0), Vec3::UnitY(), r - 2.0 * rim, 0.25 * rim, kInside);
  parts.Torus(Vec3(hc_x, hc_y, 0), Vec3::UnitZ(), hr, ht, kBody);  // handle ring in the xy plane
  o->attributes["mug"] = true;
}

void BuildLaptop(const ShapeValues& v, ObjectInstance* o) {
  enum { kShell, kScreen, kKeyboard };
  Parts parts(&o->parts);
  const double w = V(v, "width"), d = V(v, "depth"), tb = V(v, "base_thickness");
  const double tl = std::min(V(v, "lid_thickness"), tb), len = d * V(v, "lid_length_fraction");
  const double theta = V(v, "hinge_angle_deg") * kDeg;
  parts.Box(Vec3(0, 0.5 * tb, 0), Vec3(0.5 * w, 0.5 * tb, 0.5 * d), kShell);
  // Lid: hinge line = its inner back edge, at the back top edge of the base. The
  // rotation by -theta about x takes +z (closed, over the base) to (0, sin, cos).
  const Q q_lid(Eigen::AngleAxisd(-theta, Vec3::UnitX()));
  const Vec3 hinge(0, tb, -0.5 * d);
  parts.Box(hinge + q_lid * Vec3(0, 0.5 * tl, 0.5 * len), Vec3(0.5 * w, 0.5 * tl, 0.5 * len), kShell, q_lid);
  // Screen on the lid's inner face, 0.3 mm proud of it, facing the user
  // (normal -lid_y); inset by a bezel so it stays inside the lid's bounds.
  const double bezel = std::min(0.012, 0.2 * len);
  const Q q_screen = q_lid * Q(Eigen::AngleAxisd(std::numbers::pi, Vec3::UnitZ()));
  parts.Quad(hinge + q_lid * Vec3(0, -0.0003, 0.5 * len), q_screen, 0.5 * w - bezel, 0.5 * len - bezel,
             kScreen);
  // Keyboard on the base top, 0.3 mm proud of it, from 5% to 55% of the depth
  // (from the back); the front part is left as the palm rest.
  parts.Quad(Vec3(0, tb + 0.0003, -0.5 * d + 0.3 * d), Q::Identity(), 0.5 * w - 0.02, 0.25 * d, kKeyboard);
  o->attributes["hinge_angle_deg"] = V(v, "hinge_angle_deg");
}

// kOk, or kMissingMesh / kDegenerateMesh with `message` saying why.
BuildStatus BuildShoe(const ShapeValues& v, const std::shared_ptr<const MeshAsset>& mesh, ObjectInstance* o,
                      std::string* message) {
  if (!mesh || mesh->parts.empty()) {
    *message = "the shoe model needs a mesh asset with at least one part";
    return BuildStatus::kMissingMesh;
  }
  Aabb local;
  for (const auto& part : mesh->parts) {
    for (const auto& p : part.mesh->positions) local.Extend(p.cast<double>());
  }
  const Vec3 size = local.Size();
  if (local.Empty() || !(size.minCoeff() > 0.0)) {
    *message = "the shoe mesh '" + mesh->name + "' has zero extent along an axis";
    return BuildStatus::kDegenerateMesh;
  }
  const double len = V(v, "length");
  const Vec3 target(len * V(v, "width_ratio"), len * V(v, "height_ratio"), len);
  const Vec3 scale = target.cwiseQuotient(size);
  for (const auto& part : mesh->parts) {
    Primitive p;
    p.type = Primitive::Type::kMesh;
    p.mesh = part.mesh;
    p.mesh_scale = scale;
    p.object_from_primitive = Rigid3(Q::Identity(), -scale.cwiseProduct(local.Center()));
    p.material_index = part.name == "sole" ? 1 : part.name == "toe" ? 2 : part.name == "heel" ? 3 : 0;
    o->parts.push_back(p);
  }
  o->attributes["mesh"] = mesh->name;
  return BuildStatus::kOk;
}

// A failed result with `status` and `message` (no object).
BuildResult BuildFailure(BuildStatus status, std::string message) {
  BuildResult r;
  r.status = status;
  r.message = std::move(message);
  return r;
}

}  // namespace

std::string MaterialStyleName(MaterialStyle style) {
  switch (style) {
    case MaterialStyle::kRandom:
      return "random";
    case MaterialStyle::kLabel:
      return "label";
    case MaterialStyle::kDark:
      return "dark";
    case MaterialStyle::kMetal:
      return "metal";
    case MaterialStyle::kPaper:
      return "paper";
    case MaterialStyle::kFabric:
      return "fabric";
    case MaterialStyle::kRubber:
      return "rubber";
    case MaterialStyle::kInside:
      return "inside";
  }
  return "?";
}

std::string BuildStatusName(BuildStatus status) {
  switch (status) {
    case BuildStatus::kNotRun:
      return "not_run";
    case BuildStatus::kOk:
      return "ok";
    case BuildStatus::kUnknownCategory:
      return "unknown_category";
    case BuildStatus::kMissingParameter:
      return "missing_parameter";
    case BuildStatus::kMissingMesh:
      return "missing_mesh";
    case BuildStatus::kDegenerateMesh:
      return "degenerate_mesh";
    case BuildStatus::kDegenerateCuboid:
      return "degenerate_cuboid";
  }
  return "not_run";
}

std::string BuildResult::ToString() const {
  std::ostringstream os;
  os.precision(9);
  os << "BuildResult(status=" << BuildStatusName(status);
  if (ok()) {
    os << ", category=" << object.category << ", parts=" << object.parts.size() << ", dims=["
       << object.dims.x() << ", " << object.dims.y() << ", " << object.dims.z() << "]";
  }
  os << ", message='" << message << "')";
  return os.str();
}

const ShapeParamInfo* CategoryInfo::FindParam(const std::string& param) const {
  for (const ShapeParamInfo& p : params) {
    if (p.name == param) return &p;
  }
  return nullptr;
}

const std::vector<std::string>& CategoryNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const CategoryInfo& c : Categories()) n.push_back(c.name);
    return n;
  }();
  return names;
}

const CategoryInfo* FindCategory(const std::string& name) {
  for (const CategoryInfo& c : Categories()) {
    if (c.name == name) return &c;
  }
  return nullptr;
}

const CategoryInfo& GetCategory(const std::string& name) {
  const CategoryInfo* c = FindCategory(name);
  CPSIM_CHECK(c != nullptr, "unknown category '" + name + "'");
  return *c;
}

ShapeValues SampleShape(const CategoryInfo& category, const ShapeRanges& ranges, Rng& rng) {
  ShapeValues values;
  for (const ShapeParamInfo& p : category.params) {
    const auto it = ranges.find(p.name);
    const Range r = it == ranges.end() ? p.default_range : it->second;
    const double u = rng.Uniform();
    values[p.name] = p.kind == Kind::kProbability ? (u < r.lo ? 1.0 : 0.0) : r.lo + (r.hi - r.lo) * u;
  }
  return values;
}

ShapeValues DefaultShape(const CategoryInfo& category) {
  ShapeValues values;
  for (const ShapeParamInfo& p : category.params) {
    values[p.name] = p.kind == Kind::kProbability ? 0.0 : p.default_range.Mid();
  }
  return values;
}

void CenterOnCuboid(ObjectInstance* object) {
  const Aabb bounds = PartsBounds(object->parts);
  CPSIM_CHECK(!bounds.Empty(), "CenterOnCuboid: object '" + object->category + "' has no extent");
  TransformParts(Rigid3(Eigen::Quaterniond::Identity(), -bounds.Center()), &object->parts);
  object->dims = bounds.Size();
}

BuildResult BuildCategoryObject(const std::string& category, const ShapeValues& values,
                                const std::shared_ptr<const MeshAsset>& mesh) {
  const CategoryInfo* info = FindCategory(category);
  if (info == nullptr)
    return BuildFailure(BuildStatus::kUnknownCategory, "unknown category '" + category + "'");
  for (const ShapeParamInfo& p : info->params) {
    const auto it = values.find(p.name);
    if (it == values.end() || !std::isfinite(it->second)) {
      return BuildFailure(BuildStatus::kMissingParameter,
                          "shape parameter '" + p.name + "' of '" + category + "' is missing or not finite");
    }
  }
  BuildResult result;
  ObjectInstance& o = result.object;
  o.category = category;
  o.symmetry = info->symmetry;
  o.attributes = OrderedJson::object();
  OrderedJson shape = OrderedJson::object();
  for (const ShapeParamInfo& p : info->params) shape[p.name] = values.at(p.name);
  o.attributes["shape"] = shape;
  if (category == "bike")
    BuildBike(values, &o);
  else if (category == "book")
    BuildBook(values, &o);
  else if (category == "bottle")
    BuildBottle(values, &o);
  else if (category == "camera")
    BuildCamera(values, &o);
  else if (category == "cereal_box")
    BuildCerealBox(values, &o);
  else if (category == "chair")
    BuildChair(values, &o);
  else if (category == "cup")
    BuildCup(values, &o);
  else if (category == "mug")
    BuildMug(values, &o);
  else if (category == "laptop")
    BuildLaptop(values, &o);
  else if (category == "shoe") {
    std::string message;
    const BuildStatus status = BuildShoe(values, mesh, &o, &message);
    if (status != BuildStatus::kOk) return BuildFailure(status, std::move(message));
  }
  CenterOnCuboid(&o);
  if (!AllFinite(o.dims) || !(o.dims.minCoeff() > 0.0)) {
    return BuildFailure(BuildStatus::kDegenerateCuboid,
                        "the '" + category + "' model produced a degenerate cuboid");
  }
  result.status = BuildStatus::kOk;
  result.message = "ok";
  return result;
}

}  // namespace cpsim::sim
