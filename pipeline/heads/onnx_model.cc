#include "pipeline/heads/onnx_model.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"

namespace cpsim {

void OnnxModelOptions::Check() const {
  const std::string src = "onnx options";
  auto side = [&](int v, const char* key) {
    if (v < kInputMultiple || v > kMaxInputSide || v % kInputMultiple != 0) {
      throw InputError(src, std::string("key '") + key + "'",
                       "expected a positive multiple of 32 up to " + std::to_string(kMaxInputSide) +
                           ", got " + std::to_string(v));
    }
  };
  side(input_width, "input_width");
  side(input_height, "input_height");
  for (int c = 0; c < 3; ++c) {
    if (!std::isfinite(mean[static_cast<size_t>(c)]))
      throw InputError(src, "key 'mean'", "expected finite values");
    if (!(std[static_cast<size_t>(c)] > 0.0) || !std::isfinite(std[static_cast<size_t>(c)])) {
      throw InputError(src, "key 'std'", "expected positive finite values");
    }
  }
  if (model.empty()) throw InputError(src, "key 'model'", "expected the path of an .onnx file");
}

OnnxHeadModel::OnnxHeadModel(OnnxModelOptions options) : options_(std::move(options)) {
  options_.Check();
  const std::string file = options_.model.string();
  CheckReadableFile(options_.model, kMaxModelBytes, "expected an existing ONNX model file");
  graph_ = ReadOnnxGraphInfo(options_.model);
  const std::optional<NetworkInputSize> declared = DeclaredInputSize(graph_, options_.model);
  const NetworkInputSize asked{options_.input_width, options_.input_height};
  if (declared && !(*declared == asked)) {
    throw InputError(file, "input '" + graph_.inputs.front().name.substr(0, 100) + "'",
                     "to be run at the input size it declares, " + declared->ToString() + " (WxH, " +
                         graph_.inputs.front().ShapeString() + "), got " + asked.ToString());
  }
  try {
    net_ = cv::dnn::readNetFromONNX(file);
  } catch (const cv::Exception& e) {
    std::string msg = e.what();
    std::replace(msg.begin(), msg.end(), '\n', ' ');
    throw InputError(file, "", "expected an ONNX model OpenCV dnn can read (" + msg + ")");
  }
  if (net_.empty()) throw InputError(file, "", "expected an ONNX model OpenCV dnn can read (empty network)");
  net_.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net_.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  const std::vector<std::string> outs = net_.getUnconnectedOutLayersNames();
  output_names_.clear();
  by_name_ = true;
  if (IsTaoDecodedLayout(outs)) {
    // TAO's decoded layout (tao_decoded.h): the decoder is inside the graph.
    decoded_ = true;
    for (const char* name : kTaoOutputNames) output_names_.emplace_back(name);
    return;
  }
  std::string list;
  for (const auto& n : outs) list += (list.empty() ? "" : ", ") + n.substr(0, 100);
  if (LooksLikeTaoDecodedLayout(outs)) {
    throw InputError(file, "outputs",
                     "expected the 7 outputs of the decoded layout (bboxes, scores, kps, clses, obj_scale, "
                     "kps_displacement_mean, kps_heatmap_mean), missing " +
                         MissingTaoOutputs(outs) + " (the model has " + list + ")");
  }
  for (const char* name : kHeadNames) {
    if (std::find(outs.begin(), outs.end(), name) == outs.end()) by_name_ = false;
  }
  if (by_name_) {
    for (const char* name : kHeadNames) output_names_.emplace_back(name);
  } else if (outs.size() == static_cast<size_t>(kNumHeads)) {
    output_names_ = outs;
  } else {
    throw InputError(
        file, "outputs",
        "expected outputs named hm, wh, hps, reg, hm_hp, hp_offset, scale, or exactly 7 outputs in "
        "that order, got " +
            std::to_string(outs.size()) + " (" + list + ")");
  }
}

cv::Mat OnnxHeadModel::Preprocess(const cv::Mat& image_bgr, const LetterboxTransform& transform) const {
  cv::Mat warped;
  cv::warpAffine(image_bgr, warped, transform.ImageToInputMatrix(),
                 cv::Size(transform.input_width(), transform.input_height()), cv::INTER_LINEAR,
                 cv::BORDER_CONSTANT, cv::Scalar(0, 0, 0));
  const int h = transform.input_height(), w = transform.input_width();
  const int sizes[4] = {1, 3, h, w};
  cv::Mat blob(4, sizes, CV_32F);
  auto* out = blob.ptr<float>();
  for (int c = 0; c < 3; ++c) {
    const float m = static_cast<float>(options_.mean[static_cast<size_t>(c)]);
    const float s = static_cast<float>(options_.std[static_cast<size_t>(c)]);
    float* plane = out + static_cast<size_t>(c) * static_cast<size_t>(h) * static_cast<size_t>(w);
    for (int y = 0; y < h; ++y) {
      const auto* row = warped.ptr<unsigned char>(y);
      for (int x = 0; x < w; ++x) {
        plane[static_cast<size_t>(y) * static_cast<size_t>(w) + static_cast<size_t>(x)] =
            (static_cast<float>(row[3 * x + c]) / 255.0f - m) / s;
      }
    }
  }
  return blob;
}

Heads OnnxHeadModel::Run(const cv::Mat& image_bgr) const {
  const std::string file = options_.model.string();
  if (image_bgr.empty() || image_bgr.type() != CV_8UC3) {
    throw InputError(file, "input image", "expected an 8-bit 3-channel BGR image");
  }
  const LetterboxTransform transform = LetterboxTransform::Make(
      image_bgr.cols, image_bgr.rows, options_.input_width, options_.input_height, options_.resize);
  const cv::Mat blob = Preprocess(image_bgr, transform);
  std::vector<cv::Mat> outs;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    try {
      net_.setInput(blob);
      net_.forward(outs, output_names_);
    } catch (const cv::Exception& e) {
      std::string msg = e.what();
      std::replace(msg.begin(), msg.end(), '\n', ' ');
      throw InputError(file, "forward",
                       "expected the model to run on a 1x3x" + std::to_string(transform.input_height()) +
                           "x" + std::to_string(transform.input_width()) + " input (" + msg + ")");
    }
  }
  Heads heads;
  heads.transform = transform;
  if (decoded_) {
    heads.decoded = std::make_shared<const TaoDecodedRows>(ReadTaoDecodedOutputs(outs, file));
    return heads;
  }
  const int gh = transform.grid_height(), gw = transform.grid_width();
  for (int i = 0; i < kNumHeads; ++i) {
    const cv::Mat& m = outs[static_cast<size_t>(i)];
    const std::string where = "output '" + output_names_[static_cast<size_t>(i)] + "' (head " +
                              kHeadNames[static_cast<size_t>(i)] + ")";
    if (m.dims != 4 || m.size[0] != 1 || m.size[2] != gh || m.size[3] != gw || m.type() != CV_32F) {
      std::string shape;
      for (int d = 0; d < m.dims; ++d) shape += (d ? "x" : "") + std::to_string(m.size[d]);
      throw InputError(file, where,
                       "expected a float32 1xCx" + std::to_string(gh) + "x" + std::to_string(gw) +
                           " output, got " + shape);
    }
    const int want = kHeadChannels[static_cast<size_t>(i)];
    if (want > 0 && m.size[1] != want) {
      throw InputError(file, where,
                       "expected " + std::to_string(want) + " channels, got " + std::to_string(m.size[1]));
    }
    Tensor3f t(m.size[1], gh, gw);
    const cv::Mat cont = m.isContinuous() ? m : m.clone();
    std::copy(cont.ptr<float>(), cont.ptr<float>() + t.size(), t.data());
    if (IsHeatmapHead(i) && options_.apply_sigmoid) {
      float* d = t.data();
      for (size_t k = 0; k < t.size(); ++k) d[k] = 1.0f / (1.0f + std::exp(-d[k]));
    }
    heads.Get(i) = std::move(t);
  }
  heads.Check(file);
  return heads;
}

}  // namespace cpsim
