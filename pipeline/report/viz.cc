#include "pipeline/report/viz.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/cuboid.h"
#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/eval/iou3d.h"

namespace cpsim {
namespace {

const cv::Scalar kGreen(60, 200, 60);
const cv::Scalar kBlue(230, 120, 30);
const cv::Scalar kOrange(0, 150, 255);
const cv::Scalar kGrey(150, 150, 150);
const cv::Scalar kWhite(255, 255, 255);
const cv::Scalar kBlack(0, 0, 0);

cv::Point Px(const Vec2& p, double scale) {
  return cv::Point(static_cast<int>(std::lround(p.x() * scale)),
                   static_cast<int>(std::lround(p.y() * scale)));
}

bool Drawable(const Vec2& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::abs(p.x()) < 1e5 && std::abs(p.y()) < 1e5;
}

void Label(cv::Mat* image, const std::string& text, cv::Point at, const cv::Scalar& color,
           double size = 0.45) {
  int baseline = 0;
  const cv::Size s = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, size, 1, &baseline);
  // Keep the whole label inside the picture (a label at a box's right edge would be cut off).
  at.x = std::clamp(at.x, 1, std::max(1, image->cols - s.width - 2));
  at.y = std::clamp(at.y, s.height + 2, std::max(s.height + 2, image->rows - baseline - 2));
  cv::rectangle(*image, cv::Rect(at.x - 1, at.y - s.height - 2, s.width + 2, s.height + baseline + 3), kBlack,
                cv::FILLED);
  cv::putText(*image, text, at, cv::FONT_HERSHEY_SIMPLEX, size, color, 1, cv::LINE_AA);
}

std::string Dims(const Vec3& r) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.2f/1/%.2f", r.x(), r.z());
  return buf;
}

void DrawCuboidScaled(cv::Mat* image, const Keypoints2& kps, const cv::Scalar& color, int thickness,
                      double scale) {
  for (const auto& e : kCuboidEdges) {
    if (!Drawable(kps[e[0]]) || !Drawable(kps[e[1]])) continue;
    cv::line(*image, Px(kps[e[0]], scale), Px(kps[e[1]], scale), color, thickness, cv::LINE_AA);
  }
  // Front face (+z) thicker.
  const auto& front = kCuboidFaces[4];
  for (int c = 0; c < 4; ++c) {
    const Vec2& a = kps[front[c]];
    const Vec2& b = kps[front[(c + 1) % 4]];
    if (Drawable(a) && Drawable(b))
      cv::line(*image, Px(a, scale), Px(b, scale), color, thickness + 2, cv::LINE_AA);
  }
  // Top face (+y) cross.
  const auto& top = kCuboidFaces[2];
  if (Drawable(kps[top[0]]) && Drawable(kps[top[2]])) {
    cv::line(*image, Px(kps[top[0]], scale), Px(kps[top[2]], scale), color, 1, cv::LINE_AA);
  }
  if (Drawable(kps[top[1]]) && Drawable(kps[top[3]])) {
    cv::line(*image, Px(kps[top[1]], scale), Px(kps[top[3]], scale), color, 1, cv::LINE_AA);
  }
}

}  // namespace

void DrawCuboid(cv::Mat* image, const Keypoints2& kps, const cv::Scalar& color, int thickness) {
  DrawCuboidScaled(image, kps, color, thickness, 1.0);
}

