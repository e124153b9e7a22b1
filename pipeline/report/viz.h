// Pictures: frame overlays (ground truth and predictions), contact sheets and
// line plots, drawn with OpenCV (imgproc) into 8-bit BGR images.
// Colours (BGR): ground truth green, prediction blue, displacement keypoints
// blue circles, heatmap keypoints orange crosses. docs/cli.md ("show").
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/core/annotation.h"
#include "pipeline/core/prediction.h"

namespace cpsim {

// Draws the 12 edges of a projected cuboid (Objectron order); the front face
// (+z: keypoints 2, 4, 8, 6) is drawn thicker and the top face (+y) has a
// diagonal cross, so that flips and swapped axes are visible.
void DrawCuboid(cv::Mat* image, const Keypoints2& kps, const cv::Scalar& color, int thickness = 2);

struct OverlayOptions {
  bool show_targets_only = true;  // draw distractors' cuboids too when false (thin, grey)
  bool label_keypoints = false;   // write the keypoint indices next to the GT corners
  double scale = 1.0;             // resize the picture by this factor
};

// The frame's image with the ground-truth cuboids (green) and, if `prediction` is
// given, the predicted cuboids (blue, from kps_pnp) with their displacement (circles)
// and heatmap (crosses) keypoints, scores, IoU to the nearest GT and relative dims.
cv::Mat DrawOverlay(const cv::Mat& image_bgr, const FrameAnnotation& gt, const FramePrediction* prediction,
                    const OverlayOptions& options = {});

// Tiles images (resized to `tile_width` wide, keeping aspect) into a grid with
// `columns` columns and a caption under each.
cv::Mat ContactSheet(const std::vector<cv::Mat>& images, const std::vector<std::string>& captions,
                     int columns, int tile_width = 240);

struct PlotSeries {
  std::string name;
  std::vector<double> x;
  std::vector<double> y;
};

struct LinePlot {
  std::string title;
  std::string x_label;
  std::string y_label;
  std::vector<PlotSeries> series;
  double y_min = 0.0;  // y range; y_max <= y_min means automatic
  double y_max = 1.0;
};

// A line chart with axes, ticks, grid and a legend (series in a fixed palette).
cv::Mat RenderLinePlot(const LinePlot& plot, int width = 640, int height = 420);

// Writes an 8-bit image as PNG atomically (throws InputError on failure).
void WritePng(const std::string& file, const cv::Mat& image);

}  // namespace cpsim
