// cpsim show: overlays and contact sheets.
#include <filesystem>
#include <iostream>
#include <map>

#include <opencv2/imgcodecs.hpp>

#include "pipeline/core/dataset_index.h"
#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/image_io.h"
#include "sim/cli/command.h"
#include "sim/cli/viz.h"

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

}  // namespace

void RegisterShow(CLI::App& root, CommandList& commands) {
  struct Args {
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
  auto args = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand(
      "show",
      "Draw a frame with its ground-truth cuboids (green) and, with --pred, the predicted cuboids (blue), "
      "displacement keypoints (circles), heatmap keypoints (crosses), scores, IoU and relative dims; --sheet "
      "tiles frames of a dataset or suite into a contact sheet");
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
  commands.push_back(
      {app, [args] {
         OverlayOptions o;
         o.label_keypoints = args->labels;
         o.show_targets_only = !args->all_objects;
         o.scale = args->scale;
         const auto predictions = LoadPredictions(args->pred);
         fs::path final_out;  // set below, before any overlay is drawn
         auto overlay = [&](const fs::path& annotation_file, const std::string& dataset) {
           const FrameAnnotation gt = ReadFrameAnnotation(annotation_file);
           if (gt.rgb_file.empty())
             ReadFrameRgb(annotation_file.parent_path().parent_path(), gt);  // refuses: no pixels
           const fs::path image_file = annotation_file.parent_path() / gt.rgb_file;
           CheckOutputApart({"--out", final_out}, {{"the image of FRAME", image_file}});
           const cv::Mat image = ReadImageFileBgr(image_file, gt.intrinsics.width, gt.intrinsics.height,
                                                  "the frame's rgb image");
           const std::string name = dataset.empty() ? gt.scene : dataset;
           const auto it = predictions.find({name, gt.frame_index});
           if (!args->pred.empty() && it == predictions.end()) {
             throw InputError(
                 args->pred, "",
                 "a prediction for dataset '" + name + "' frame " + std::to_string(gt.frame_index));
           }
           return DrawOverlay(image, gt, it == predictions.end() ? nullptr : &it->second, o);
         };
         std::string out = args->out;
         // The picture must not land on (or inside) what is drawn: a frame's
         // annotation or image, its dataset, the predictions.
         std::vector<NamedPath> inputs = {{"--pred", args->pred}, {"FRAME", args->frame}};
         const fs::path frames_dir = ResolvedPath(args->frame).parent_path();
         if (!args->sheet && frames_dir.filename() == "frames") {
           inputs.push_back({"the dataset of FRAME", frames_dir.parent_path()});
         }
         const std::string default_out =
             args->sheet ? std::string("sheet.png") : fs::path(args->frame).stem().string() + "_overlay.png";
         final_out = out.empty() ? default_out : out;
         CheckOutputApart({"--out", final_out}, inputs);
         if (!args->sheet) {
           if (fs::is_directory(args->frame)) {
             throw InputError(args->frame, "", "a frame annotation file (use --sheet for a folder)");
           }
           const cv::Mat im = overlay(args->frame, "");
           if (out.empty()) out = fs::path(args->frame).stem().string() + "_overlay.png";
           WritePng(out, im);
         } else {
           std::vector<cv::Mat> tiles;
           std::vector<std::string> captions;
           for (const DatasetIndex& ds : OpenDatasets(args->frame)) {
             for (size_t n = 0; n < ds.frames.size() && n < static_cast<size_t>(args->frames); ++n) {
               tiles.push_back(overlay(ds.AnnotationPath(ds.frames[n]), ds.manifest.scene));
               captions.push_back(ds.manifest.category + " #" + std::to_string(ds.frames[n]));
             }
           }
           if (out.empty()) out = "sheet.png";
           WritePng(out, ContactSheet(tiles, captions, args->columns));
         }
         std::cout << "cpsim show: wrote " << out << "\n";
         return 0;
       }});
}

}  // namespace cpsim::cli
