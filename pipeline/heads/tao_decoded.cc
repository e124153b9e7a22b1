#include "pipeline/heads/tao_decoded.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "pipeline/core/error.h"
#include "pipeline/core/prediction.h"
#include "pipeline/heads/heads.h"

namespace cpsim {

bool TaoDecodedRow::operator==(const TaoDecodedRow& o) const {
  return score == o.score && class_id == o.class_id && bbox.x_min == o.bbox.x_min &&
         bbox.y_min == o.bbox.y_min && bbox.x_max == o.bbox.x_max && bbox.y_max == o.bbox.y_max &&
         kps == o.kps && kps_displacement_mean == o.kps_displacement_mean &&
         kps_heatmap_mean == o.kps_heatmap_mean && obj_scale == o.obj_scale;
}

int TaoDecodedRows::num_classes() const {
  int n = 1;
  for (const auto& r : rows) n = std::max(n, r.class_id + 1);
  return n;
}

namespace {
bool Has(const std::vector<std::string>& outputs, const char* name) {
  return std::find(outputs.begin(), outputs.end(), name) != outputs.end();
}
}  // namespace

bool IsTaoDecodedLayout(const std::vector<std::string>& outputs) {
  return MissingTaoOutputs(outputs).empty();
}

bool LooksLikeTaoDecodedLayout(const std::vector<std::string>& outputs) {
  for (const char* n : {"bboxes", "obj_scale", "kps_displacement_mean", "kps_heatmap_mean"}) {
    if (Has(outputs, n)) return true;
  }
  return false;
}

std::string MissingTaoOutputs(const std::vector<std::string>& outputs) {
  std::string missing;
  for (const char* n : kTaoOutputNames) {
    if (!Has(outputs, n)) missing += (missing.empty() ? "" : ", ") + std::string(n);
  }
  return missing;
}

TaoDecodedRows ReadTaoDecodedOutputs(const std::vector<cv::Mat>& outs, const std::string& file) {
  CPSIM_CHECK(outs.size() == static_cast<size_t>(kTaoNumOutputs), "one cv::Mat per decoded output");
  int rows = -1;
  std::array<const float*, kTaoNumOutputs> data{};
  std::vector<cv::Mat> cont(outs.size());
  for (int i = 0; i < kTaoNumOutputs; ++i) {
    const cv::Mat& m = outs[static_cast<size_t>(i)];
    const std::string where = std::string("output '") + kTaoOutputNames[static_cast<size_t>(i)] + "'";
    const int width = kTaoOutputWidths[static_cast<size_t>(i)];
    std::string shape;
    for (int d = 0; d < m.dims; ++d) shape += (d ? "x" : "") + std::to_string(m.size[d]);
    if (m.dims != 3 || m.size[0] != 1 || m.size[2] != width || m.type() != CV_32F || m.size[1] < 1 ||
        m.size[1] > kTaoMaxRows) {
      throw InputError(file, where,
                       "expected a float32 [1, K, " + std::to_string(width) + "] output with K in [1, " +
                           std::to_string(kTaoMaxRows) + "] (the decoded layout), got " +
                           (shape.empty() ? "an empty tensor" : shape));
    }
    if (rows < 0) rows = m.size[1];
    if (m.size[1] != rows) {
      throw InputError(file, where,
                       "expected " + std::to_string(rows) + " rows like output 'bboxes', got " + shape);
    }
    cont[static_cast<size_t>(i)] = m.isContinuous() ? m : m.clone();
    data[static_cast<size_t>(i)] = cont[static_cast<size_t>(i)].ptr<float>();
  }
  auto value = [&](int out, int row, int k) -> double {
    const int width = kTaoOutputWidths[static_cast<size_t>(out)];
    const float v = data[static_cast<size_t>(out)]
                        [static_cast<size_t>(row) * static_cast<size_t>(width) + static_cast<size_t>(k)];
    const bool sentinel = out == 6 && v == static_cast<float>(kInvalidKeypoint);
    if (!std::isfinite(v) || (!sentinel && std::abs(v) > kMaxRegressionHeadValue)) {
      std::ostringstream s;
      s << "output '" << kTaoOutputNames[static_cast<size_t>(out)] << "' at (row " << row << ", " << k << ")";
      throw InputError(file, s.str(), "expected a finite value within +-1e6, got " + std::to_string(v));
    }
    return static_cast<double>(v);
  };
  TaoDecodedRows out;
  out.rows.resize(static_cast<size_t>(rows));
  for (int r = 0; r < rows; ++r) {
    TaoDecodedRow& row = out.rows[static_cast<size_t>(r)];
    const std::string at = " at (row " + std::to_string(r) + ")";
    row.score = value(1, r, 0);
    if (!(row.score >= 0.0 && row.score <= 1.0)) {
      throw InputError(file, "output 'scores'" + at,
                       "expected a score in [0, 1], got " + std::to_string(row.score));
    }
    const double cls = value(3, r, 0);
    if (!(cls >= 0.0 && cls < kTaoMaxClasses && cls == std::floor(cls))) {
      throw InputError(file, "output 'clses'" + at,
                       "expected an integer class index in [0, " + std::to_string(kTaoMaxClasses) +
                           "), got " + std::to_string(cls));
    }
    row.class_id = static_cast<int>(cls);
    row.bbox = Box2{value(0, r, 0), value(0, r, 1), value(0, r, 2), value(0, r, 3)};
    for (int j = 0; j < 8; ++j) {
      const size_t js = static_cast<size_t>(j);
      row.kps[js] = Vec2(value(2, r, 2 * j), value(2, r, 2 * j + 1));
      row.kps_displacement_mean[js] = Vec2(value(5, r, 2 * j), value(5, r, 2 * j + 1));
      const Vec2 h(value(6, r, 2 * j), value(6, r, 2 * j + 1));
      if ((h.x() == kInvalidKeypoint) != (h.y() == kInvalidKeypoint)) {
        throw InputError(
            file, "output 'kps_heatmap_mean'" + at,
            "expected both coordinates of vertex " + std::to_string(j) + " to be -10000 (none) or neither");
      }
      row.kps_heatmap_mean[js] = h;
    }
    row.obj_scale = Vec3(value(4, r, 0), value(4, r, 1), value(4, r, 2));
  }
  return out;
}

}  // namespace cpsim