cv::Mat DrawOverlay(const cv::Mat& image_bgr, const FrameAnnotation& gt, const FramePrediction* prediction,
                    const OverlayOptions& options) {
  cv::Mat out;
  if (options.scale != 1.0) {
    cv::resize(image_bgr, out, cv::Size(), options.scale, options.scale, cv::INTER_AREA);
  } else {
    out = image_bgr.clone();
  }
  const double s = options.scale;
  for (const auto& o : gt.objects) {
    if (!o.is_target && options.show_targets_only) continue;
    DrawCuboidScaled(&out, o.keypoints_2d, o.is_target ? kGreen : kGrey, o.is_target ? 2 : 1, s);
    if (options.label_keypoints && o.is_target) {
      for (int i = 0; i < kNumKeypoints; ++i) {
        Label(&out, std::to_string(i), Px(o.keypoints_2d[i], s) + cv::Point(4, -4), kGreen, 0.4);
      }
    }
    if (o.is_target) {
      Label(&out,
            "GT " + Dims(o.relative_dims) + " vis " +
                std::to_string(static_cast<int>(100 * o.visible_fraction)) + "%",
            Px(o.keypoints_2d[0], s) + cv::Point(6, 14), kGreen);
    }
  }
  if (prediction != nullptr) {
    for (const auto& p : prediction->objects) {
      for (int j = 0; j < kNumVertices; ++j) {
        const Vec2& d = p.kps_displacement_mean[j];
        if (Drawable(d)) cv::circle(out, Px(d, s), 4, kBlue, 1, cv::LINE_AA);
        const Vec2& h = p.kps_heatmap_mean[j];
        if (h.x() != kInvalidKeypoint && Drawable(h)) {
          const cv::Point c = Px(h, s);
          cv::line(out, c + cv::Point(-4, -4), c + cv::Point(4, 4), kOrange, 2, cv::LINE_AA);
          cv::line(out, c + cv::Point(-4, 4), c + cv::Point(4, -4), kOrange, 2, cv::LINE_AA);
        }
      }
      char text[160];
      if (p.PoseOk()) {
        DrawCuboidScaled(&out, p.kps_pnp, kBlue, 2, s);
        // IoU with the nearest target by 3D centre distance.
        double best_iou = 0.0;
        for (const auto& o : gt.objects) {
          if (!o.is_target) continue;
          const Iou3dResult r = Iou3dKeypoints(p.kps_3d_cam, o.keypoints_3d);
          if (r.ok()) best_iou = std::max(best_iou, r.iou);
        }
        std::snprintf(text, sizeof(text), "pred %.2f %s IoU %.2f%s", p.score, Dims(p.obj_scale).c_str(),
                      best_iou, p.scale_ok ? "" : " (no scale)");
      } else {
        std::snprintf(text, sizeof(text), "pred %.2f %s pose %s", p.score, Dims(p.obj_scale).c_str(),
                      PoseStatusName(p.pose_status).c_str());
      }
      Label(&out, text, Px(Vec2(p.bbox.x_min, p.bbox.y_min), s) + cv::Point(0, -4), kBlue);
    }
  }
  Label(&out, gt.category + " frame " + std::to_string(gt.frame_index), cv::Point(6, 18), kWhite, 0.5);
  return out;
}

cv::Mat ContactSheet(const std::vector<cv::Mat>& images, const std::vector<std::string>& captions,
                     int columns, int tile_width) {
  CPSIM_CHECK(!images.empty() && columns > 0 && tile_width > 0, "ContactSheet arguments");
  int tile_height = 0;
  for (const auto& im : images) {
    tile_height =
        std::max(tile_height, static_cast<int>(std::lround(double(im.rows) * tile_width / im.cols)));
  }
  const int caption_h = 22;
  const int cols = std::min<int>(columns, static_cast<int>(images.size()));
  const int rows = static_cast<int>((images.size() + cols - 1) / cols);
  cv::Mat sheet(rows * (tile_height + caption_h), cols * tile_width, CV_8UC3, cv::Scalar(40, 40, 40));
  for (size_t i = 0; i < images.size(); ++i) {
    const int r = static_cast<int>(i) / cols;
    const int c = static_cast<int>(i) % cols;
    cv::Mat tile;
    const int h = static_cast<int>(std::lround(double(images[i].rows) * tile_width / images[i].cols));
    cv::resize(images[i], tile, cv::Size(tile_width, h), 0, 0, cv::INTER_AREA);
    tile.copyTo(sheet(cv::Rect(c * tile_width, r * (tile_height + caption_h), tile_width, h)));
    if (i < captions.size()) {
      cv::putText(sheet, captions[i],
                  cv::Point(c * tile_width + 4, r * (tile_height + caption_h) + tile_height + 16),
                  cv::FONT_HERSHEY_SIMPLEX, 0.5, kWhite, 1, cv::LINE_AA);
    }
  }
  return sheet;
}

