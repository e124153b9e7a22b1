#include "pipeline/report/report_html.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/image_io.h"
#include "pipeline/core/text.h"
#include "pipeline/eval/report_io.h"
#include "pipeline/report/viz.h"

namespace fs = std::filesystem;

namespace cpsim {

std::string Base64Encode(std::string_view bytes) {
  static const char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) |
                       (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                       static_cast<unsigned char>(bytes[i + 2]);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  const size_t rest = bytes.size() - i;
  if (rest == 1) {
    const unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += "==";
  } else if (rest == 2) {
    const unsigned v =
        (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

std::string HtmlEscape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

namespace {

const char kStyle[] =
    "body{font-family:DejaVu "
    "Sans,Helvetica,Arial,sans-serif;margin:24px;color:#222;background:#fff;max-width:1400px}"
    "h1{font-size:26px;margin:0 0 8px}h2{font-size:20px;margin:28px 0 8px;border-bottom:1px solid #ccc}"
    "table{border-collapse:collapse;margin:8px 0 4px;font-size:13px}"
    "th,td{border:1px solid #bbb;padding:3px 7px;text-align:right}"
    "th{background:#e8eef6}td:first-child,th:first-child{text-align:left}"
    "tr.mean td{font-weight:bold;background:#f4f4f4}tr.paper td{font-style:italic;color:#555}"
    "caption{caption-side:top;text-align:left;font-weight:bold;padding:4px 0}"
    "p.note{font-size:12px;color:#555;margin:2px 0 12px}"
    "figure{margin:10px 0 18px}figcaption{font-size:12px;color:#444}img{max-width:100%;height:auto}"
    "table.prov td{text-align:left}";

std::string Attr(const std::string& id) { return id.empty() ? "" : " id=\"" + HtmlEscape(id) + "\""; }

void WriteTable(std::ostringstream& os, const HtmlTable& t) {
  os << "<table" << Attr(t.id) << ">";
  if (!t.caption.empty()) os << "<caption>" << HtmlEscape(t.caption) << "</caption>";
  os << "<thead><tr>";
  for (const auto& h : t.header) os << "<th>" << HtmlEscape(h) << "</th>";
  os << "</tr></thead><tbody>\n";
  for (const auto& row : t.rows) {
    std::string cls;
    if (!row.empty() && row[0] == "mean") cls = " class=\"mean\"";
    if (!row.empty() && row[0].rfind("paper", 0) == 0) cls = " class=\"paper\"";
    os << "<tr" << cls << ">";
    for (const auto& cell : row) os << "<td>" << HtmlEscape(cell) << "</td>";
    os << "</tr>\n";
  }
  os << "</tbody></table>\n";
  if (!t.note.empty()) os << "<p class=\"note\">" << HtmlEscape(t.note) << "</p>\n";
}

}  // namespace

std::string RenderHtmlPage(const HtmlPage& page) {
  std::ostringstream os;
  os << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
     << "<meta name=\"generator\" content=\"cpsim\"><title>" << HtmlEscape(page.title) << "</title><style>"
     << kStyle << "</style></head>\n<body>\n";
  os << "<h1>" << HtmlEscape(page.title) << "</h1>\n";
  if (!page.summary.empty()) os << "<p>" << HtmlEscape(page.summary) << "</p>\n";
  if (!page.provenance.empty()) {
    os << "<h2 id=\"provenance\">Protocol and provenance</h2>\n<table class=\"prov\" "
          "id=\"provenance-table\"><tbody>\n";
    for (const auto& [k, v] : page.provenance) {
      os << "<tr><th>" << HtmlEscape(k) << "</th><td>" << HtmlEscape(v) << "</td></tr>\n";
    }
    os << "</tbody></table>\n";
  }
  for (const HtmlSection& s : page.sections) {
    os << "<section" << Attr(s.id) << "><h2>" << HtmlEscape(s.title) << "</h2>\n";
    for (const auto& p : s.paragraphs) os << "<p>" << HtmlEscape(p) << "</p>\n";
    for (const auto& t : s.tables) WriteTable(os, t);
    for (const auto& im : s.images) {
      os << "<figure" << Attr(im.id) << "><img alt=\"" << HtmlEscape(im.caption) << "\"";
      if (im.display_width > 0) os << " width=\"" << im.display_width << "\"";
      os << " src=\"data:" << im.mime << ";base64," << Base64Encode(im.bytes) << "\">";
      if (!im.caption.empty()) os << "<figcaption>" << HtmlEscape(im.caption) << "</figcaption>";
      os << "</figure>\n";
    }
    os << "</section>\n";
  }
  os << "<p class=\"note\">Written by cpsim. Definitions: docs/evaluation.md, "
        "docs/report.md.</p>\n</body></html>\n";
  return os.str();
}

std::string EncodePng(const cv::Mat& image) {
  std::vector<std::uint8_t> bytes;
  if (image.empty() || !cv::imencode(".png", image, bytes, {cv::IMWRITE_PNG_COMPRESSION, 6})) {
    throw InputError("report image", "", "an image that can be encoded as PNG");
  }
  return std::string(bytes.begin(), bytes.end());
}

std::string EncodeJpeg(const cv::Mat& image, int quality) {
  std::vector<std::uint8_t> bytes;
  if (image.empty() || !cv::imencode(".jpg", image, bytes, {cv::IMWRITE_JPEG_QUALITY, quality})) {
    throw InputError("report image", "", "an image that can be encoded as JPEG");
  }
  return std::string(bytes.begin(), bytes.end());
}

namespace {

std::string Count(long long n) { return std::to_string(n); }

}  // namespace

HtmlSection EvalReportSection(const EvalReport& report, const std::string& protocol_line) {
  HtmlSection s;
  s.id = "table-i-section";
  s.title = "Table I layout (per category)";
  s.paragraphs.push_back(protocol_line);
  std::vector<const CategoryReport*> rows;
  for (const auto& c : report.categories) rows.push_back(&c);
  rows.push_back(&report.mean);

  HtmlTable t1;
  t1.id = "table-i";
  t1.caption =
      "AP at 0.5 3D IoU, mean 2D error (matched), AP at 15 degrees azimuth, AP at 10 degrees elevation";
  t1.header = {"category", "AP@0.5 3D IoU", "mean 2D error", "AP@15° azimuth", "AP@10° elevation"};
  for (const CategoryReport* c : rows) {
    t1.rows.push_back({c->category, FormatFixed(c->ApIou50()), FormatFixed(c->MeanError2d()),
                       FormatFixed(c->ApAzimuth15()), FormatFixed(c->ApElevation10())});
  }
  t1.rows.push_back(
      {"paper: CenterPose (Objectron test, mean of 9)", "0.7218", "0.0520", "0.8398", "0.8560"});
  t1.note =
      "The paper row is the published CenterPose result on real Objectron test images (arXiv 2109.06161, "
      "Table I), shown for scale only: these numbers come from synthetic frames and the heads named above.";
  const std::string above_one = ApAboveOneNote(report);
  if (!above_one.empty()) {
    t1.note += " " +
               std::string(1, static_cast<char>(std::toupper(static_cast<unsigned char>(above_one[0])))) +
               above_one.substr(1);
  }
  s.tables.push_back(std::move(t1));

  HtmlTable t2;
  t2.id = "further-metrics";
  t2.caption = "Further metrics (means over matched predictions with a measured value)";
  t2.header = {"category",
               "mean 3D IoU",
               "mean azimuth err (°)",
               "mean elevation err (°)",
               "mean rel. dims error",
               "mean metric-scale error",
               "mean ADD (m)",
               "mean ADD-S (m)"};
  for (const CategoryReport* c : rows) {
    t2.rows.push_back(
        {c->category, FormatFixed(c->metrics[kMetricIou].mean),
         FormatFixed(c->metrics[kMetricAzimuth].mean, 2), FormatFixed(c->metrics[kMetricElevation].mean, 2),
         FormatFixed(c->metrics[kMetricRelDims].mean), FormatFixed(c->metrics[kMetricScale].mean),
         FormatFixed(c->metrics[kMetricAdd].mean), FormatFixed(c->metrics[kMetricAddS].mean)});
  }
  s.tables.push_back(std::move(t2));

  HtmlTable t3;
  t3.id = "counts";
  t3.caption = "Counts";
  t3.header = {"category",    "frames",
               "counted",     "GT kept",
               "predictions", "evaluated",
               "matched",     "of which on an already matched GT",
               "unmatched",   "duplicates (strict: FP)",
               "pose failed", "scale failed"};
  for (const CategoryReport* c : rows) {
    const FrameCounts& f = c->frames;
    const PredictionCounts& p = c->predictions;
    t3.rows.push_back({c->category, Count(f.frames), Count(f.frames_counted), Count(f.gt_kept),
                       Count(f.predictions), Count(p.evaluated), Count(p.matched), Count(p.shared_gt),
                       Count(p.unmatched), Count(p.duplicates), Count(p.pose_failed), Count(p.scale_failed)});
  }
  s.tables.push_back(std::move(t3));
  return s;
}

cv::Mat RenderApIouPlot(const EvalReport& report) {
  LinePlot plot;
  plot.title = "AP against the 3D IoU threshold (" + ProtocolName(report.options.protocol) + ")";
  plot.x_label = "3D IoU threshold";
  plot.y_label = "";
  double y_max = 1.0;
  auto add = [&](const CategoryReport& c) {
    const MetricResult& m = c.metrics[kMetricIou];
    if (!m.ap) return;
    PlotSeries s;
    s.name = c.category;
    for (int i = 0; i < kNumThresholds; ++i) {
      s.x.push_back(m.thresholds[i]);
      s.y.push_back((*m.ap)[i]);
      y_max = std::max(y_max, (*m.ap)[i]);
    }
    plot.series.push_back(std::move(s));
  };
  for (const auto& c : report.categories) add(c);
  add(report.mean);
  plot.y_min = 0.0;
  plot.y_max = y_max > 1.0 ? std::ceil(y_max * 10.0) / 10.0 : 1.0;
  // The legend holds up to ~20 names at this height.
  const int height = std::max(420, 60 + 18 * static_cast<int>(plot.series.size()) + 60);
  return RenderLinePlot(plot, 760, height);
}

std::vector<OverlayPick> PickBestWorst(const RecordSet& records) {
  struct Picks {
    const PredictionRecord* best = nullptr;
    const PredictionRecord* worst = nullptr;
  };
  std::map<std::string, Picks> by_category;
  for (const PredictionRecord& r : records.predictions) {
    const std::string& cat = records.categories[static_cast<size_t>(r.category_idx)];
    Picks& p = by_category[cat];
    const double iou = r.values[kMetricIou];
    if (r.outcome == PredictionOutcome::kMatched && (p.best == nullptr || iou > p.best->values[kMetricIou])) {
      p.best = &r;
    }
    if (p.worst == nullptr || iou < p.worst->values[kMetricIou]) p.worst = &r;
  }
  std::vector<OverlayPick> out;
  auto pick = [&](const std::string& cat, const PredictionRecord& r, bool best) {
    OverlayPick o;
    o.category = cat;
    o.dataset = records.datasets[static_cast<size_t>(r.dataset_idx)];
    o.frame_index = r.frame_index;
    o.prediction_index = r.prediction_index;
    o.iou = r.values[kMetricIou];
    o.outcome = PredictionOutcomeName(r.outcome);
    o.best = best;
    out.push_back(std::move(o));
  };
  for (const auto& [cat, p] : by_category) {
    if (p.best != nullptr) pick(cat, *p.best, true);
    if (p.worst != nullptr && p.worst != p.best) pick(cat, *p.worst, false);
  }
  return out;
}

cv::Mat RenderBestWorstSheet(const std::vector<OverlayPick>& picks, const std::vector<DatasetIndex>& datasets,
                             const std::vector<FramePrediction>& predictions, int columns, int tile_width) {
  CPSIM_CHECK(!picks.empty(), "RenderBestWorstSheet needs picks");
  std::map<std::pair<std::string, long long>, const FramePrediction*> by_frame;
  for (const auto& f : predictions) by_frame[{f.dataset, f.frame_index}] = &f;
  std::vector<cv::Mat> tiles;
  std::vector<std::string> captions;
  for (const OverlayPick& p : picks) {
    const DatasetIndex* ds = nullptr;
    for (const auto& d : datasets) {
      if (d.manifest.scene == p.dataset) ds = &d;
    }
    if (ds == nullptr) throw InputError(p.dataset, "", "a dataset of the evaluated suite (for the overlay)");
    const auto it = by_frame.find({p.dataset, p.frame_index});
    if (it == by_frame.end() || p.prediction_index < 0 ||
        static_cast<size_t>(p.prediction_index) >= it->second->objects.size()) {
      throw InputError(p.dataset, "frame " + std::to_string(p.frame_index),
                       "prediction " + std::to_string(p.prediction_index) + " (for the overlay)");
    }
    const FrameAnnotation gt = ds->ReadFrame(p.frame_index);
    const cv::Mat image = ReadFrameRgb(ds->root, gt);
    FramePrediction one;
    one.dataset = p.dataset;
    one.frame_index = p.frame_index;
    one.objects.push_back(it->second->objects[static_cast<size_t>(p.prediction_index)]);
    OverlayOptions o;
    o.scale = std::min(1.0, 1.25 * tile_width / std::max(1, image.cols));
    tiles.push_back(DrawOverlay(image, gt, &one, o));
    char caption[160];
    std::snprintf(caption, sizeof(caption), "%s %s IoU %.2f #%lld%s", p.category.c_str(),
                  p.best ? "best" : "worst", p.iou, p.frame_index,
                  p.outcome == "matched" ? "" : (" " + p.outcome).c_str());
    captions.push_back(caption);
  }
  return ContactSheet(tiles, captions, columns, tile_width);
}

HtmlSection OverlaySection(const RecordSet& records, const std::vector<DatasetIndex>& datasets,
                           const std::vector<FramePrediction>& predictions) {
  HtmlSection s;
  s.id = "overlays";
  s.title = "Best and worst prediction per category (3D IoU)";
  const std::vector<OverlayPick> picks = PickBestWorst(records);
  if (picks.empty()) {
    s.paragraphs.push_back("No evaluated predictions: nothing to show.");
    return s;
  }
  s.paragraphs.push_back(
      "Overlays as drawn by 'cpsim show': ground-truth cuboid green, predicted cuboid (PnP reprojection) "
      "blue, "
      "displacement keypoints blue circles, heatmap keypoints orange crosses; the thick face is the front "
      "(+z). "
      "Per category the matched prediction with the highest 3D IoU (best) and the evaluated prediction with "
      "the "
      "lowest (worst; misses and failed poses count as IoU 0).");
  HtmlTable t;
  t.id = "overlay-picks";
  t.caption = "Picked predictions";
  t.header = {"category", "pick", "dataset", "frame", "prediction", "outcome", "3D IoU"};
  for (const auto& p : picks) {
    t.rows.push_back({p.category, p.best ? "best" : "worst", p.dataset, std::to_string(p.frame_index),
                      std::to_string(p.prediction_index), p.outcome, FormatFixed(p.iou, 3)});
  }
  s.tables.push_back(std::move(t));
  HtmlImage im;
  im.id = "overlay-sheet";
  im.caption = "Contact sheet: best and worst prediction of each category";
  im.mime = "image/jpeg";
  im.bytes = EncodeJpeg(RenderBestWorstSheet(picks, datasets, predictions));
  s.images.push_back(std::move(im));
  return s;
}

void WriteRunHtmlReport(const fs::path& file, const EvalReport& report, const RecordSet& records,
                        const std::vector<DatasetIndex>& datasets,
                        const std::vector<FramePrediction>& predictions,
                        const std::vector<std::pair<std::string, std::string>>& provenance,
                        const std::string& protocol_line) {
  HtmlPage page;
  page.title = "cpsim run report";
  page.summary =
      "Rendered frames with exact ground truth, run through the CenterPose pipeline (heads, keypoint "
      "decoding, "
      "PnP, scale recovery) and evaluated with the Objectron metrics.";
  page.provenance = provenance;
  page.sections.push_back(EvalReportSection(report, protocol_line));
  HtmlImage plot;
  plot.id = "ap-iou-plot";
  plot.caption = "AP against the 3D IoU threshold, per category and mean";
  plot.bytes = EncodePng(RenderApIouPlot(report));
  page.sections.back().images.push_back(std::move(plot));
  page.sections.push_back(OverlaySection(records, datasets, predictions));
  WriteFileAtomic(file, RenderHtmlPage(page));
}

}  // namespace cpsim
