#include "pipeline/eval/iou3d.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "pipeline/core/error.h"
#include "pipeline/core/text.h"

namespace cpsim {

std::string IouVolumeMethodName(IouVolumeMethod m) {
  switch (m) {
    case IouVolumeMethod::kClosedForm:
      return "closed_form";
    case IouVolumeMethod::kQhull:
      return "qhull";
  }
  return "closed_form";
}

std::string Iou3dStatusName(Iou3dStatus s) {
  switch (s) {
    case Iou3dStatus::kOk:
      return "ok";
    case Iou3dStatus::kNonFinite:
      return "non_finite";
    case Iou3dStatus::kDegenerateBox:
      return "degenerate_box";
    case Iou3dStatus::kHullFailed:
      return "hull_failed";
  }
  return "ok";
}

std::string Iou3dStatusMessage(Iou3dStatus s) {
  switch (s) {
    case Iou3dStatus::kOk:
      return "ok";
    case Iou3dStatus::kNonFinite:
      return "a box has a non-finite coordinate, dim or rotation: IoU set to 0";
    case Iou3dStatus::kDegenerateBox:
      return "a box is flat or has zero volume: IoU set to 0";
    case Iou3dStatus::kHullFailed:
      return "Qhull rejected the intersection points (flat or too few): IoU set to 0";
  }
  return "ok";
}

std::string Iou3dResult::ToString() const {
  return "Iou3dResult(status=" + Iou3dStatusName(status) + ", iou=" + FormatNumber(iou, 9) +
         ", intersection=" + FormatNumber(intersection, 9) + ", volume_a=" + FormatNumber(volume_a, 9) +
         ", volume_b=" + FormatNumber(volume_b, 9) + ", message='" + message + "')";
}

void Iou3dOptions::Check() const {
  if (!(plane_thickness >= 0.0 && plane_thickness <= 1e-2)) {
    throw InputError("eval options", "iou.plane_thickness", "a plane thickness in [0, 0.01] box units");
  }
  if (method != IouVolumeMethod::kClosedForm && method != IouVolumeMethod::kQhull) {
    throw InputError("eval options", "iou.method", "closed_form or qhull");
  }
}

namespace {

// Polygon buffer for the clipper. A convex quad clipped by 6 half-spaces has at
// most 10 vertices; rounding near a plane can add a few. Overflow (never seen) is
// reported and the pair falls back to the Qhull volume.
constexpr int kMaxPolygon = 64;
struct Polygon {
  int n = 0;
  std::array<Vec3, kMaxPolygon> v;
};

// A box prepared for clipping: rotation matrix (columns = box axes in the target
// frame), centre, half extents.
struct PreparedBox {
  Mat3 r;
  Vec3 t;
  Vec3 half;
  double volume = 0.0;
};

PreparedBox Prepare(const Box3& b) {
  PreparedBox p;
  p.r = b.target_from_box.rotation.normalized().toRotationMatrix();
  p.t = b.target_from_box.translation;
  p.half = 0.5 * b.dims;
  p.volume = b.dims.x() * b.dims.y() * b.dims.z();
  return p;
}

// Corner j (vertex, keypoint j + 1) of a box in its own frame: signs from the
// Objectron rule i = 1 + 4[x>0] + 2[y>0] + [z>0].
inline Vec3 LocalCorner(const Vec3& half, int j) {
  return Vec3((j & 4) ? half.x() : -half.x(), (j & 2) ? half.y() : -half.y(), (j & 1) ? half.z() : -half.z());
}

// Signed distance of p inside source plane k = 2 axis + (0 high side, 1 low side),
// positive inside the slab. Plane index equals the source's face index in
// kCuboidFaces (+x, -x, +y, -y, +z, -z).
inline double PlaneDistance(const Vec3& p, const Vec3& half, int k) {
  const int axis = k >> 1;
  return (k & 1) ? p[axis] + half[axis] : half[axis] - p[axis];
}

// Exact Sutherland-Hodgman step: keeps the part with distance >= 0; intersection
// points are placed exactly on the plane.
bool ClipExact(const Polygon& in, Polygon* out, const Vec3& half, int k) {
  out->n = 0;
  if (in.n == 0) return true;
  const int axis = k >> 1;
  const double plane = (k & 1) ? -half[axis] : half[axis];
  Vec3 prev = in.v[in.n - 1];
  double dp = PlaneDistance(prev, half, k);
  for (int i = 0; i < in.n; ++i) {
    const Vec3& cur = in.v[i];
    const double dc = PlaneDistance(cur, half, k);
    if (dc >= 0.0) {
      if (dp < 0.0) {
        if (out->n >= kMaxPolygon) return false;
        Vec3 x = prev + (dp / (dp - dc)) * (cur - prev);
        x[axis] = plane;
        out->v[out->n++] = x;
      }
      if (out->n >= kMaxPolygon) return false;
      out->v[out->n++] = cur;
    } else if (dp > 0.0) {
      if (out->n >= kMaxPolygon) return false;
      Vec3 x = prev + (dp / (dp - dc)) * (cur - prev);
      x[axis] = plane;
      out->v[out->n++] = x;
    }
    prev = cur;
    dp = dc;
  }
  return true;
}

// Fan sum of (v0 - o) . ((vi - o) x (vi+1 - o)) over a polygon.
inline double FanTripleSum(const Polygon& p, const Vec3& o) {
  if (p.n < 3) return 0.0;
  const Vec3 a = p.v[0] - o;
  double s = 0.0;
  Vec3 b = p.v[1] - o;
  for (int i = 2; i < p.n; ++i) {
    const Vec3 c = p.v[i] - o;
    s += a.dot(b.cross(c));
    b = c;
  }
  return s;
}

enum class PassOutcome { kOk, kContact, kOverflow };

// The other box seen from a source box: its corners in the source's frame, their
// distances to the source's 6 planes, and the rotation source_from_other.
struct OtherInSource {
  Mat3 m;                              // src.r^T other.r
  std::array<Vec3, 8> c;               // corners (vertex j = keypoint j + 1)
  std::array<unsigned, 8> negative{};  // bit k: PlaneDistance(c[j], src.half, k) < 0
  std::array<unsigned, 8> on{};        // bit k: |PlaneDistance(c[j], src.half, k)| <= eps
  bool separated = false;              // all corners within eps outside one plane
  bool contained = false;              // all corners inside every plane
};

OtherInSource SeeFrom(const PreparedBox& src, const PreparedBox& other, double eps) {
  OtherInSource o;
  o.m = src.r.transpose() * other.r;
  const Vec3 d = src.r.transpose() * (other.t - src.t);
  std::array<double, 6> dmax;
  dmax.fill(-INFINITY);
  bool all_inside = true;
  for (int j = 0; j < 8; ++j) {
    o.c[j] = o.m * LocalCorner(other.half, j) + d;
    for (int k = 0; k < 6; ++k) {
      const double x = PlaneDistance(o.c[j], src.half, k);
      dmax[k] = std::max(dmax[k], x);
      all_inside = all_inside && x >= 0.0;
      if (x < 0.0) o.negative[j] |= 1u << k;
      if (std::abs(x) <= eps) o.on[j] |= 1u << k;
    }
  }
  for (int k = 0; k < 6; ++k) o.separated = o.separated || dmax[k] <= eps;
  o.contained = all_inside;
  return o;
}

// One pass of the closed form: the faces of the other box clipped against the
// slabs of `src`, in src's frame; adds the fan sums (relative to `origin_src`, the
// common origin expressed in src's frame) to *sum. In the first pass, marks[k] is
// set when a face of the other box lies on src plane k with the same outward
// direction; in the second pass, the faces of the other box (the first box) so
// marked are skipped.
PassOutcome ClosedFormPass(const PreparedBox& src, const OtherInSource& o, const Vec3& origin_src,
                           bool first_pass, std::array<bool, 6>* marks, double* sum) {
  const auto& c = o.c;
  Polygon a, b;
  for (int f = 0; f < 6; ++f) {
    if (!first_pass && (*marks)[f]) continue;  // counted from the first box's face
    const auto& face = kCuboidFaces[f];
    const int v[4] = {face[0] - 1, face[1] - 1, face[2] - 1, face[3] - 1};
    const unsigned all_negative = o.negative[v[0]] & o.negative[v[1]] & o.negative[v[2]] & o.negative[v[3]];
    const unsigned any_negative = o.negative[v[0]] | o.negative[v[1]] | o.negative[v[2]] | o.negative[v[3]];
    const unsigned all_on = o.on[v[0]] & o.on[v[1]] & o.on[v[2]] & o.on[v[3]];
    unsigned clip_mask = any_negative;  // planes this face must be clipped against
    if (all_on) {
      // The face lies on source plane(s) k (within the thickness).
      const int face_axis = f >> 1;
      const Vec3 normal =
          (f & 1) ? Vec3(-o.m.col(face_axis)) : Vec3(o.m.col(face_axis));  // outward, src frame
      for (int k = 0; k < 6; ++k) {
        if (!(all_on & (1u << k))) continue;
        const int axis = k >> 1;
        const double outward = (k & 1) ? -1.0 : 1.0;
        if (normal[axis] * outward < 0.0) return PassOutcome::kContact;  // the boxes only touch here
        if (first_pass) {
          (*marks)[k] = true;
          clip_mask &= ~(1u << k);  // on the plane: not clipped by it
        }
        // Second pass, not marked from the first: clipped exactly (see header).
      }
    }
    if (all_negative & clip_mask) continue;  // wholly outside a slab it is clipped by
    a.n = 4;
    for (int q = 0; q < 4; ++q) a.v[q] = c[v[q]];
    Polygon* in = &a;
    Polygon* out = &b;
    for (int k = 0; k < 6 && in->n > 0; ++k) {
      if (!(clip_mask & (1u << k))) continue;
      if (!ClipExact(*in, out, src.half, k)) return PassOutcome::kOverflow;
      std::swap(in, out);
    }
    *sum += FanTripleSum(*in, origin_src);
  }
  return PassOutcome::kOk;
}

bool BoxFinite(const Box3& b) { return b.target_from_box.IsFinite() && b.dims.allFinite(); }

// Status of a pair before any clipping; kOk if both boxes are usable.
Iou3dStatus Validate(const Box3& a, const Box3& b, double eps) {
  if (!BoxFinite(a) || !BoxFinite(b)) return Iou3dStatus::kNonFinite;
  if (a.target_from_box.rotation.norm() < 1e-12 || b.target_from_box.rotation.norm() < 1e-12) {
    return Iou3dStatus::kNonFinite;
  }
  const double flat = 2.0 * eps;
  if (!(a.dims.minCoeff() > flat) || !(b.dims.minCoeff() > flat)) return Iou3dStatus::kDegenerateBox;
  const double va = a.dims.prod(), vb = b.dims.prod();
  if (!(va > 0.0) || !(vb > 0.0) || !std::isfinite(va) || !std::isfinite(vb))
    return Iou3dStatus::kDegenerateBox;
  return Iou3dStatus::kOk;
}

Iou3dResult Finalise(Iou3dResult r, double intersection) {
  const double vmin = std::min(r.volume_a, r.volume_b);
  if (!(intersection > 1e-12 * vmin)) intersection = 0.0;  // also catches NaN
  intersection = std::min(intersection, vmin);
  r.intersection = intersection;
  const double uni = r.volume_a + r.volume_b - intersection;
  r.iou = uni > 0.0 ? std::clamp(intersection / uni, 0.0, 1.0) : 0.0;
  return r;
}

// Objectron's robust Sutherland-Hodgman step (iou.py _clip_poly), with its
// thickness classification: 1 in front (inside), 0 on, -1 behind.
std::vector<Vec3> ObjectronClip(const std::vector<Vec3>& poly, double plane_value, double normal, int axis,
                                double eps) {
  std::vector<Vec3> result;
  if (poly.size() <= 1) return result;
  auto classify = [&](const Vec3& p) {
    const double s = normal * (p[axis] - plane_value);
    return s > eps ? 1 : (s < -eps ? -1 : 0);
  };
  auto intersect = [&](const Vec3& prev, const Vec3& cur) {
    const double alpha = (cur[axis] - plane_value) / (cur[axis] - prev[axis]);
    return Vec3(alpha * prev + (1.0 - alpha) * cur);
  };
  bool in_plane = true;
  const size_t n = poly.size();
  for (size_t i = 0; i < n; ++i) {
    const Vec3& cur = poly[i];
    const Vec3& prev = poly[(i + n - 1) % n];
    const int d1 = classify(prev);
    const int d2 = classify(cur);
    if (d2 == -1) {
      in_plane = false;
      if (d1 == 1) {
        result.push_back(intersect(prev, cur));
      } else if (d1 == 0) {
        if (result.empty() || result.back() != prev) result.push_back(prev);
      }
    } else if (d2 == 1) {
      in_plane = false;
      if (d1 == -1) {
        result.push_back(intersect(prev, cur));
      } else if (d1 == 0) {
        if (result.empty() || result.back() != prev) result.push_back(prev);
      }
      result.push_back(cur);
    } else if (d1 != 0) {
      result.push_back(cur);
    }
  }
  return in_plane ? poly : result;
}

// Objectron's _compute_intersection_points(src, template), appending in the
// common (target) frame.
void ObjectronPass(const PreparedBox& src, const PreparedBox& tmpl, double eps, std::vector<Vec3>* out) {
  const Mat3 m = src.r.transpose() * tmpl.r;
  const Vec3 d = src.r.transpose() * (tmpl.t - src.t);
  std::array<Vec3, 9> kp;
  kp[0] = d;
  for (int j = 0; j < 8; ++j) kp[j + 1] = m * LocalCorner(tmpl.half, j) + d;
  for (int f = 0; f < 6; ++f) {
    std::vector<Vec3> poly;
    for (int q = 0; q < 4; ++q) poly.push_back(kp[kCuboidFaces[f][q]]);
    for (int axis = 0; axis < 3; ++axis) {
      poly = ObjectronClip(poly, -src.half[axis], 1.0, axis, eps);
      poly = ObjectronClip(poly, src.half[axis], -1.0, axis, eps);
    }
    for (const Vec3& p : poly) out->push_back(src.r * p + src.t);
  }
  for (int i = 0; i < 9; ++i) {
    const Vec3& p = kp[i];
    bool inside = true;
    for (int axis = 0; axis < 3; ++axis) inside = inside && !(std::abs(p[axis]) > src.half[axis]);
    if (inside) out->push_back(src.r * p + src.t);
  }
}

Iou3dResult QhullIou(const Box3& a, const Box3& b, const Iou3dOptions& options, Iou3dResult r) {
  const std::vector<Vec3> points = ObjectronIntersectionPoints(a, b, options.plane_thickness);
  if (points.empty()) return Finalise(r, 0.0);
  double volume = 0.0;
  if (!QhullVolume(points, &volume)) {
    r.status = Iou3dStatus::kHullFailed;
    r.message = Iou3dStatusMessage(r.status);
    return Finalise(r, 0.0);
  }
  return Finalise(r, volume);
}

}  // namespace

std::vector<Vec3> ObjectronIntersectionPoints(const Box3& a, const Box3& b, double plane_thickness) {
  std::vector<Vec3> points;
  if (Validate(a, b, plane_thickness) != Iou3dStatus::kOk) return points;
  const PreparedBox pa = Prepare(a), pb = Prepare(b);
  ObjectronPass(pa, pb, plane_thickness, &points);
  ObjectronPass(pb, pa, plane_thickness, &points);
  return points;
}

Iou3dResult Iou3d(const Box3& a, const Box3& b, const Iou3dOptions& options) {
  Iou3dResult r;
  const double eps = options.plane_thickness;
  r.status = Validate(a, b, eps);
  if (r.status != Iou3dStatus::kOk) {
    r.message = Iou3dStatusMessage(r.status);
    if (r.status == Iou3dStatus::kDegenerateBox) {
      r.volume_a = std::max(0.0, a.dims.prod());
      r.volume_b = std::max(0.0, b.dims.prod());
    }
    return r;
  }
  r.volume_a = a.dims.prod();
  r.volume_b = b.dims.prod();
  if (options.method == IouVolumeMethod::kQhull) return QhullIou(a, b, options, r);

  const PreparedBox pa = Prepare(a), pb = Prepare(b);
  // Disjoint by bounding spheres.
  if ((pa.t - pb.t).norm() > pa.half.norm() + pb.half.norm() + eps) return Finalise(r, 0.0);

  // Fast exact cases from the corners of each box in the other's frame: separated
  // by (or touching) one slab plane -> I = 0; contained -> I = the smaller volume.
  const OtherInSource b_in_a = SeeFrom(pa, pb, eps);
  if (b_in_a.separated) return Finalise(r, 0.0);
  if (b_in_a.contained) return Finalise(r, r.volume_b);
  const OtherInSource a_in_b = SeeFrom(pb, pa, eps);
  if (a_in_b.separated) return Finalise(r, 0.0);
  if (a_in_b.contained) return Finalise(r, r.volume_a);

  std::array<bool, 6> marks{};
  double sum = 0.0;
  PassOutcome o1 = ClosedFormPass(pa, b_in_a, Vec3::Zero(), true, &marks, &sum);
  if (o1 == PassOutcome::kContact) return Finalise(r, 0.0);
  PassOutcome o2 = PassOutcome::kOk;
  if (o1 == PassOutcome::kOk) {
    const Vec3 origin_b = pb.r.transpose() * (pa.t - pb.t);
    o2 = ClosedFormPass(pb, a_in_b, origin_b, false, &marks, &sum);
    if (o2 == PassOutcome::kContact) return Finalise(r, 0.0);
  }
  if (o1 == PassOutcome::kOverflow || o2 == PassOutcome::kOverflow) return QhullIou(a, b, options, r);
  return Finalise(r, -sum / 6.0);
}

Iou3dResult Iou3dKeypoints(const Keypoints3& a, const Keypoints3& b, const Iou3dOptions& options) {
  for (int i = 0; i < kNumKeypoints; ++i) {
    if (!a[i].allFinite() || !b[i].allFinite()) {
      Iou3dResult r;
      r.status = Iou3dStatus::kNonFinite;
      r.message = Iou3dStatusMessage(r.status);
      return r;
    }
  }
  return Iou3d(FitBox(a), FitBox(b), options);
}

Box3 RotateBoxAboutUp(const Box3& box, double angle_rad) {
  Box3 out = box;
  const Eigen::Quaterniond qy(std::cos(0.5 * angle_rad), 0.0, std::sin(0.5 * angle_rad), 0.0);
  out.target_from_box.rotation = (box.target_from_box.rotation * qy).normalized();
  return out;
}

SymmetricIouResult SymmetricIou3d(const Box3& pred, const Box3& gt, int rotations,
                                  const Iou3dOptions& options) {
  CPSIM_CHECK(rotations >= 1, "SymmetricIou3d: rotations must be >= 1");
  SymmetricIouResult out;
  out.best = Iou3d(pred, gt, options);
  out.best_box = pred;
  if (rotations == 1 || (!out.best.ok() && out.best.status != Iou3dStatus::kHullFailed)) return out;
  std::vector<Iou3dResult> results(static_cast<size_t>(rotations));
  results[0] = out.best;
  double max_iou = out.best.iou;
  for (int i = 1; i < rotations; ++i) {
    const double angle = 2.0 * M_PI * static_cast<double>(i) / static_cast<double>(rotations);
    results[i] = Iou3d(RotateBoxAboutUp(pred, angle), gt, options);
    max_iou = std::max(max_iou, results[i].iou);
  }
  // Among the rotations within kSymmetricIouTieTolerance of the best IoU, the one
  // whose orientation is nearest the GT's (then the lowest index).
  double best_angle_to_gt = INFINITY;
  for (int i = 0; i < rotations; ++i) {
    if (results[i].iou < max_iou - kSymmetricIouTieTolerance) continue;
    const double angle = 2.0 * M_PI * static_cast<double>(i) / static_cast<double>(rotations);
    const Box3 rotated = i == 0 ? pred : RotateBoxAboutUp(pred, angle);
    const double to_gt = RotationAngle(rotated.target_from_box.rotation, gt.target_from_box.rotation);
    if (to_gt < best_angle_to_gt) {
      best_angle_to_gt = to_gt;
      out.best = results[i];
      out.best_index = i;
      out.best_angle_rad = i == 0 ? 0.0 : angle;
      out.best_box = rotated;
    }
  }
  return out;
}

}  // namespace cpsim
