// cpsim show: overlays and contact sheets.
#include <filesystem>
#include <iostream>
#include <map>

#include <opencv2/imgcodecs.hpp>

#include "pipeline/core/dataset_index.h"
#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/image_io.h"
#include "pipeline/report/viz.h"
#include "sim/cli/command.h"

namespace fs = std::filesystem;

namespace cpsim::cli {
namespace {

// Predictions by (dataset, frame index), read once.
std::map<std::pair<std::string, long long>, FramePrediction> LoadPredictions(const std::string& pred) {
  std::map<std::pair<std::string, long long>, FramePrediction> out;
  if (pred.empty()) return out;
  ReadPredictionMeta(pred);
  ForEachPrediction(pred, [&](FramePrediction&& f) {
    const auto key = std::make_pair(f.dataset, f.frame_index);
    out[key] = std::move(f);
  });
  return out;
}

struct ShowArgs {
  std::string frame;
  std::string pred;
  std::string out;
  bool sheet = false;
  int frames = 1;
  int columns = 5;
  bool labels = false;
  bool all_objects = false;
  double scale = 1.0;
};

void AddShowOptions(CLI::App* app, ShowArgs* args) {
  app->add_option("FRAME", args->frame,
                  "A frame annotation (DATASET/frames/NNNNNN.json); with --sheet a dataset or suite folder")
      ->required();
  app->add_option("--pred", args->pred, "Prediction folder (made by 'cpsim infer') to overlay");
  app->add_option("--out", args->out, "PNG to write (default: <frame stem>_overlay.png or sheet.png here)");
  app->add_flag("--sheet", args->sheet, "Contact sheet of a dataset or suite folder");
  app->add_option("--frames", args->frames, "With --sheet: frames per dataset (the first ones)")
      ->default_val(args->frames)
      ->check(CLI::Range(1, 1000));
  app->add_option("--columns", args->columns, "With --sheet: tiles per row")
      ->default_val(args->columns)
      ->check(CLI::Range(1, 100));
  app->add_flag("--labels", args->labels, "Write keypoint indices next to the ground-truth corners");
  app->add_flag("--all-objects", args->all_objects, "Also draw the distractors' cuboids (grey)");
  app->add_option("--scale", args->scale, "Resize the picture by this factor")
      ->default_val(1.0)
      ->check(CLI::Range(0.05, 8.0));
}

// Draws the frame of `annotation_file` (of dataset `dataset`, or its own scene)
// with its prediction, if --pred was given; refuses an image at `out`.
class Overlayer {
 public:
  Overlayer(const ShowArgs& a, fs::path out)
      : a_(a), out_(std::move(out)), predictions_(LoadPredictions(a.pred)) {
    options_.label_keypoints = a.labels;
    options_.show_targets_only = !a.all_objects;
    options_.scale = a.scale;
  }

  cv::Mat Draw(const fs::path& annotation_file, const std::string& dataset) const {
    const FrameAnnotation gt = ReadFrameAnnotation(annotation_file);
    if (gt.rgb_file.empty())
      ReadFrameRgb(annotation_file.parent_path().parent_path(), gt);  // refuses: no pixels
    const fs::path image_file = annotation_file.parent_path() / gt.rgb_file;
    CheckOutputApart({"--out", out_}, {{"the image of FRAME", image_file}});
    const cv::Mat image = ReadFrameRgbFile(image_file, gt);
    const std::string name = dataset.empty() ? gt.scene : dataset;
    const auto it = predictions_.find({name, gt.frame_index});
    if (!a_.pred.empty() && it == predictions_.end()) {
      throw InputError(a_.pred, "",
                       "a prediction for dataset '" + name + "' frame " + std::to_string(gt.frame_index));
    }
    return DrawOverlay(image, gt, it == predictions_.end() ? nullptr : &it->second, options_);
  }

 private:
  const ShowArgs& a_;
  fs::path out_;
  std::map<std::pair<std::string, long long>, FramePrediction> predictions_;
  OverlayOptions options_;
};

int RunShowCommand(const ShowArgs& a) {
  // The picture must not land on (or inside) what is drawn: a frame's
  // annotation or image, its dataset, the predictions.
  std::vector<NamedPath> inputs = {{"--pred", a.pred}, {"FRAME", a.frame}};
  const fs::path frames_dir = ResolvedPath(a.frame).parent_path();
  if (!a.sheet && frames_dir.filename() == "frames") {
    inputs.push_back({"the dataset of FRAME", frames_dir.parent_path()});
  }
  const std::string out = !a.out.empty() ? a.out
                                         : (a.sheet ? std::string("sheet.png")
                                                    : fs::path(a.frame).stem().string() + "_overlay.png");
  CheckOutputApart({"--out", out}, inputs);
  const Overlayer overlayer(a, out);
  if (!a.sheet) {
    if (fs::is_directory(a.frame)) {
      throw InputError(a.frame, "", "a frame annotation file (use --sheet for a folder)");
    }
    WritePng(out, overlayer.Draw(a.frame, ""));
  } else {
    std::vector<cv::Mat> tiles;
    std::vector<std::string> captions;
    for (const DatasetIndex& ds : OpenDatasets(a.frame)) {
      for (size_t n = 0; n < ds.frames.size() && n < static_cast<size_t>(a.frames); ++n) {
        tiles.push_back(overlayer.Draw(ds.AnnotationPath(ds.frames[n]), ds.manifest.scene));
        captions.push_back(ds.manifest.category + " #" + std::to_string(ds.frames[n]));
      }
    }
    WritePng(out, ContactSheet(tiles, captions, a.columns));
  }
  std::cout << "cpsim show: wrote " << out << "\n";
  return 0;
}

}  // namespace

void RegisterShow(CLI::App& root, CommandList& commands) {
  auto args = std::make_shared<ShowArgs>();
  CLI::App* app = root.add_subcommand(
      "show",
      "Draw a frame with its ground-truth cuboids (green) and, with --pred, the predicted cuboids (blue), "
      "displacement keypoints (circles), heatmap keypoints (crosses), scores, IoU and relative dims; --sheet "
      "tiles frames of a dataset or suite into a contact sheet");
  AddShowOptions(app, args.get());
  commands.push_back({app, [args] { return RunShowCommand(*args); }});
}

}  // namespace cpsim::cli
