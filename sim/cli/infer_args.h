// Command-line options of the inference stage, shared by infer, run and ablate.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "pipeline/infer/dataset_infer.h"

namespace cpsim::cli {

// Options shared by infer, run and ablate; filled by AddInferOptions.
struct InferArgs {
  std::string heads = "oracle";
  std::string strategy = "disp_heatmap";
  std::string dims = "predicted";
  std::string scale = "plane";
  double height = 0.0;
  std::string gt_scale = "gt_height";
  std::string input_size;  // "" = not given (512, or an ONNX model's declared size)
  std::string resize = "letterbox";
  std::string synthetic;
  unsigned long long seed = 0;
  bool reference_truncation = false;
  int k = 100;
  double vertex_threshold = 0.1;
  double keep_threshold = 0.3;
  std::string mean_box = "reference";
  bool torch_bool_bug = false;
  bool no_soft_nms = false;
  int samples_per_vertex = 20;
  bool post_checks = false;
  std::string dump_heads;
  int threads = 0;

  InferOptions ToOptions() const;
};

// Registers the options on `app` (defaults: the fields' initial values).
void AddInferOptions(CLI::App* app, InferArgs* args, bool with_dump);

}  // namespace cpsim::cli
