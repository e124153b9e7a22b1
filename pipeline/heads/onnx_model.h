// Heads from an ONNX CenterPose model via OpenCV's dnn module (cv::dnn::readNetFromONNX).
//
// The model takes one input (1, 3, Hi, Wi) and has the 7 raw heads as outputs,
// (1, C, Hi/4, Wi/4) each, with hm and hm_hp BEFORE the sigmoid (this class
// applies it). Outputs are found by name (CenterPose's: hm, wh, hps, reg, hm_hp,
// hp_offset, scale); if the model has exactly 7 outputs and not all of those
// names, they are taken by position in that order (kHeadNames). Channel counts
// and grid sizes are validated (InputError naming the model file).
//
// A model whose outputs include the seven names of TAO's decoded layout
// (bboxes, scores, kps, clses, obj_scale, kps_displacement_mean,
// kps_heatmap_mean: the decoder inside the graph, tao_decoded.h) is read in
// that layout instead: Run returns heads with empty maps and the rows in
// Heads::decoded (no sigmoid applied: the scores already are probabilities).
// Some of those names but not all: InputError naming the missing ones.
//
// Input size: a model that declares a fixed input height and width
// (onnx_graph.h) runs only at that size: options with another size are refused
// (InputError naming the model file and both sizes). A model with a dynamic
// height or width runs at the options' size. Callers that take the size from
// the user resolve it first with ResolveOnnxInputSize.
//
// Pre-processing, CenterPose's: the image (8-bit BGR, as cv::imread returns it)
// is warped with LetterboxTransform::ImageToInputMatrix by cv::warpAffine
// (INTER_LINEAR, constant black border) to Wi x Hi, then per channel
// (value / 255 - mean) / std with mean (0.408, 0.447, 0.470) and std
// (0.289, 0.274, 0.278) in B, G, R order, as a float32 NCHW blob.
#pragma once

#include <array>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>

#include "pipeline/heads/heads.h"
#include "pipeline/heads/onnx_graph.h"

namespace cpsim {

struct OnnxModelOptions {
  std::filesystem::path model;  // the .onnx file
  int input_width = 512;        // network input, a multiple of 32
  int input_height = 512;
  ResizeMode resize = ResizeMode::kLetterbox;          // letterbox (CenterPose) or stretch
  std::array<double, 3> mean = {0.408, 0.447, 0.470};  // per channel, B G R, of value / 255
  std::array<double, 3> std = {0.289, 0.274, 0.278};   // per channel, B G R, > 0
  bool apply_sigmoid = true;  // apply the sigmoid to hm and hm_hp (false: the model already did)

  // Throws InputError("onnx options", "key '<field>'", ...).
  void Check() const;
};

class OnnxHeadModel {
 public:
  // Loads the model; InputError naming the file if it is missing, unreadable
  // or has neither the named outputs nor exactly 7 outputs.
  explicit OnnxHeadModel(OnnxModelOptions options);

  // Runs the network on an 8-bit BGR image (CV_8UC3) and returns validated
  // heads (Heads::Check) with their transform. Thread-safe (serialised).
  Heads Run(const cv::Mat& image_bgr) const;

  // The network input blob (1, 3, Hi, Wi) for an image: exposed for tests.
  cv::Mat Preprocess(const cv::Mat& image_bgr, const LetterboxTransform& transform) const;

  // True iff outputs were matched by name (false: by position).
  bool outputs_by_name() const { return by_name_; }
  // True iff the model has TAO's decoded layout (tao_decoded.h): Run returns
  // heads with empty maps and Heads::decoded set.
  bool decoded_layout() const { return decoded_; }
  const OnnxModelOptions& options() const { return options_; }
  // The graph's declared inputs and outputs, as read from the file.
  const OnnxGraphInfo& graph() const { return graph_; }

 private:
  OnnxModelOptions options_;
  OnnxGraphInfo graph_;
  mutable std::mutex mutex_;
  mutable cv::dnn::Net net_;
  std::vector<std::string> output_names_;  // in kHeadNames order
  bool by_name_ = true;
  bool decoded_ = false;
};

}  // namespace cpsim
