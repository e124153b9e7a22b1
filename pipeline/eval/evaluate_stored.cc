#include "pipeline/eval/evaluate_stored.h"

#include <algorithm>
#include <map>
#include <vector>

#include "pipeline/core/dataset_index.h"
#include "pipeline/core/error.h"
#include "pipeline/core/external_prediction.h"
#include "pipeline/core/prediction.h"

namespace fs = std::filesystem;

namespace cpsim {

EvalReport EvaluateStoredPredictions(const fs::path& dataset_or_suite, const fs::path& predictions_dir,
                                     const EvalOptions& options, std::ostream* records_out) {
  const std::vector<DatasetIndex> datasets = OpenDatasets(dataset_or_suite, /*require_complete=*/true);
  std::map<std::string, size_t> by_name;
  for (size_t i = 0; i < datasets.size(); ++i) {
    const std::string& name = datasets[i].manifest.scene;
    if (!by_name.emplace(name, i).second) {
      throw InputError(datasets[i].root.string(), "manifest.json (key 'scene')",
                       "dataset names unique within a suite ('" + name + "' appears twice)");
    }
  }
  // seen[d][k]: frame datasets[d].frames[k] (ascending) has had its prediction line.
  std::vector<std::vector<char>> seen(datasets.size());
  for (size_t d = 0; d < datasets.size(); ++d) seen[d].assign(datasets[d].frames.size(), 0);
  const std::string file = (predictions_dir / "predictions.jsonl").string();
  const bool external = PredictionFolderFormat(predictions_dir) == kExternalPredictionFormat;
  ExternalPredictionMeta external_meta;
  if (external) {
    external_meta = ReadExternalPredictionMeta(predictions_dir);
  } else {
    ReadPredictionMeta(predictions_dir);  // validates meta.json
  }

  Evaluator ev(options);
  ev.SetRecordsOutput(records_out);
  long long entry = 0;
  // One frame's prediction line: `external` frames are turned into cpsim's
  // predictions with the frame's own intrinsics (external_prediction.h).
  const auto add = [&](FramePrediction&& pred, const ExternalFrame* ext) {
    ++entry;
    const std::string where = "entry " + std::to_string(entry) + " (dataset '" + pred.dataset + "', frame " +
                              std::to_string(pred.frame_index) + ")";
    const auto it = by_name.find(pred.dataset);
    if (it == by_name.end()) throw InputError(file, where, "a dataset of " + dataset_or_suite.string());
    const std::vector<long long>& frames = datasets[it->second].frames;
    const auto f = std::lower_bound(frames.begin(), frames.end(), pred.frame_index);
    if (f == frames.end() || *f != pred.frame_index) throw InputError(file, where, "a frame of the dataset");
    char& done = seen[it->second][static_cast<size_t>(f - frames.begin())];
    if (done) throw InputError(file, where, "one prediction line per frame (this frame was given before)");
    done = 1;
    const FrameAnnotation gt = datasets[it->second].ReadFrame(pred.frame_index);
    if (ext != nullptr) pred = ToFramePrediction(*ext, external_meta.units, gt.intrinsics);
    ev.AddFrame(gt, pred);
  };
  if (external) {
    ForEachExternalPrediction(predictions_dir, [&](ExternalFrame&& f) {
      FramePrediction key;
      key.dataset = f.dataset;
      key.frame_index = f.frame_index;
      add(std::move(key), &f);
    });
  } else {
    ForEachPrediction(predictions_dir, [&](FramePrediction&& pred) { add(std::move(pred), nullptr); });
  }
  long long missing = 0;
  std::string first_missing;
  for (size_t d = 0; d < datasets.size(); ++d) {
    for (size_t k = 0; k < seen[d].size(); ++k) {
      if (seen[d][k]) continue;
      if (missing++ == 0) {
        first_missing =
            "dataset '" + datasets[d].manifest.scene + "', frame " + std::to_string(datasets[d].frames[k]);
      }
    }
  }
  if (missing > 0) {
    throw InputError(file, "",
                     "a prediction line for every frame (" + std::to_string(missing) +
                         " missing, first: " + first_missing + ")");
  }
  return ev.Finish();
}

}  // namespace cpsim