cv::Mat RenderLinePlot(const LinePlot& plot, int width, int height) {
  cv::Mat img(height, width, CV_8UC3, kWhite);
  const int left = 64, right = 150, top = 36, bottom = 52;
  const int pw = width - left - right, ph = height - top - bottom;
  double x_min = 1e300, x_max = -1e300, y_min = plot.y_min, y_max = plot.y_max;
  bool auto_y = !(plot.y_max > plot.y_min);
  if (auto_y) {
    y_min = 1e300;
    y_max = -1e300;
  }
  for (const auto& s : plot.series) {
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x_min = std::min(x_min, s.x[i]);
      x_max = std::max(x_max, s.x[i]);
      if (auto_y) {
        y_min = std::min(y_min, s.y[i]);
        y_max = std::max(y_max, s.y[i]);
      }
    }
  }
  if (!(x_max > x_min)) {
    x_min = 0;
    x_max = 1;
  }
  if (!(y_max > y_min)) {
    y_min = auto_y ? y_min - 0.5 : 0;
    y_max = y_min + 1;
  }
  auto X = [&](double x) { return left + static_cast<int>(std::lround((x - x_min) / (x_max - x_min) * pw)); };
  auto Y = [&](double y) {
    return top + ph - static_cast<int>(std::lround((y - y_min) / (y_max - y_min) * ph));
  };
  // Grid and ticks.
  for (int t = 0; t <= 5; ++t) {
    const double yv = y_min + (y_max - y_min) * t / 5.0;
    const double xv = x_min + (x_max - x_min) * t / 5.0;
    cv::line(img, cv::Point(left, Y(yv)), cv::Point(left + pw, Y(yv)), cv::Scalar(225, 225, 225), 1);
    cv::line(img, cv::Point(X(xv), top), cv::Point(X(xv), top + ph), cv::Scalar(225, 225, 225), 1);
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.3g", yv);
    cv::putText(img, buf, cv::Point(8, Y(yv) + 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, kBlack, 1, cv::LINE_AA);
    std::snprintf(buf, sizeof(buf), "%.3g", xv);
    cv::putText(img, buf, cv::Point(X(xv) - 12, top + ph + 18), cv::FONT_HERSHEY_SIMPLEX, 0.4, kBlack, 1,
                cv::LINE_AA);
  }
  cv::rectangle(img, cv::Rect(left, top, pw, ph), kBlack, 1);
  cv::putText(img, plot.title, cv::Point(left, 22), cv::FONT_HERSHEY_SIMPLEX, 0.55, kBlack, 1, cv::LINE_AA);
  cv::putText(img, plot.x_label, cv::Point(left + pw / 2 - 40, height - 12), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              kBlack, 1, cv::LINE_AA);
  cv::putText(img, plot.y_label, cv::Point(8, top - 8), cv::FONT_HERSHEY_SIMPLEX, 0.45, kBlack, 1,
              cv::LINE_AA);
  static const cv::Scalar palette[] = {{180, 119, 31},  {14, 127, 255}, {44, 160, 44},   {40, 39, 214},
                                       {189, 103, 148}, {75, 86, 140},  {194, 119, 227}, {127, 127, 127},
                                       {34, 189, 188},  {207, 190, 23}};
  for (size_t k = 0; k < plot.series.size(); ++k) {
    const auto& s = plot.series[k];
    const cv::Scalar color = palette[k % 10];
    cv::Point prev;
    bool have_prev = false;
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
        have_prev = false;
        continue;
      }
      const cv::Point p(X(s.x[i]), Y(s.y[i]));
      if (have_prev) cv::line(img, prev, p, color, 2, cv::LINE_AA);
      cv::circle(img, p, 3, color, cv::FILLED, cv::LINE_AA);
      prev = p;
      have_prev = true;
    }
    const int ly = top + 14 + 18 * static_cast<int>(k);
    cv::line(img, cv::Point(left + pw + 10, ly - 4), cv::Point(left + pw + 30, ly - 4), color, 2,
             cv::LINE_AA);
    cv::putText(img, s.name, cv::Point(left + pw + 34, ly), cv::FONT_HERSHEY_SIMPLEX, 0.4, kBlack, 1,
                cv::LINE_AA);
  }
  return img;
}

void WritePng(const std::string& file, const cv::Mat& image) {
  std::vector<std::uint8_t> bytes;
  if (!cv::imencode(".png", image, bytes, {cv::IMWRITE_PNG_COMPRESSION, 3})) {
    throw InputError(file, "", "an image that can be encoded as PNG");
  }
  WriteFileAtomic(file, std::string(bytes.begin(), bytes.end()));
}

}  // namespace cpsim
