// The HTML report (docs/report.md): one self-contained page (inline CSS, every
// image embedded as a base64 data URI, no script, no external resource) that a
// browser opens from disk or a CI artifact store. `cpsim run` writes
// RUN/report/index.html, `cpsim ablate` its own OUT/report/index.html.
//
// Content: title and provenance (key/value table), then sections of tables and
// images. Builders below turn an EvalReport into the paper's Table I layout
// (with the paper's CenterPose row for reference), its further metrics and
// counts, an AP-versus-IoU-threshold plot, and a contact sheet of the best and
// the worst prediction of every category by 3D IoU, drawn with the overlay of
// `cpsim show` (viz.h DrawOverlay: ground truth green, prediction blue).
//
// Deterministic: the same inputs give the same bytes (PNG and JPEG encoders
// are deterministic, tables are formatted with fixed precision).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/core/dataset_index.h"
#include "pipeline/core/prediction.h"
#include "pipeline/eval/evaluator.h"
#include "pipeline/eval/records.h"
#include "pipeline/infer/dataset_infer.h"

namespace cpsim {

// RFC 4648 base64 (standard alphabet, '=' padding, no line breaks).
std::string Base64Encode(std::string_view bytes);
// Escapes & < > " ' for HTML text and attribute values.
std::string HtmlEscape(std::string_view text);

struct HtmlTable {
  std::string id;                              // element id, unique in the page ([a-z0-9-])
  std::string caption;                         // shown above the table
  std::vector<std::string> header;             // column headings
  std::vector<std::vector<std::string>> rows;  // cell text (escaped when written)
  std::string note;                            // paragraph under the table ("" = none)
};

struct HtmlImage {
  std::string id;                  // element id
  std::string caption;             // under the image
  std::string mime = "image/png";  // "image/png" or "image/jpeg"
  std::string bytes;               // the encoded image
  int display_width = 0;           // CSS pixels, 0 = the image's own width (capped to the page)
};

struct HtmlSection {
  std::string id;                       // element id
  std::string title;                    // heading
  std::vector<std::string> paragraphs;  // text before the tables (escaped)
  std::vector<HtmlTable> tables;
  std::vector<HtmlImage> images;  // after the tables
};

struct HtmlPage {
  std::string title;
  std::string summary;                                          // one paragraph under the title
  std::vector<std::pair<std::string, std::string>> provenance;  // "Protocol and provenance" table
  std::vector<HtmlSection> sections;
};

// The page as one HTML5 document.
std::string RenderHtmlPage(const HtmlPage& page);

// Encoders (throw InputError if OpenCV cannot encode).
std::string EncodePng(const cv::Mat& image);
std::string EncodeJpeg(const cv::Mat& image, int quality = 85);

// Table I layout (id "table-i": per category, mean, and the paper's CenterPose
// row from docs/reference.md#published-numbers), further metrics ("further-metrics") and counts ("counts")
// of `report`, with `protocol_line` as the section's first paragraph.
HtmlSection EvalReportSection(const EvalReport& report, const std::string& protocol_line);
// AP at every IoU threshold (0..1, 21 points) per category and mean.
cv::Mat RenderApIouPlot(const EvalReport& report);

// One prediction picked for the contact sheet.
struct OverlayPick {
  std::string category;
  std::string dataset;  // manifest scene name
  long long frame_index = 0;
  int prediction_index = 0;  // into FramePrediction::objects
  double iou = 0.0;          // its 3D IoU as evaluated (0 for misses)
  std::string outcome;       // PredictionOutcomeName
  bool best = true;          // best (highest IoU among matched) or worst (lowest among evaluated)
};
// Per category (sorted by name): the matched prediction with the highest IoU and
// the evaluated prediction with the lowest (ties: the first in evaluation
// order); the worst is left out when it is the best one. Categories without
// evaluated predictions are absent.
std::vector<OverlayPick> PickBestWorst(const RecordSet& records);
// The picks drawn with DrawOverlay (only the picked prediction of each frame),
// tiled `columns` per row, captioned "<category> best|worst IoU x.xx #frame".
// Throws InputError if a pick's dataset, frame, image or prediction is missing.
cv::Mat RenderBestWorstSheet(const std::vector<OverlayPick>& picks, const std::vector<DatasetIndex>& datasets,
                             const std::vector<FramePrediction>& predictions, int columns = 4,
                             int tile_width = 280);
// The overlay section ("overlays"), or a section saying why there is none.
HtmlSection OverlaySection(const RecordSet& records, const std::vector<DatasetIndex>& datasets,
                           const std::vector<FramePrediction>& predictions);

// `cpsim run`'s page: provenance, EvalReportSection, the AP plot and the
// overlay section. Written atomically to `file`.
void WriteRunHtmlReport(const std::filesystem::path& file, const EvalReport& report, const RecordSet& records,
                        const std::vector<DatasetIndex>& datasets,
                        const std::vector<FramePrediction>& predictions,
                        const std::vector<std::pair<std::string, std::string>>& provenance,
                        const std::string& protocol_line);

}  // namespace cpsim
