#include "pipeline/report/ablation_report.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/text.h"
#include "pipeline/core/version.h"
#include "pipeline/report/report_html.h"
#include "pipeline/report/viz.h"

namespace fs = std::filesystem;

namespace cpsim {

namespace {

std::string Fixed(const std::optional<double>& v, int digits = 4) { return FormatFixed(v, digits); }

std::string StrategyTitle(Strategy s) {
  switch (s) {
    case Strategy::kDisplacement:
      return "Displacement";
    case Strategy::kHeatmap:
      return "Heatmap";
    case Strategy::kDistance:
      return "Distance";
    case Strategy::kSampling:
      return "Sampling";
    case Strategy::kDispHeatmap:
      return "Disp.+Heatmap";
  }
  return "?";
}

std::string DimsTitle(DimsSource d) {
  switch (d) {
    case DimsSource::kLifting:
      return "Keypoint lifting (no dims)";
    case DimsSource::kPredicted:
      return "Predicted dims";
    case DimsSource::kGroundTruth:
      return "Ground-truth dims";
  }
  return "?";
}

// Paper values (docs/reference.md#published-numbers).
std::optional<double> PaperTable2(Strategy s) {
  switch (s) {
    case Strategy::kDisplacement:
      return 0.7134;
    case Strategy::kHeatmap:
      return 0.6951;
    case Strategy::kDistance:
      return 0.7117;
    case Strategy::kSampling:
      return 0.7170;
    case Strategy::kDispHeatmap:
      return 0.7218;
  }
  return std::nullopt;
}

}  // namespace

namespace {

std::string MarkdownRow(const std::vector<std::string>& cells) {
  std::string s = "|";
  for (const auto& c : cells) s += " " + c + " |";
  return s + "\n";
}

std::string MarkdownRule(size_t n) {
  std::string s = "|";
  for (size_t i = 0; i < n; ++i) s += "---|";
  return s + "\n";
}

std::vector<std::string> HeadlineCells(const AblationMetrics& m) {
  std::vector<std::string> cells;
  for (AblationMetric k : kAllAblationMetrics) cells.push_back(Fixed(m.Get(k)));
  return cells;
}

std::vector<std::string> HeadlineHeader() {
  std::vector<std::string> h;
  for (AblationMetric k : kAllAblationMetrics) h.emplace_back(AblationMetricLabel(k));
  return h;
}

std::string SeriesTitle(const AblationSweep& sw, size_t series) {
  const AblationConfigResult& r = sw.runs.front()[series];
  switch (sw.spec.series) {
    case SweepSeries::kStrategies:
      return StrategyTitle(r.strategy);
    case SweepSeries::kDims:
      return DimsTitle(r.dims);
    case SweepSeries::kBase:
      return StrategyTitle(r.strategy) + ", " + DimsSourceName(r.dims) + " dims";
  }
  return "?";
}

// The tables of the ablation, shared by the Markdown and HTML writers.
struct TableText {
  std::string id, caption;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string note;
};

// Whether any AP of `c` (any category or the mean) exceeds 1.
bool ApAboveOne(const AblationConfigResult& c) {
  auto above = [](const AblationMetrics& m) {
    for (AblationMetric k :
         {AblationMetric::kApIou50, AblationMetric::kApAzimuth15, AblationMetric::kApElevation10}) {
      if (m.Get(k).value_or(0.0) > 1.0) return true;
    }
    return false;
  };
  if (above(c.mean)) return true;
  for (const auto& m : c.per_category) {
    if (above(m)) return true;
  }
  return false;
}

bool AnyApAboveOne(const std::vector<AblationConfigResult>& configs) {
  for (const auto& c : configs) {
    if (ApAboveOne(c)) return true;
  }
  return false;
}

// Appended to the note of a table holding an AP above 1.
const char kApAboveOneNote[] =
    " Some AP values exceed 1: under nearest matching (protocols centerpose and objectron) every duplicate "
    "detection of a GT counts as a true positive, so recall and AP can exceed 1 (docs/evaluation.md, "
    "\"Average precision\"); the strict protocol counts duplicates as false positives.";

// Table II: AP@0.5 per strategy and category, with the paper's mean.
TableText Table2(const AblationResult& r) {
  TableText t;
  t.id = "table-ii";
  t.caption = "Table II: decoding strategies, AP@0.5 3D IoU per category";
  t.header = {"strategy"};
  for (const auto& c : r.categories) t.header.push_back(c);
  t.header.push_back("mean");
  t.header.push_back("paper mean");
  for (const auto& c : r.table2) {
    std::vector<std::string> row = {StrategyTitle(c.strategy)};
    for (const auto& cat : r.categories) {
      const AblationMetrics* m = c.Category(cat);
      row.push_back(Fixed(m ? m->Get(AblationMetric::kApIou50) : std::nullopt));
    }
    row.push_back(Fixed(c.mean.Get(AblationMetric::kApIou50)));
    row.push_back(Fixed(PaperTable2(c.strategy)));
    t.rows.push_back(std::move(row));
  }
  t.note = r.protocol_line + ". Rows: decoding strategies; dims " + DimsSourceName(r.table2.front().dims) +
           ". Paper mean: CenterPose Table II on Objectron (arXiv 2109.06161).";
  if (AnyApAboveOne(r.table2)) t.note += kApAboveOneNote;
  return t;
}

// Table II: every headline metric per strategy (mean over categories).
TableText Table2Headline(const AblationResult& r) {
  TableText h;
  h.id = "table-ii-headline";
  h.caption = "Table II: every headline metric (mean over categories)";
  h.header = {"strategy"};
  for (const auto& x : HeadlineHeader()) h.header.push_back(x);
  h.header.push_back("pose failed");
  for (const auto& c : r.table2) {
    std::vector<std::string> row = {StrategyTitle(c.strategy)};
    for (const auto& x : HeadlineCells(c.mean)) row.push_back(x);
    row.push_back(std::to_string(c.mean.pose_failed) + "/" + std::to_string(c.mean.evaluated));
    h.rows.push_back(std::move(row));
  }
  h.note = r.protocol_line + ". Rows: decoding strategies; dims " + DimsSourceName(r.table2.front().dims) +
           ". Recall: GT with at least one matched prediction whose pose is ok.";
  if (AnyApAboveOne(r.table2)) h.note += kApAboveOneNote;
  return h;
}

// Table III in the paper's columns (book, laptop, others, mean) with the paper's rows.
TableText Table3(const AblationResult& r) {
  TableText t;
  t.id = "table-iii";
  t.caption = "Table III: dims source (paper columns)";
  t.header = {"method",      "dim. error book", "dim. error laptop", "dim. error others", "dim. error mean",
              "AP@0.5 book", "AP@0.5 laptop",   "AP@0.5 others",     "AP@0.5 mean"};
  for (const auto& c : r.table3) {
    std::vector<std::string> row = {DimsTitle(c.dims)};
    for (const auto& v : Table3Columns(c, AblationMetric::kMeanRelDimsError)) row.push_back(Fixed(v));
    for (const auto& v : Table3Columns(c, AblationMetric::kApIou50)) row.push_back(Fixed(v));
    t.rows.push_back(std::move(row));
  }
  t.rows.push_back(
      {"paper: keypoint lifting", "n/a", "n/a", "n/a", "n/a", "0.3999", "0.5159", "0.6540", "0.6104"});
  t.rows.push_back({"paper: predicted dims (convGRU)", "0.7440", "0.6799", "0.2475", "0.3507", "0.5565",
                    "0.6766", "0.7519", "0.7218"});
  t.rows.push_back(
      {"paper: ground-truth dims", "n/a", "n/a", "n/a", "n/a", "0.6955", "0.6942", "0.7907", "0.7694"});
  t.note =
      r.protocol_line + ". Rows: dims sources; strategy " + StrategyName(r.table3.front().strategy) +
      ". Dim. error: mean relative-dims error over matched predictions (sum over axes of |r_pred - r_gt| / "
      "r_gt). Others: mean over the categories present other than book and laptop; mean: over all present. "
      "Paper rows: CenterPose Table III on Objectron (arXiv 2109.06161).";
  if (AnyApAboveOne(r.table3)) t.note += kApAboveOneNote;
  return t;
}

// Table III per category: AP@0.5 and mean rel. dims error.
TableText Table3PerCategory(const AblationResult& r) {
  TableText pc;
  pc.id = "table-iii-categories";
  pc.caption = "Table III per category: AP@0.5 3D IoU and mean rel. dims error";
  pc.header = {"method", "metric"};
  for (const auto& c : r.categories) pc.header.push_back(c);
  pc.header.push_back("mean");
  for (const auto& c : r.table3) {
    for (AblationMetric m : {AblationMetric::kApIou50, AblationMetric::kMeanRelDimsError}) {
      std::vector<std::string> row = {DimsTitle(c.dims), AblationMetricLabel(m)};
      for (const auto& cat : r.categories) {
        const AblationMetrics* x = c.Category(cat);
        row.push_back(Fixed(x ? x->Get(m) : std::nullopt));
      }
      row.push_back(Fixed(c.mean.Get(m)));
      pc.rows.push_back(std::move(row));
    }
  }
  pc.note =
      r.protocol_line + ". Rows: dims sources; strategy " + StrategyName(r.table3.front().strategy) + ".";
  if (AnyApAboveOne(r.table3)) pc.note += kApAboveOneNote;
  return pc;
}

// One sweep: the headline metrics per level and series.
TableText SweepTable(const AblationResult& r, const AblationSweep& sw) {
  TableText t;
  t.id = "sweep-" + sw.spec.term;
  for (char& ch : t.id) {
    if (ch == '_') ch = '-';
  }
  t.caption = "Sweep of " + sw.spec.term + ": " + sw.spec.what;
  t.header = {sw.spec.term, "series"};
  for (const auto& x : HeadlineHeader()) t.header.push_back(x);
  for (size_t l = 0; l < sw.spec.levels.size(); ++l) {
    for (size_t s = 0; s < sw.series.size(); ++s) {
      std::vector<std::string> row = {FormatShortest(sw.spec.levels[l]), SeriesTitle(sw, s)};
      for (const auto& x : HeadlineCells(sw.runs[l][s].mean)) row.push_back(x);
      t.rows.push_back(std::move(row));
    }
  }
  t.note =
      r.protocol_line + ". Series: " +
      (sw.spec.series == SweepSeries::kStrategies ? "decoding strategies, dims " + DimsSourceName(r.base.dims)
       : sw.spec.series == SweepSeries::kDims
           ? "dims sources, strategy " + StrategyName(r.base.strategy)
           : "the base configuration (strategy " + StrategyName(r.base.strategy) + ", dims " +
                 DimsSourceName(r.base.dims) + ")") +
      "; every other synthetic-network parameter as in the base heads. Values: mean over categories.";
  for (const auto& row : sw.runs) {
    if (AnyApAboveOne(row)) {
      t.note += kApAboveOneNote;
      break;
    }
  }
  return t;
}

std::vector<TableText> AblationTables(const AblationResult& r) {
  std::vector<TableText> tables;
  if (!r.table2.empty()) {
    tables.push_back(Table2(r));
    tables.push_back(Table2Headline(r));
  }
  if (!r.table3.empty()) {
    tables.push_back(Table3(r));
    tables.push_back(Table3PerCategory(r));
  }
  for (const AblationSweep& sw : r.sweeps) tables.push_back(SweepTable(r, sw));
  return tables;
}

}  // namespace

std::string SweepPlotName(const AblationSweep& sw) { return "sweep_" + sw.spec.term + ".png"; }

std::string AblationToMarkdown(const AblationResult& r) {
  std::ostringstream os;
  os << "# cpsim ablation\n\n" << r.protocol_line << ".\n\n";
  os << "Base configuration: heads " << r.base.heads << ", strategy " << StrategyName(r.base.strategy)
     << ", dims " << DimsSourceName(r.base.dims) << ". " << r.heads_variants << " heads variants, "
     << r.configurations
     << " configurations evaluated. Definitions: docs/ablation.md, docs/evaluation.md.\n\n";
  const std::vector<TableText> tables = AblationTables(r);
  size_t sweep_idx = 0;
  for (const TableText& t : tables) {
    os << "## " << t.caption << "\n\n" << t.note << "\n\n";
    os << MarkdownRow(t.header) << MarkdownRule(t.header.size());
    for (const auto& row : t.rows) os << MarkdownRow(row);
    os << "\n";
    if (t.id.rfind("sweep-", 0) == 0 && sweep_idx < r.sweeps.size()) {
      os << "![" << r.sweeps[sweep_idx].spec.term << "](plots/" << SweepPlotName(r.sweeps[sweep_idx])
         << ")\n\n";
      ++sweep_idx;
    }
  }
  if (!r.sweeps_note.empty()) os << "**Sweeps:** " << r.sweeps_note << "\n\n";
  return os.str();
}

namespace {

OrderedJson MetricsJson(const AblationMetrics& m) {
  OrderedJson j;
  for (AblationMetric k : kAllAblationMetrics) j[AblationMetricName(k)] = ToJson(m.Get(k));
  j["gt"] = m.gt;
  j["evaluated"] = m.evaluated;
  j["matched"] = m.matched;
  j["pose_failed"] = m.pose_failed;
  return j;
}

OrderedJson ConfigJson(const AblationConfigResult& c) {
  OrderedJson j;
  j["heads"] = c.heads;
  j["overrides"] = c.overrides;
  j["strategy"] = StrategyName(c.strategy);
  j["dims"] = DimsSourceName(c.dims);
  OrderedJson m;
  for (size_t i = 0; i < c.categories.size(); ++i) m[c.categories[i]] = MetricsJson(c.per_category[i]);
  m["mean"] = MetricsJson(c.mean);
  j["metrics"] = m;
  return j;
}

}  // namespace

OrderedJson AblationToJson(const AblationResult& r) {
  OrderedJson j;
  j["format"] = "cpsim-ablation";
  j["version"] = 1;
  j["protocol_line"] = r.protocol_line;
  j["provenance"] = r.provenance;
  j["categories"] = r.categories;
  j["table2"] = OrderedJson::array();
  for (const auto& c : r.table2) j["table2"].push_back(ConfigJson(c));
  j["table3"] = OrderedJson::array();
  for (const auto& c : r.table3) {
    OrderedJson cj = ConfigJson(c);
    OrderedJson cols;
    for (AblationMetric m : {AblationMetric::kMeanRelDimsError, AblationMetric::kApIou50}) {
      const auto v = Table3Columns(c, m);
      cols[AblationMetricName(m)] = {
          {"book", ToJson(v[0])}, {"laptop", ToJson(v[1])}, {"others", ToJson(v[2])}, {"mean", ToJson(v[3])}};
    }
    cj["paper_columns"] = cols;
    j["table3"].push_back(cj);
  }
  j["sweeps"] = OrderedJson::array();
  for (const auto& sw : r.sweeps) {
    OrderedJson s;
    s["term"] = sw.spec.term;
    s["what"] = sw.spec.what;
    s["levels"] = sw.spec.levels;
    s["series_kind"] = SweepSeriesName(sw.spec.series);
    s["series"] = sw.series;
    s["watch"] = AblationMetricName(sw.spec.watch);
    s["plot"] = "plots/" + SweepPlotName(sw);
    OrderedJson runs = OrderedJson::array();
    for (const auto& row : sw.runs) {
      OrderedJson rj = OrderedJson::array();
      for (const auto& c : row) rj.push_back(ConfigJson(c));
      runs.push_back(rj);
    }
    s["runs"] = runs;
    j["sweeps"].push_back(s);
  }
  j["sweeps_note"] = r.sweeps_note;
  return j;
}

namespace {

std::string CsvNum(const std::optional<double>& v) {
  if (!v) return "";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.10g", *v);
  return buf;
}

// Protocol columns every CSV row carries: protocol, heads, head seed, data, frames.
struct CsvContext {
  std::string protocol, head_seed, data_line;
};

CsvContext ContextOf(const AblationResult& r) {
  CsvContext c;
  c.protocol = r.provenance.value("protocol", "");
  c.head_seed = std::to_string(r.provenance.at("base").value("seed", 0ULL));
  c.data_line = r.provenance.value("data_line", "");
  return c;
}

std::string CsvHeader(const std::vector<std::string>& lead) {
  std::vector<std::string> h = {"protocol", "heads", "overrides", "head_seed", "data"};
  for (const auto& x : lead) h.push_back(x);
  h.push_back("strategy");
  h.push_back("dims");
  h.push_back("category");
  for (AblationMetric m : kAllAblationMetrics) h.emplace_back(AblationMetricName(m));
  for (const char* x : {"gt", "evaluated", "matched", "pose_failed"}) h.emplace_back(x);
  return Join(h, ",") + "\n";
}

void CsvRows(std::ostringstream& os, const CsvContext& ctx, const std::vector<std::string>& lead,
             const AblationConfigResult& c) {
  auto row = [&](const std::string& category, const AblationMetrics& m) {
    std::vector<std::string> f = {ctx.protocol, CsvField(c.heads), CsvField(c.overrides), ctx.head_seed,
                                  CsvField(ctx.data_line)};
    for (const auto& x : lead) f.push_back(CsvField(x));
    f.push_back(StrategyName(c.strategy));
    f.push_back(DimsSourceName(c.dims));
    f.push_back(category);
    for (AblationMetric k : kAllAblationMetrics) f.push_back(CsvNum(m.Get(k)));
    f.push_back(std::to_string(m.gt));
    f.push_back(std::to_string(m.evaluated));
    f.push_back(std::to_string(m.matched));
    f.push_back(std::to_string(m.pose_failed));
    os << Join(f, ",") << "\n";
  };
  for (size_t i = 0; i < c.categories.size(); ++i) row(c.categories[i], c.per_category[i]);
  row("mean", c.mean);
}

}  // namespace

std::string Table2Csv(const AblationResult& r) {
  std::ostringstream os;
  os << CsvHeader({});
  const CsvContext ctx = ContextOf(r);
  for (const auto& c : r.table2) CsvRows(os, ctx, {}, c);
  return os.str();
}

std::string Table3Csv(const AblationResult& r) {
  std::ostringstream os;
  os << CsvHeader({});
  const CsvContext ctx = ContextOf(r);
  for (const auto& c : r.table3) {
    CsvRows(os, ctx, {}, c);
    // The paper's column groups as extra rows (metrics other than these two empty).
    const auto dims = Table3Columns(c, AblationMetric::kMeanRelDimsError);
    const auto ap = Table3Columns(c, AblationMetric::kApIou50);
    const char* names[4] = {"paper_column:book", "paper_column:laptop", "paper_column:others",
                            "paper_column:mean"};
    for (int k = 0; k < 4; ++k) {
      AblationMetrics m;
      m.values[static_cast<size_t>(AblationMetric::kApIou50)] = ap[k];
      m.values[static_cast<size_t>(AblationMetric::kMeanRelDimsError)] = dims[k];
      std::vector<std::string> f = {ctx.protocol,
                                    CsvField(c.heads),
                                    CsvField(c.overrides),
                                    ctx.head_seed,
                                    CsvField(ctx.data_line),
                                    StrategyName(c.strategy),
                                    DimsSourceName(c.dims),
                                    names[k]};
      for (AblationMetric x : kAllAblationMetrics) f.push_back(CsvNum(m.Get(x)));
      for (int e = 0; e < 4; ++e) f.emplace_back("");
      os << Join(f, ",") << "\n";
    }
  }
  return os.str();
}

std::string SweepsCsv(const AblationResult& r) {
  std::ostringstream os;
  os << CsvHeader({"term", "level", "series"});
  const CsvContext ctx = ContextOf(r);
  for (const auto& sw : r.sweeps) {
    for (size_t l = 0; l < sw.runs.size(); ++l) {
      for (size_t s = 0; s < sw.series.size(); ++s) {
        CsvRows(os, ctx, {sw.spec.term, FormatShortest(sw.spec.levels[l]), sw.series[s]}, sw.runs[l][s]);
      }
    }
  }
  return os.str();
}

namespace {

// OpenCV's Hershey fonts draw ASCII only: "°" would come out as "??".
std::string AsciiLabel(std::string s) {
  const std::string degree = "\u00b0";
  for (size_t at = s.find(degree); at != std::string::npos; at = s.find(degree))
    s.replace(at, degree.size(), " deg");
  return s;
}

// The legend entry of series `s` (RenderLinePlot's legend has room for about
// 16 characters): the series name, except for the base series, named by its
// strategy when its dims are predicted and "base" otherwise (the tables say
// which configuration that is).
std::string LegendName(const AblationSweep& sw, size_t s) {
  if (sw.spec.series != SweepSeries::kBase) return sw.series[s];
  const AblationConfigResult& r = sw.runs.front()[s];
  return r.dims == DimsSource::kPredicted ? StrategyName(r.strategy) : std::string("base");
}

}  // namespace

cv::Mat RenderSweepPlot(const AblationSweep& sw) {
  auto panel = [&](AblationMetric m) {
    LinePlot plot;
    // (The y label is left empty: RenderLinePlot draws it where a long one would overlap the title.)
    plot.title = AsciiLabel(AblationMetricLabel(m)) + " vs " + sw.spec.term + " (mean over categories)";
    plot.x_label = sw.spec.term;
    plot.y_label = "";
    const bool fraction = m == AblationMetric::kApIou50 || m == AblationMetric::kApAzimuth15 ||
                          m == AblationMetric::kApElevation10 || m == AblationMetric::kRecall ||
                          m == AblationMetric::kMeanIou;
    double y_max = 1.0;
    for (size_t s = 0; s < sw.series.size(); ++s) {
      PlotSeries series;
      series.name = LegendName(sw, s);
      for (size_t l = 0; l < sw.runs.size(); ++l) {
        const std::optional<double> v = sw.runs[l][s].mean.Get(m);
        series.x.push_back(sw.spec.levels[l]);
        series.y.push_back(v ? *v : std::nan(""));
        if (v) y_max = std::max(y_max, *v);
      }
      plot.series.push_back(std::move(series));
    }
    if (fraction) {
      plot.y_min = 0.0;
      plot.y_max = y_max > 1.0 ? std::ceil(y_max * 10.0) / 10.0 : 1.0;
    } else {
      // Errors: from 0 to a little above the largest value.
      double top = 0.0;
      for (const auto& series : plot.series) {
        for (double y : series.y) {
          if (std::isfinite(y)) top = std::max(top, y);
        }
      }
      plot.y_min = 0.0;
      plot.y_max = top > 0.0 ? 1.05 * top : 1.0;
    }
    return RenderLinePlot(plot, 620, 400);
  };
  cv::Mat left = panel(AblationMetric::kApIou50);
  const AblationMetric second =
      sw.spec.watch == AblationMetric::kApIou50 ? AblationMetric::kMeanError2d : sw.spec.watch;
  cv::Mat right = panel(second);
  cv::Mat out;
  cv::hconcat(left, right, out);
  return out;
}

void WriteAblationHtml(const fs::path& file, const AblationResult& r,
                       const std::vector<DatasetIndex>& datasets,
                       const std::map<std::string, std::string>& plots) {
  HtmlPage page;
  page.title = "cpsim ablation report";
  page.summary =
      "The decoding-strategy grid (paper Table II), the dims-source grid (Table III) and sweeps of every "
      "synthetic-network error term, on rendered frames with exact ground truth.";
  page.provenance.emplace_back("cpsim", kCpsimVersion);
  page.provenance.emplace_back("protocol and data", r.protocol_line);
  page.provenance.emplace_back("data", r.provenance.value("data", ""));
  page.provenance.emplace_back("base heads", r.base.heads);
  page.provenance.emplace_back("configurations", std::to_string(r.configurations) + " evaluated from " +
                                                     std::to_string(r.heads_variants) + " heads variants");
  page.provenance.emplace_back("files",
                               "ablation.md, ablation.json, table2.csv, table3.csv, sweeps.csv, plots/, "
                               "report/ (base configuration: report.md, report.json, report.csv)");
  HtmlSection base = EvalReportSection(r.base.report, r.protocol_line);
  base.title = "Table I layout of the base configuration";
  page.sections.push_back(std::move(base));
  HtmlSection grids;
  grids.id = "ablation";
  grids.title = "Ablation tables";
  for (const TableText& t : AblationTables(r)) {
    HtmlTable h;
    h.id = t.id;
    h.caption = t.caption;
    h.header = t.header;
    h.rows = t.rows;
    h.note = t.note;
    grids.tables.push_back(std::move(h));
  }
  if (!r.sweeps_note.empty()) grids.paragraphs.push_back(r.sweeps_note);
  page.sections.push_back(std::move(grids));
  if (!r.sweeps.empty()) {
    HtmlSection s;
    s.id = "sweep-plots";
    s.title = "Sweep plots";
    s.paragraphs.push_back(r.protocol_line +
                           ". Left: AP@0.5 3D IoU; right: the metric the term should move most.");
    for (const auto& sw : r.sweeps) {
      HtmlImage im;
      im.id = "plot-" + sw.spec.term;
      im.caption = sw.spec.term + ": " + sw.spec.what;
      im.bytes = plots.at(sw.spec.term);
      s.images.push_back(std::move(im));
    }
    page.sections.push_back(std::move(s));
  }
  page.sections.push_back(OverlaySection(r.base_records, datasets, r.base_predictions));
  WriteFileAtomic(file, RenderHtmlPage(page));
}

}  // namespace cpsim
