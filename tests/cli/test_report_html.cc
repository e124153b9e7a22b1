// The HTML report: base64 and escaping against known values, the page of
// `cpsim run` (self-contained, Table I rows, best/worst overlays), rendering in
// headless Chromium (the DOM holds the table rows, the screenshot is not blank),
// and the run's files being the same bytes for any thread count.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "pipeline/core/fs_util.h"
#include "pipeline/core/text.h"
#include "pipeline/report/ablation_report.h"
#include "pipeline/report/report_html.h"
#include "sim/jobs/ablate_job.h"
#include "sim/jobs/regress_job.h"
#include "sim/jobs/run_job.h"
#include "tests/testing/matchers.h"

namespace cpsim::cli {
namespace {

namespace fs = std::filesystem;

TEST(ReportHtml, Base64MatchesRfc4648TestVectors) {
  // RFC 4648 section 10.
  EXPECT_EQ(Base64Encode(""), "");
  EXPECT_EQ(Base64Encode("f"), "Zg==");
  EXPECT_EQ(Base64Encode("fo"), "Zm8=");
  EXPECT_EQ(Base64Encode("foo"), "Zm9v");
  EXPECT_EQ(Base64Encode("foob"), "Zm9vYg==");
  EXPECT_EQ(Base64Encode("fooba"), "Zm9vYmE=");
  EXPECT_EQ(Base64Encode("foobar"), "Zm9vYmFy");
  // High bytes (a PNG signature): 89 50 4E 47 0D 0A 1A 0A.
  EXPECT_EQ(Base64Encode(std::string("\x89PNG\r\n\x1a\n", 8)), "iVBORw0KGgo=");
  EXPECT_EQ(Base64Encode(std::string("\xff\xfe\xfd", 3)), "//79");
}

TEST(ReportHtml, EscapesMarkup) {
  EXPECT_EQ(HtmlEscape("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&#39;");
  HtmlPage page;
  page.title = "<script>alert(1)</script>";
  HtmlSection s;
  HtmlTable t;
  t.id = "t";
  t.header = {"x"};
  t.rows = {{"<img src=x onerror=y>"}};
  s.tables.push_back(t);
  page.sections.push_back(s);
  const std::string html = RenderHtmlPage(page);
  EXPECT_EQ(html.find("<script>"), std::string::npos);
  EXPECT_EQ(html.find("<img src=x"), std::string::npos);
  EXPECT_NE(html.find("&lt;img src=x onerror=y&gt;"), std::string::npos);
}

// A small `cpsim run` (3 categories, 3 frames each, synthetic:typical).
RunOptions SmallRun(const fs::path& out, int threads) {
  RunOptions o;
  o.out = out;
  o.categories = {"book", "chair", "mug"};
  o.frames = 3;
  o.seed = 4;
  o.infer.heads = ParseHeadSourceSpec("synthetic:typical");
  o.threads = threads;
  o.progress = sim::ProgressMode::kNone;
  return o;
}

// Runs `command`, returning its exit status and stdout.
std::pair<int, std::string> Shell(const std::string& command) {
  std::string out;
  FILE* p = popen(command.c_str(), "r");
  if (p == nullptr) return {-1, out};
  char buf[4096];
  size_t n = 0;
  while ((n = fread(buf, 1, sizeof(buf), p)) > 0) out.append(buf, n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

// The Chromium binary, or "" (Debian package chromium).
std::string FindChromium() {
  for (const char* c : {"/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome"}) {
    if (fs::exists(c)) return c;
  }
  return "";
}

class RunReport : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // One folder per process: ctest runs each test of this suite in its own process, maybe in parallel.
    dir_ =
        new fs::path(fs::temp_directory_path() / "cpsim_tests" / ("RunReport-" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    std::ostringstream log;
    result_ = new RunResult(RunMainJob(SmallRun(*dir_ / "run", 2), log));
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    delete result_;
    delete dir_;
  }
  static fs::path Html() { return *dir_ / "run" / "report" / "index.html"; }
  static fs::path* dir_;
  static RunResult* result_;
};
fs::path* RunReport::dir_ = nullptr;
RunResult* RunReport::result_ = nullptr;

TEST_F(RunReport, PageIsSelfContainedWithTableIAndOverlays) {
  ASSERT_TRUE(fs::exists(Html()));
  const std::string html = ReadFileBytes(Html());
  // Self-contained: no external resource, every image a data URI.
  EXPECT_EQ(html.find("http://"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  const std::regex src("src=\"([^\"]{0,16})");
  int images = 0;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), src); it != std::sregex_iterator(); ++it) {
    EXPECT_EQ((*it)[1].str().substr(0, 11), "data:image/") << (*it)[1].str();
    ++images;
  }
  EXPECT_EQ(images, 2);  // the AP plot and the overlay contact sheet
  // Table I: one row per category, the mean row and the paper's row.
  EXPECT_NE(html.find("<table id=\"table-i\">"), std::string::npos);
  for (const char* row : {"<tr><td>book</td>", "<tr><td>chair</td>", "<tr><td>mug</td>",
                          "<tr class=\"mean\"><td>mean</td>", "<tr class=\"paper\"><td>paper: CenterPose"}) {
    EXPECT_NE(html.find(row), std::string::npos) << row;
  }
  // The Table I cells are the report's values.
  const CategoryReport& book = result_->report.categories.front();
  ASSERT_EQ(book.category, "book");
  EXPECT_NE(html.find("<tr><td>book</td><td>" + FormatFixed(book.ApIou50()) + "</td><td>" +
                      FormatFixed(book.MeanError2d()) + "</td>"),
            std::string::npos);
  // Protocol and provenance.
  for (const char* s :
       {"Protocol and provenance", "cpsim run --categories book,chair,mug --frames 3 --data-seed 4",
        "synthetic:typical", "Protocol centerpose"}) {
    EXPECT_NE(html.find(s), std::string::npos) << s;
  }
  // Best and worst per category.
  EXPECT_NE(html.find("<table id=\"overlay-picks\">"), std::string::npos);
  for (const char* s : {"<tr><td>book</td><td>best</td>", "<tr><td>chair</td><td>best</td>",
                        "<tr><td>mug</td><td>best</td>"}) {
    EXPECT_NE(html.find(s), std::string::npos) << s;
  }
}

TEST_F(RunReport, BestAndWorstPicksFollowTheRecords) {
  RecordSet records;
  ReadRecordsFile(*dir_ / "run" / "report" / "records.jsonl", &records);
  const std::vector<OverlayPick> picks = PickBestWorst(records);
  ASSERT_FALSE(picks.empty());
  for (const OverlayPick& p : picks) {
    double best = -1, worst = 2;
    for (const PredictionRecord& r : records.predictions) {
      if (records.categories[r.category_idx] != p.category) continue;
      if (r.outcome == PredictionOutcome::kMatched) best = std::max(best, r.values[kMetricIou]);
      worst = std::min(worst, r.values[kMetricIou]);
    }
    EXPECT_EQ(p.iou, p.best ? best : worst) << p.category << (p.best ? " best" : " worst");
  }
}

TEST_F(RunReport, RendersInHeadlessChromium) {
  const std::string chromium = FindChromium();
  ASSERT_FALSE(chromium.empty()) << "Chromium is required for this test and was not found: install it with "
                                    "'apt-get install -y chromium' "
                                    "(Debian package chromium; CI installs it)";
  const fs::path work = testing::TestTempDir();
  const std::string flags =
      " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking "
      "--disable-component-update --disable-sync --user-data-dir=";
  const std::string url = "file://" + fs::absolute(Html()).string();
  // DOM after parsing: the table rows are there.
  const auto [dom_status, dom] = Shell("timeout 120 " + chromium + flags + (work / "profile-dom").string() +
                                       " --dump-dom '" + url + "' 2>/dev/null");
  ASSERT_EQ(dom_status, 0) << "chromium --dump-dom failed";
  EXPECT_NE(dom.find("id=\"table-i\""), std::string::npos);
  for (const char* row : {"<td>book</td>", "<td>chair</td>", "<td>mug</td>", "<td>mean</td>"}) {
    EXPECT_NE(dom.find(row), std::string::npos) << row;
  }
  EXPECT_NE(dom.find("id=\"overlay-sheet\""), std::string::npos);
  // Screenshot: not blank.
  const fs::path shot = work / "shot.png";
  const auto [shot_status, shot_log] =
      Shell("timeout 120 " + chromium + flags + (work / "profile-shot").string() +
            " --screenshot=" + shot.string() + " --window-size=1200,2000 '" + url + "' 2>&1");
  ASSERT_EQ(shot_status, 0) << shot_log;
  const cv::Mat im = cv::imread(shot.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(im.empty()) << "no screenshot written: " << shot_log;
  EXPECT_EQ(im.cols, 1200);
  EXPECT_EQ(im.rows, 2000);
  // Text, tables and pictures: many pixels differ from the white background,
  // and the overlay pictures bring many distinct colours.
  long long non_white = 0;
  std::set<int> colours;
  for (int y = 0; y < im.rows; ++y) {
    for (int x = 0; x < im.cols; ++x) {
      const cv::Vec3b c = im.at<cv::Vec3b>(y, x);
      if (c[0] < 240 || c[1] < 240 || c[2] < 240) ++non_white;
      colours.insert((c[0] >> 3) << 10 | (c[1] >> 3) << 5 | (c[2] >> 3));
    }
  }
  EXPECT_GT(non_white, static_cast<long long>(im.total() / 20)) << "screenshot nearly blank";
  EXPECT_GT(colours.size(), 500u);
}

// The ablation's page (OUT/report/index.html of `cpsim ablate`): self-contained,
// with the Table II / III tables, one plot per sweep and the overlay sheet, and
// it renders in headless Chromium with those elements in the DOM.
TEST(AblationReport, PageIsSelfContainedAndRendersInHeadlessChromium) {
  const std::string chromium = FindChromium();
  ASSERT_FALSE(chromium.empty()) << "Chromium is required for this test and was not found: install it with "
                                    "'apt-get install -y chromium'";
  const fs::path work = testing::TestTempDir();
  AblateOptions o;
  o.out = work / "ablate";
  o.categories = {"book", "mug"};
  o.frames = 2;
  o.seed = 4;
  o.samples_per_pixel = 1;
  o.strategies = {Strategy::kDisplacement, Strategy::kDispHeatmap};
  o.sweep_specs = {ParseSweepSpec("disp_sigma=0,0.1"), ParseSweepSpec("dims_sigma=0,0.3")};
  o.threads = 2;
  o.progress = sim::ProgressMode::kNone;
  std::ostringstream log;
  RunAblateJob(o, log);
  const fs::path html_file = o.out / "report" / "index.html";
  const std::string html = ReadFileBytes(html_file);
  EXPECT_EQ(html.find("http://"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  int images = 0;
  const std::regex src("src=\"([^\"]{0,16})");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), src); it != std::sregex_iterator(); ++it) {
    EXPECT_EQ((*it)[1].str().substr(0, 11), "data:image/") << (*it)[1].str();
    ++images;
  }
  EXPECT_EQ(images, 3);  // two sweep plots and the overlay contact sheet
  const std::string flags =
      " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking "
      "--disable-component-update --disable-sync --user-data-dir=";
  const std::string url = "file://" + fs::absolute(html_file).string();
  const auto [dom_status, dom] = Shell("timeout 120 " + chromium + flags + (work / "profile-dom").string() +
                                       " --dump-dom '" + url + "' 2>/dev/null");
  ASSERT_EQ(dom_status, 0) << "chromium --dump-dom failed";
  for (const char* id : {"id=\"table-i\"", "id=\"table-ii\"", "id=\"table-iii\"", "id=\"sweep-disp-sigma\"",
                         "id=\"plot-disp_sigma\"", "id=\"plot-dims_sigma\"", "id=\"overlay-sheet\""}) {
    EXPECT_NE(dom.find(id), std::string::npos) << id;
  }
  for (const char* cell :
       {"<td>Displacement</td>", "<td>Disp.+Heatmap</td>", "<td>Keypoint lifting (no dims)</td>"}) {
    EXPECT_NE(dom.find(cell), std::string::npos) << cell;
  }
  const fs::path shot = work / "shot.png";
  const auto [shot_status, shot_log] =
      Shell("timeout 120 " + chromium + flags + (work / "profile-shot").string() +
            " --screenshot=" + shot.string() + " --window-size=1200,2000 '" + url + "' 2>&1");
  ASSERT_EQ(shot_status, 0) << shot_log;
  const cv::Mat im = cv::imread(shot.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(im.empty()) << "no screenshot written: " << shot_log;
  long long non_white = 0;
  for (int y = 0; y < im.rows; ++y) {
    for (int x = 0; x < im.cols; ++x) {
      const cv::Vec3b c = im.at<cv::Vec3b>(y, x);
      if (c[0] < 240 || c[1] < 240 || c[2] < 240) ++non_white;
    }
  }
  EXPECT_GT(non_white, static_cast<long long>(im.total() / 20)) << "screenshot nearly blank";
}

// The files under `root`, relative to it, sorted.
std::vector<std::string> FilesUnder(const fs::path& root) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_regular_file()) out.push_back(fs::relative(e.path(), root).string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(RunJob, SameBytesForAnyThreadCount) {
  const fs::path dir = testing::TestTempDir();
  std::ostringstream log;
  RunMainJob(SmallRun(dir / "a", 1), log);
  RunMainJob(SmallRun(dir / "b", 2), log);
  RunMainJob(SmallRun(dir / "c", 3), log);  // the shown frames of 3 datasets side by side
  // (pred/meta.json records the data folder, which differs between the runs here.)
  for (const char* f : {"run.json", "pred/predictions.jsonl", "report/report.md", "report/report.json",
                        "report/report.csv", "report/records.jsonl", "report/index.html"}) {
    EXPECT_EQ(ReadFileBytes(dir / "a" / f), ReadFileBytes(dir / "b" / f)) << f;
    EXPECT_EQ(ReadFileBytes(dir / "a" / f), ReadFileBytes(dir / "c" / f)) << f;
  }
  // The datasets, with the images of the frames the report shows, file by file.
  const std::vector<std::string> files = FilesUnder(dir / "a" / "data");
  EXPECT_EQ(files, FilesUnder(dir / "b" / "data"));
  EXPECT_EQ(files, FilesUnder(dir / "c" / "data"));
  int pngs = 0;
  for (const std::string& f : files) {
    pngs += f.size() > 4 && f.substr(f.size() - 4) == ".png";
    EXPECT_EQ(ReadFileBytes(dir / "a" / "data" / f), ReadFileBytes(dir / "b" / "data" / f)) << f;
    EXPECT_EQ(ReadFileBytes(dir / "a" / "data" / f), ReadFileBytes(dir / "c" / "data" / f)) << f;
  }
  // Best and worst frame of each of the 3 categories (one frame may be both).
  EXPECT_GE(pngs, 3);
  EXPECT_LE(pngs, 6);
  // Those images are the bytes of a run that renders every image.
  RunOptions all = SmallRun(dir / "d", 2);
  all.all_images = true;
  RunMainJob(all, log);
  for (const std::string& f : files) {
    if (f.find("/frames/") == std::string::npos || f.substr(f.size() - 5) == ".json") continue;
    EXPECT_EQ(ReadFileBytes(dir / "a" / "data" / f), ReadFileBytes(dir / "d" / "data" / f)) << f;
  }
  EXPECT_EQ(ReadFileBytes(dir / "a" / "report/report.json"), ReadFileBytes(dir / "d" / "report/report.json"));
}

}  // namespace
}  // namespace cpsim::cli
