#include "pipeline/heads/heads_viz.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>

#include "pipeline/core/error.h"

namespace cpsim {

cv::Mat RenderHeatmaps(const Heads& heads, int cell_pixels, const cv::Mat* image_bgr) {
  CPSIM_CHECK(cell_pixels >= 1 && cell_pixels <= 64, "cell_pixels in [1, 64]");
  const int gw = heads.grid_width(), gh = heads.grid_height();
  cv::Mat grid(gh, gw, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::Mat under;
  if (image_bgr != nullptr && !image_bgr->empty()) {
    cv::warpAffine(*image_bgr, under, heads.transform.ImageToGridMatrix(), cv::Size(gw, gh), cv::INTER_AREA,
                   cv::BORDER_CONSTANT, cv::Scalar(0, 0, 0));
  }
  for (int y = 0; y < gh; ++y) {
    for (int x = 0; x < gw; ++x) {
      float c = 0.0f, v = 0.0f;
      for (int k = 0; k < heads.hm.channels(); ++k) c = std::max(c, heads.hm.at(k, y, x));
      for (int j = 0; j < heads.hm_hp.channels(); ++j) v = std::max(v, heads.hm_hp.at(j, y, x));
      cv::Vec3b px(0, static_cast<unsigned char>(std::clamp(v, 0.0f, 1.0f) * 255.0f),
                   static_cast<unsigned char>(std::clamp(c, 0.0f, 1.0f) * 255.0f));
      if (!under.empty()) {
        const cv::Vec3b u = under.at<cv::Vec3b>(y, x);
        for (int ch = 0; ch < 3; ++ch) px[ch] = static_cast<unsigned char>(std::min(255, px[ch] + u[ch] / 3));
      }
      grid.at<cv::Vec3b>(y, x) = px;
    }
  }
  cv::Mat out;
  cv::resize(grid, out, cv::Size(gw * cell_pixels, gh * cell_pixels), 0, 0, cv::INTER_NEAREST);
  return out;
}

}  // namespace cpsim
