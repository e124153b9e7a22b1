#include "pipeline/eval/records.h"

#include <fstream>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"

namespace fs = std::filesystem;

namespace cpsim {

std::string PredictionOutcomeName(PredictionOutcome o) {
  switch (o) {
    case PredictionOutcome::kMatched:
      return "matched";
    case PredictionOutcome::kUnmatched:
      return "unmatched";
    case PredictionOutcome::kDuplicate:
      return "duplicate";
    case PredictionOutcome::kPoseFailed:
      return "pose_failed";
    case PredictionOutcome::kInvalid:
      return "invalid";
  }
  return "unmatched";
}

PredictionOutcome ParsePredictionOutcome(const std::string& name, const JsonPath& at) {
  for (PredictionOutcome o :
       {PredictionOutcome::kMatched, PredictionOutcome::kUnmatched, PredictionOutcome::kDuplicate,
        PredictionOutcome::kPoseFailed, PredictionOutcome::kInvalid}) {
    if (PredictionOutcomeName(o) == name) return o;
  }
  at.Fail("an outcome (matched, unmatched, duplicate, pose_failed, invalid), got '" + name + "'");
}

int RecordSet::CategoryIndex(const std::string& name) {
  const auto it = category_index_.find(name);
  if (it != category_index_.end()) return it->second;
  const int idx = static_cast<int>(categories.size());
  categories.push_back(name);
  counts.emplace_back();
  category_index_[name] = idx;
  return idx;
}

int RecordSet::DatasetIndex(const std::string& name) {
  const auto it = dataset_index_.find(name);
  if (it != dataset_index_.end()) return it->second;
  const int idx = static_cast<int>(datasets.size());
  datasets.push_back(name);
  dataset_index_[name] = idx;
  return idx;
}

void RecordSet::Append(const RecordSet& other, const std::string& source) {
  if (options.ToJson() != other.options.ToJson()) {
    throw InputError(source, "options",
                     "records made with the same evaluation options (got " + other.options.ToJson().dump() +
                         ", expected " + options.ToJson().dump() + ")");
  }
  std::vector<int> cat_map(other.categories.size()), ds_map(other.datasets.size());
  for (size_t i = 0; i < other.categories.size(); ++i) {
    cat_map[i] = CategoryIndex(other.categories[i]);
    FrameCounts& c = counts[cat_map[i]];
    const FrameCounts& o = other.counts[i];
    c.frames += o.frames;
    c.frames_counted += o.frames_counted;
    c.gt_objects += o.gt_objects;
    c.gt_kept += o.gt_kept;
    c.predictions += o.predictions;
    c.predictions_skipped += o.predictions_skipped;
  }
  for (size_t i = 0; i < other.datasets.size(); ++i) ds_map[i] = DatasetIndex(other.datasets[i]);
  predictions.reserve(predictions.size() + other.predictions.size());
  for (PredictionRecord r : other.predictions) {
    r.category_idx = cat_map[r.category_idx];
    r.dataset_idx = ds_map[r.dataset_idx];
    r.frame_seq += frames;
    predictions.push_back(r);
  }
  frames += other.frames;
}

OrderedJson RecordsHeaderJson(const EvalOptions& options) {
  OrderedJson h;
  h["format"] = "cpsim-eval-records";
  h["version"] = kRecordsVersion;
  h["options"] = options.ToJson();
  return h;
}

void WriteJsonLine(std::ostream& out, const OrderedJson& j) { out << j.dump() << '\n'; }

namespace {

// The last frame line read: what the prediction lines after it must name.
struct FrameLine {
  long long seq = -1;
  std::string dataset;
  long long index = 0;
};

// The header line: format, version, options (into part->options).
void ReadHeaderLine(const Json& j, const JsonPath& at, RecordSet* part) {
  if (!j.is_object() || !j.contains("format") || j["format"] != "cpsim-eval-records") {
    at.Fail("the header {\"format\": \"cpsim-eval-records\", ...} on the first line");
  }
  CheckKeys(j, {"format", "version", "options"}, at);
  const long long version = GetInt(Member(j, "version", at), at / "version", 1, 1000000);
  if (version != kRecordsVersion) (at / "version").Fail("version " + std::to_string(kRecordsVersion));
  part->options = EvalOptions::FromJson(Member(j, "options", at), at / "options");
}

// A frame line: the next frame_seq, and its per-category counts added to part.
void ReadFrameLine(const Json& j, const JsonPath& at, FrameLine* frame, RecordSet* part) {
  CheckKeys(j, {"type", "frame_seq", "dataset", "frame_index", "categories"}, at);
  const long long seq = GetInt(Member(j, "frame_seq", at), at / "frame_seq", 0, 1LL << 50);
  if (seq != frame->seq + 1) (at / "frame_seq").Fail("frame_seq " + std::to_string(frame->seq + 1));
  frame->seq = seq;
  frame->dataset = GetString(Member(j, "dataset", at), at / "dataset");
  frame->index = GetInt(Member(j, "frame_index", at), at / "frame_index", -(1LL << 50), 1LL << 50);
  const Json& cats = Member(j, "categories", at);
  if (!cats.is_array()) (at / "categories").Fail("a list");
  for (size_t i = 0; i < cats.size(); ++i) {
    const JsonPath cp = (at / "categories")[i];
    CheckKeys(cats[i], {"category", "counted", "gt_objects", "gt_kept", "predictions"}, cp);
    const int c = part->CategoryIndex(GetString(Member(cats[i], "category", cp), cp / "category"));
    FrameCounts& fc = part->counts[c];
    const bool counted = GetBool(Member(cats[i], "counted", cp), cp / "counted");
    const long long gt = GetInt(Member(cats[i], "gt_objects", cp), cp / "gt_objects", 0, 1 << 30);
    const long long kept = GetInt(Member(cats[i], "gt_kept", cp), cp / "gt_kept", 0, gt);
    const long long np = GetInt(Member(cats[i], "predictions", cp), cp / "predictions", 0, 1 << 30);
    fc.frames += 1;
    fc.predictions += np;
    if (counted) {
      fc.frames_counted += 1;
      fc.gt_objects += gt;
      fc.gt_kept += kept;
    } else {
      fc.predictions_skipped += np;
    }
  }
  part->frames += 1;
}

// The "measured" list of a prediction line as a bit set over the metrics.
unsigned MeasuredBits(const Json& measured, const JsonPath& at) {
  if (!measured.is_array()) at.Fail("a list of metric names");
  unsigned bits = 0;
  for (size_t i = 0; i < measured.size(); ++i) {
    const std::string name = GetString(measured[i], at[i]);
    bool found = false;
    for (int m = 0; m < kNumMetrics; ++m) {
      if (name == MetricName(static_cast<Metric>(m))) {
        bits |= 1u << m;
        found = true;
      }
    }
    if (!found) at[i].Fail("a metric name, got '" + name + "'");
  }
  return bits;
}

// A prediction line of the frame `frame` (the last frame line).
PredictionRecord ReadPredictionLine(const Json& j, const JsonPath& at, const FrameLine& frame,
                                    RecordSet* part) {
  if (frame.seq < 0) at.Fail("a frame line before the first prediction line");
  CheckKeys(j,
            {"type",
             "frame_seq",
             "dataset",
             "frame_index",
             "category",
             "prediction_index",
             "outcome",
             "gt_instance_id",
             "gt_index",
             "match_distance",
             "confidence",
             "score",
             "pose_status",
             "scale_ok",
             "symmetry_rotations",
             "best_rotation_deg",
             "iou",
             "error_2d",
             "azimuth_error_deg",
             "elevation_error_deg",
             "rel_dims_error",
             "metric_scale_error",
             "add",
             "adds",
             "measured",
             "pred_keypoints_3d",
             "gt_keypoints_3d"},
            at);
  PredictionRecord r;
  const long long seq = GetInt(Member(j, "frame_seq", at), at / "frame_seq", 0, 1LL << 50);
  if (seq != frame.seq)
    (at / "frame_seq").Fail("frame_seq " + std::to_string(frame.seq) + " (of the last frame line)");
  r.frame_seq = seq;
  const std::string dataset = GetString(Member(j, "dataset", at), at / "dataset");
  r.frame_index = GetInt(Member(j, "frame_index", at), at / "frame_index", -(1LL << 50), 1LL << 50);
  if (dataset != frame.dataset || r.frame_index != frame.index)
    at.Fail("the dataset and frame_index of the last frame line");
  r.dataset_idx = part->DatasetIndex(dataset);
  r.category_idx = part->CategoryIndex(GetString(Member(j, "category", at), at / "category"));
  r.prediction_index =
      static_cast<int>(GetInt(Member(j, "prediction_index", at), at / "prediction_index", 0, 1 << 30));
  // Optional (records written before it existed): without it no match counts as shared.
  if (j.contains("gt_index")) {
    r.gt_index = static_cast<int>(GetInt(j["gt_index"], at / "gt_index", -1, 1 << 30));
  }
  r.outcome = ParsePredictionOutcome(GetString(Member(j, "outcome", at), at / "outcome"), at / "outcome");
  r.pose_status =
      ParsePoseStatus(GetString(Member(j, "pose_status", at), at / "pose_status"), at / "pose_status");
  r.scale_ok = GetBool(Member(j, "scale_ok", at), at / "scale_ok");
  r.confidence = GetNumber(Member(j, "confidence", at), at / "confidence");
  for (int m = 0; m < kNumMetrics; ++m) {
    const char* name = MetricName(static_cast<Metric>(m));
    r.values[m] = GetNumber(Member(j, name, at), at / name);
  }
  r.measured = MeasuredBits(Member(j, "measured", at), at / "measured");
  return r;
}

void ReadOne(const fs::path& file, RecordSet* part) {
  CheckReadableFile(file, kMaxJsonLinesBytes, "a readable records file (cpsim-eval-records)");
  std::ifstream in(file);
  if (!in) throw InputError(file.string(), "", "a readable records file (cpsim-eval-records)");
  std::string line;
  long line_number = 0;
  bool header = false;
  FrameLine frame;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const Json j = ParseJsonLine(line, file.string(), line_number);
    const JsonPath at(file.string() + ":" + std::to_string(line_number));
    if (!header) {
      ReadHeaderLine(j, at, part);
      header = true;
      continue;
    }
    const std::string type = GetString(Member(j, "type", at), at / "type");
    if (type == "frame") {
      ReadFrameLine(j, at, &frame, part);
      continue;
    }
    if (type != "prediction") (at / "type").Fail("\"frame\" or \"prediction\", got '" + type + "'");
    part->predictions.push_back(ReadPredictionLine(j, at, frame, part));
  }
  if (!header) throw InputError(file.string(), "", "a records file with a header line (it is empty)");
}

}  // namespace

void ReadRecordsFile(const fs::path& file, RecordSet* set) {
  RecordSet part;
  ReadOne(file, &part);
  if (set->frames == 0 && set->categories.empty() && set->predictions.empty()) {
    *set = part;
  } else {
    set->Append(part, file.string());
  }
}

RecordSet ReadRecordsFiles(const std::vector<fs::path>& files) {
  RecordSet set;
  for (size_t i = 0; i < files.size(); ++i) {
    if (i == 0) {
      ReadOne(files[0], &set);
    } else {
      RecordSet part;
      ReadOne(files[i], &part);
      set.Append(part, files[i].string());
    }
  }
  return set;
}

}  // namespace cpsim
