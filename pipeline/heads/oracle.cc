#include "pipeline/heads/oracle.h"

#include <algorithm>
#include <cfloat>
#include <cmath>

#include "pipeline/core/cuboid.h"
#include "pipeline/core/error.h"

namespace cpsim {

void OracleOptions::Check() const {
  const std::string src = "oracle options";
  if (!(min_overlap > 0.0 && min_overlap < 1.0)) {
    throw InputError(src, "key 'min_overlap'",
                     "expected a value in (0, 1), got " + std::to_string(min_overlap));
  }
  if (fill_radius < -1 || fill_radius > 64) {
    throw InputError(src, "key 'fill_radius'",
                     "expected an integer in [-1, 64], got " + std::to_string(fill_radius));
  }
  if (num_classes < 1 || num_classes > 1000) {
    throw InputError(src, "key 'num_classes'",
                     "expected an integer in [1, 1000], got " + std::to_string(num_classes));
  }
}

double GaussianRadius(double height, double width, double min_overlap) {
  const double a1 = 1.0;
  const double b1 = height + width;
  const double c1 = width * height * (1.0 - min_overlap) / (1.0 + min_overlap);
  const double sq1 = std::sqrt(b1 * b1 - 4.0 * a1 * c1);
  const double r1 = (b1 + sq1) / 2.0;
  const double a2 = 4.0;
  const double b2 = 2.0 * (height + width);
  const double c2 = (1.0 - min_overlap) * width * height;
  const double sq2 = std::sqrt(b2 * b2 - 4.0 * a2 * c2);
  const double r2 = (b2 + sq2) / 2.0;
  const double a3 = 4.0 * min_overlap;
  const double b3 = -2.0 * min_overlap * (height + width);
  const double c3 = (min_overlap - 1.0) * width * height;
  const double sq3 = std::sqrt(b3 * b3 - 4.0 * a3 * c3);
  const double r3 = (b3 + sq3) / 2.0;
  return std::min({r1, r2, r3});
}

namespace {

double Sigma(int radius) { return (2.0 * radius + 1.0) / 6.0; }

// Gaussian value of the kernel at integer offset (dx, dy), CenterNet's
// gaussian2D including its "below eps * max -> 0" cut (never active for the
// kernel's own window, kept for fidelity).
double Kernel(int dx, int dy, double sigma) {
  const double h =
      std::exp(-(static_cast<double>(dx) * dx + static_cast<double>(dy) * dy) / (2.0 * sigma * sigma));
  return h < DBL_EPSILON ? 0.0 : h;
}

Vec2 FloorVec(const Vec2& p) { return {std::floor(p.x()), std::floor(p.y())}; }

}  // namespace

void DrawGaussian(Tensor3f& map, int channel, int cx, int cy, int radius, double peak) {
  CPSIM_CHECK(radius >= 0, "radius >= 0");
  const int w = map.width(), h = map.height();
  if (cx < 0 || cy < 0 || cx >= w || cy >= h) return;
  const double sigma = Sigma(radius);
  const int left = std::min(cx, radius), right = std::min(w - cx, radius + 1);
  const int top = std::min(cy, radius), bottom = std::min(h - cy, radius + 1);
  for (int dy = -top; dy < bottom; ++dy) {
    for (int dx = -left; dx < right; ++dx) {
      float& v = map.at(channel, cy + dy, cx + dx);
      const float g = static_cast<float>(Kernel(dx, dy, sigma) * peak);
      v = std::max(v, g);
    }
  }
}

std::vector<ObjectTarget> OracleTargets(const FrameAnnotation& frame, const LetterboxTransform& transform,
                                        const OracleOptions& options) {
  options.Check();
  const Intrinsics& K = frame.intrinsics;
  if (K.width != transform.image_width() || K.height != transform.image_height()) {
    throw InputError("frame " + std::to_string(frame.frame_index), "key 'intrinsics'",
                     "expected the image size " + std::to_string(transform.image_width()) + "x" +
                         std::to_string(transform.image_height()) + " of the head transform, got " +
                         std::to_string(K.width) + "x" + std::to_string(K.height));
  }
  const double gw = transform.grid_width(), gh = transform.grid_height();
  std::vector<ObjectTarget> targets;
  for (size_t oi = 0; oi < frame.objects.size(); ++oi) {
    const ObjectAnnotation& o = frame.objects[oi];
    if (!o.is_target) continue;
    bool behind = false;
    for (int i = 0; i < kNumKeypoints; ++i) {
      if (!(o.keypoints_3d[static_cast<size_t>(i)].z() > 0.0)) behind = true;
    }
    if (behind) continue;
    ObjectTarget t;
    t.object_index = static_cast<int>(oi);
    t.instance_id = o.instance_id;
    t.class_id = 0;
    int corners_in = 0;
    std::array<Vec2, kNumVertices> grid_pts = ZeroArray<Vec2, kNumVertices>();
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    for (int j = 0; j < kNumVertices; ++j) {
      const Vec2& px = o.keypoints_2d[static_cast<size_t>(j + 1)];
      const bool in_image = K.Contains(px);
      corners_in += in_image ? 1 : 0;
      Vec2 g = transform.ImageToGrid(px);
      x0 = std::min(x0, g.x());
      y0 = std::min(y0, g.y());
      x1 = std::max(x1, g.x());
      y1 = std::max(y1, g.y());
      t.vertex_in_image[static_cast<size_t>(j)] = in_image;
      t.vertex_in_grid[static_cast<size_t>(j)] = transform.InGrid(g);
      grid_pts[static_cast<size_t>(j)] = g;
    }
    if (!K.Contains(o.keypoints_2d[0]) && corners_in <= 4) continue;
    t.box = Box2{std::clamp(x0, 0.0, gw - 1), std::clamp(y0, 0.0, gh - 1), std::clamp(x1, 0.0, gw - 1),
                 std::clamp(y1, 0.0, gh - 1)};
    const double bw = t.box.Width(), bh = t.box.Height();
    if (!(bw > 0.0 && bh > 0.0)) continue;
    t.radius =
        std::max(0, static_cast<int>(GaussianRadius(std::ceil(bh), std::ceil(bw), options.min_overlap)));
    t.center = t.box.Center();
    t.peak_center = t.center;
    t.peak = 1.0;
    t.has_peak = true;
    t.wh = Vec2(bw, bh);
    t.hps_origin = FloorVec(t.center);
    for (int j = 0; j < kNumVertices; ++j) {
      const size_t js = static_cast<size_t>(j);
      Vec2 p = grid_pts[js];
      if (options.reference_truncation) p = Vec2(std::trunc(p.x()), std::trunc(p.y()));
      t.displacement[js] = p;
      VertexTarget& v = t.vertices[js];
      v.has_peak = t.vertex_in_image[js] && t.vertex_in_grid[js];
      v.position = p;
      v.peak = 1.0;
    }
    t.scale = RelativeDims(o.dims);
    targets.push_back(t);
  }
  return targets;
}

namespace {

bool CellInGrid(const Vec2& cell, int gw, int gh) {
  return cell.x() >= 0 && cell.y() >= 0 && cell.x() < gw && cell.y() < gh;
}

void WriteCentreCell(Heads& h, const ObjectTarget& t, int x, int y) {
  const Vec2 cell = FloorVec(t.peak_center);
  h.wh.at(0, y, x) = static_cast<float>(t.wh.x());
  h.wh.at(1, y, x) = static_cast<float>(t.wh.y());
  h.reg.at(0, y, x) = static_cast<float>(t.peak_center.x() - cell.x());
  h.reg.at(1, y, x) = static_cast<float>(t.peak_center.y() - cell.y());
  for (int j = 0; j < kNumVertices; ++j) {
    const Vec2 d = t.displacement[static_cast<size_t>(j)] - t.hps_origin;
    h.hps.at(2 * j, y, x) = static_cast<float>(d.x());
    h.hps.at(2 * j + 1, y, x) = static_cast<float>(d.y());
  }
  for (int k = 0; k < 3; ++k) h.scale.at(k, y, x) = static_cast<float>(t.scale[k]);
}

void WriteOffsetCell(Heads& h, const Vec2& pos, int x, int y) {
  const Vec2 cell = FloorVec(pos);
  h.hp_offset.at(0, y, x) = static_cast<float>(pos.x() - cell.x());
  h.hp_offset.at(1, y, x) = static_cast<float>(pos.y() - cell.y());
}

}  // namespace

Heads PaintTargets(const std::vector<ObjectTarget>& targets, const LetterboxTransform& transform,
                   const OracleOptions& options) {
  options.Check();
  Heads h = Heads::Zeros(transform, options.num_classes);
  const int gw = transform.grid_width(), gh = transform.grid_height();
  // Heatmaps.
  for (const ObjectTarget& t : targets) {
    CPSIM_CHECK(t.class_id >= 0 && t.class_id < options.num_classes, "class id out of range");
    if (t.has_peak) {
      const Vec2 c = FloorVec(t.peak_center);
      if (CellInGrid(c, gw, gh)) {
        DrawGaussian(h.hm, t.class_id, static_cast<int>(c.x()), static_cast<int>(c.y()), t.radius, t.peak);
      }
    }
    for (int j = 0; j < kNumVertices; ++j) {
      const VertexTarget& v = t.vertices[static_cast<size_t>(j)];
      if (!v.has_peak) continue;
      const Vec2 c = FloorVec(v.position);
      if (!CellInGrid(c, gw, gh)) continue;
      DrawGaussian(h.hm_hp, j, static_cast<int>(c.x()), static_cast<int>(c.y()), t.radius, v.peak);
    }
  }
  // Regression maps: footprint fill by Gaussian ownership, then exact cells.
  const size_t plane = static_cast<size_t>(gw) * static_cast<size_t>(gh);
  if (options.fill_radius >= 0) {
    std::vector<double> owner(plane, -1.0), owner_hp(plane, -1.0);
    for (const ObjectTarget& t : targets) {
      const double sigma = Sigma(t.radius);
      const int R = std::max(t.radius, options.fill_radius);
      if (t.has_peak) {
        const Vec2 c = FloorVec(t.peak_center);
        if (CellInGrid(c, gw, gh)) {
          const int cx = static_cast<int>(c.x()), cy = static_cast<int>(c.y());
          for (int y = std::max(0, cy - R); y <= std::min(gh - 1, cy + R); ++y) {
            for (int x = std::max(0, cx - R); x <= std::min(gw - 1, cx + R); ++x) {
              const double wgt = t.peak * Kernel(x - cx, y - cy, sigma);
              double& own = owner[static_cast<size_t>(y) * static_cast<size_t>(gw) + static_cast<size_t>(x)];
              if (wgt > own) {
                own = wgt;
                WriteCentreCell(h, t, x, y);
              }
            }
          }
        }
      }
      for (int j = 0; j < kNumVertices; ++j) {
        const VertexTarget& v = t.vertices[static_cast<size_t>(j)];
        if (!v.has_peak) continue;
        const Vec2 c = FloorVec(v.position);
        if (!CellInGrid(c, gw, gh)) continue;
        const int cx = static_cast<int>(c.x()), cy = static_cast<int>(c.y());
        for (int y = std::max(0, cy - R); y <= std::min(gh - 1, cy + R); ++y) {
          for (int x = std::max(0, cx - R); x <= std::min(gw - 1, cx + R); ++x) {
            const double wgt = v.peak * Kernel(x - cx, y - cy, sigma);
            double& own = owner_hp[static_cast<size_t>(y) * static_cast<size_t>(gw) + static_cast<size_t>(x)];
            if (wgt > own) {
              own = wgt;
              WriteOffsetCell(h, v.position, x, y);
            }
          }
        }
      }
    }
  }
  for (const ObjectTarget& t : targets) {
    if (t.has_peak) {
      const Vec2 c = FloorVec(t.peak_center);
      if (CellInGrid(c, gw, gh)) WriteCentreCell(h, t, static_cast<int>(c.x()), static_cast<int>(c.y()));
    }
    for (int j = 0; j < kNumVertices; ++j) {
      const VertexTarget& v = t.vertices[static_cast<size_t>(j)];
      if (!v.has_peak) continue;
      const Vec2 c = FloorVec(v.position);
      if (CellInGrid(c, gw, gh))
        WriteOffsetCell(h, v.position, static_cast<int>(c.x()), static_cast<int>(c.y()));
    }
  }
  return h;
}

Heads EncodeOracle(const FrameAnnotation& frame, const LetterboxTransform& transform,
                   const OracleOptions& options) {
  return PaintTargets(OracleTargets(frame, transform, options), transform, options);
}

}  // namespace cpsim
