// "Never destroy what the user had" (docs/reliability.md): hostile command lines
// and inputs that must each be refused with one line and exit 2 while the case
// folder, every input in it and any existing output, keeps its bytes
// (bad_case.h checks all of this for every case).
//
// The classes, most serious first: an output that is, contains or lies inside
// an input (whatever --force says); --force on a folder cpsim did not write;
// paths from data that escape their folder; unbounded reads (devices, FIFOs,
// huge files, symbolic-link loops, huge names); inputs inside the documented
// ranges that used to abort; --resume and merge keeping frames they did not
// verify; values that pass in but cannot come out; images that are not what
// the annotation says.
#include <sys/stat.h>

#include <limits>
#include <tuple>

#include <opencv2/imgcodecs.hpp>

#include "tests/reliability/bad_case.h"

namespace cpsim::reliability {
namespace {

using Prepare = std::function<void(const fs::path&)>;

// Runs every preparation in order.
Prepare All(std::vector<Prepare> steps) {
  return [steps](const fs::path& d) {
    for (const auto& s : steps) s(d);
  };
}

Prepare Symlink(const std::string& target, const std::string& link) {
  return [target, link](const fs::path& d) {
    fs::remove_all(d / link);
    fs::create_directories((d / link).parent_path());
    fs::create_symlink(target, d / link);
  };
}

Prepare Copy(const std::string& from, const std::string& to) {
  return [from, to](const fs::path& d) { CopyTree(d / from, d / to); };
}

// Puts a copy of one file in place of another (another frame's image of the same size).
Prepare CopyFile(const std::string& from, const std::string& to) {
  return [from, to](const fs::path& d) { WriteText(d / to, ReadText(d / from)); };
}

Prepare Remove(const std::string& what) {
  return [what](const fs::path& d) { fs::remove_all(d / what); };
}

Prepare Fifo(const std::string& name) {
  return [name](const fs::path& d) {
    fs::remove_all(d / name);
    ASSERT_EQ(::mkfifo((d / name).c_str(), 0644), 0);
  };
}

// A folder cpsim did not write (no marker) holding a user's file.
Prepare Foreign(const std::string& dir) {
  return [dir](const fs::path& d) { WriteText(d / dir / "thesis.tex", "precious\n"); };
}

// A folder marked as a cpsim output of `kind`.
Prepare Marked(const std::string& dir, const std::string& kind) {
  return [dir, kind](const fs::path& d) {
    WriteText(d / dir / ".cpsim-output.json",
              "{\n  \"format\": \"cpsim-output\",\n  \"version\": 1,\n  \"kind\": \"" + kind + "\"\n}\n");
    WriteText(d / dir / "report.md", "an earlier report\n");
  };
}

// Replaces a frame PNG by an image of another size / format, or by another frame's PNG.
Prepare ImageOfSize(const std::string& file, int w, int h, const std::string& ext = ".png") {
  return [file, w, h, ext](const fs::path& d) {
    std::vector<unsigned char> bytes;
    cv::imencode(ext, cv::Mat(h, w, CV_8UC3, cv::Scalar(40, 80, 120)), bytes);
    WriteText(d / file, std::string(bytes.begin(), bytes.end()));
  };
}

// Flips one byte inside the PNG's first IDAT chunk (its CRC no longer matches).
Prepare CorruptPng(const std::string& file) {
  return [file](const fs::path& d) {
    std::string bytes = ReadText(d / file);
    const auto at = bytes.find("IDAT");
    ASSERT_NE(at, std::string::npos);
    bytes[at + 10] = static_cast<char>(bytes[at + 10] ^ 0x5a);
    WriteText(d / file, bytes);
  };
}

// What a frame rendered without images names: no image file at all.
void NoImages(OJson& j) {
  for (const char* key : {"rgb", "depth", "instance", "normals"}) j["image"][key] = "";
  j["image"].erase("crc32");  // no file, no CRC-32
}

const std::string kProbe = "../../data/onnx/letterbox_probe.onnx";  // relative to tests/reliability/data
const char kPng[] = "ds/frames/000001.png";
const char kDepth[] = "ds/frames/000001.depth.exr";
const std::string kLongName(100000, 'n');

std::vector<std::string> With(std::vector<std::string> a, const std::vector<std::string>& extra) {
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

std::vector<std::string> InferArgs(const std::string& data, const std::string& heads,
                                   const std::string& out) {
  return {"infer", "--data", data, "--heads", heads, "--out", out};
}

// `cpsim render` of the fixture's own scene into ds: the same dataset, so --resume is allowed to start.
std::vector<std::string> Resume(std::vector<std::string> extra = {}) {
  return With({"render", "--scene", "tiny.yaml", "--frames", "3", "--seed", "3", "--out", "ds", "--resume"},
              extra);
}

// 1. Commands never delete or overwrite what they read, with or without --force.
TEST(DataSafety, OutputOverlappingAnInputIsRefused) {
  const std::vector<BadCase> cases = {
      {"infer_out_is_data",
       NoOp,
       With(InferArgs("ds", "oracle", "ds"), {"--force"}),
       {"--out 'ds'", "it is --data"},
       OutRule::kUnchanged,
       "ds"},
      {"infer_out_inside_data",
       NoOp,
       With(InferArgs("ds", "oracle", "ds/pred"), {"--force"}),
       {"--out 'ds/pred'", "lies inside --data"}},
      {"infer_out_contains_data",
       NoOp,
       With(InferArgs("ds", "oracle", "."), {"--force"}),
       {"contains --data"},
       OutRule::kUnchanged,
       "ds"},
      {"infer_out_through_symlink",
       Symlink("ds", "link"),
       With(InferArgs("ds", "oracle", "link"), {"--force"}),
       {"--out 'link'", "--data"},
       OutRule::kUnchanged,
       "ds"},
      {"infer_out_through_dotdot",
       NoOp,
       With(InferArgs("ds", "oracle", "pred/../ds"), {"--force"}),
       {"--data"},
       OutRule::kUnchanged,
       "ds"},
      {"infer_out_is_npy_heads",
       NoOp,
       With(InferArgs("ds", "npy:heads", "heads"), {"--force"}),
       {"--heads"},
       OutRule::kUnchanged,
       "heads"},
      {"infer_out_inside_npy_heads",
       NoOp,
       InferArgs("ds", "npy:heads", "heads/p"),
       {"--heads"},
       OutRule::kMustNotExist,
       "heads/p"},
      {"infer_dump_onto_npy_heads",
       NoOp,
       With(InferArgs("ds", "npy:heads", "out"), {"--dump-heads", "heads", "--force"}),
       {"--dump-heads 'heads'", "--heads"}},
      {"infer_dump_inside_data",
       NoOp,
       With(InferArgs("ds", "oracle", "out"), {"--dump-heads", "ds/h"}),
       {"--dump-heads", "--data"}},
      {"infer_out_holds_model",
       [](const fs::path& d) { WriteText(d / "models/m.onnx", ReadText(BadModel(kProbe))); },
       With(InferArgs("ds", "onnx:models/m.onnx", "models"), {"--force", "--input-size", "512"}),
       {"--out 'models'", "--heads"},
       OutRule::kUnchanged,
       "models"},
      {"eval_out_is_pred_force",
       NoOp,
       {"eval", "--data", "ds", "--pred", "pred", "--out", "pred", "--force"},
       {"--out 'pred'", "it is --pred"},
       OutRule::kUnchanged,
       "pred"},
      {"eval_out_is_data",
       NoOp,
       {"eval", "--data", "ds", "--pred", "pred", "--out", "ds", "--force"},
       {"--data"},
       OutRule::kUnchanged,
       "ds"},
      {"eval_out_inside_pred",
       NoOp,
       {"eval", "--data", "ds", "--pred", "pred", "--out", "pred/report"},
       {"lies inside --pred"}},
      {"merge_out_is_shard",
       Copy("ds", "ds2"),
       {"merge", "ds", "ds2", "--out", "ds2", "--force"},
       {"--out 'ds2'", "shard 2"},
       OutRule::kUnchanged,
       "ds2"},
      {"merge_out_is_first_shard",
       NoOp,
       {"merge", "ds", "--out", "ds", "--force"},
       {"shard 1"},
       OutRule::kUnchanged,
       "ds"},
      {"merge_out_inside_shard",
       NoOp,
       {"merge", "ds", "--out", "ds/merged"},
       {"lies inside shard 1"},
       OutRule::kMustNotExist,
       "ds/merged"},
      {"show_out_onto_annotation",
       NoOp,
       {"show", kFrame, "--out", kFrame},
       {"--out"},
       OutRule::kUnchanged,
       kFrame},
      {"show_out_onto_image", NoOp, {"show", kFrame, "--out", kPng}, {"--out"}, OutRule::kUnchanged, kPng},
      {"show_out_inside_dataset",
       NoOp,
       {"show", kFrame, "--out", "ds/overlay.png"},
       {"the dataset of FRAME"},
       OutRule::kMustNotExist,
       "ds/overlay.png"},
      {"show_out_onto_predictions",
       NoOp,
       {"show", kFrame, "--pred", "pred", "--out", "pred/predictions.jsonl"},
       {"--pred"},
       OutRule::kUnchanged,
       "pred"},
      {"show_sheet_inside_dataset",
       NoOp,
       {"show", "ds", "--sheet", "--out", "ds/sheet.png"},
       {"FRAME"},
       OutRule::kMustNotExist,
       "ds/sheet.png"},
      {"ablate_out_contains_data",
       Copy("ds", "r/data"),
       {"ablate", "--data", "r/data", "--out", "r", "--frames", "1"},
       {"--out 'r'", "contains --data"},
       OutRule::kUnchanged,
       "r"},
      {"ablate_out_is_data_force",
       NoOp,
       {"ablate", "--data", "ds", "--out", "ds", "--force"},
       {"--data"},
       OutRule::kUnchanged,
       "ds"},
      {"render_force_onto_scene_folder",
       Copy("tiny.yaml", "sc/s.yaml"),
       {"render", "--scene", "sc/s.yaml", "--frames", "1", "--out", "sc", "--force"},
       {"--out 'sc'", "--scene"},
       OutRule::kUnchanged,
       "sc"},
  };
  RunCases(cases, "overlap");
}

// 1. --force removes only a previous cpsim output of the same kind (its marker).
TEST(DataSafety, ForceNeverClearsAFolderCpsimDidNotWrite) {
  const std::vector<BadCase> cases = {
      {"infer_force_foreign",
       Foreign("out"),
       With(InferOracle(), {"--force"}),
       {"out", ".cpsim-output.json"},
       OutRule::kUnchanged},
      {"eval_force_foreign",
       Foreign("out"),
       With(Eval(), {"--force"}),
       {"out", ".cpsim-output.json"},
       OutRule::kUnchanged},
      {"merge_force_foreign",
       Foreign("out"),
       {"merge", "ds", "--out", "out", "--force"},
       {".cpsim-output.json"},
       OutRule::kUnchanged},
      {"render_force_foreign",
       Foreign("out"),
       {"render", "--scene", "tiny.yaml", "--frames", "1", "--out", "out", "--force"},
       {".cpsim-output.json"},
       OutRule::kUnchanged},
      {"run_force_foreign",
       Foreign("out"),
       {"run", "--out", "out", "--categories", "mug", "--frames", "1", "--force"},
       {".cpsim-output.json"},
       OutRule::kUnchanged},
      {"ablate_foreign",
       Foreign("out"),
       {"ablate", "--data", "ds", "--out", "out"},
       {"out"},
       OutRule::kUnchanged},
      {"ablate_force_foreign",
       Foreign("out"),
       {"ablate", "--data", "ds", "--out", "out", "--force"},
       {".cpsim-output.json"},
       OutRule::kUnchanged},
      {"infer_dump_force_foreign",
       Foreign("dump"),
       With(InferOracle(), {"--dump-heads", "dump", "--force"}),
       {"dump", ".cpsim-output.json"},
       OutRule::kUnchanged,
       "dump"},
      {"infer_force_onto_a_report",
       Marked("out", "report"),
       With(InferOracle(), {"--force"}),
       {"cpsim report", "choose another folder"},
       OutRule::kUnchanged},
      {"eval_force_onto_a_dataset",
       Copy("ds", "ds2"),
       {"eval", "--data", "ds", "--pred", "pred", "--out", "ds2", "--force"},
       {"ds2", "cpsim dataset"},
       OutRule::kUnchanged,
       "ds2"},
      {"render_force_onto_predictions",
       Copy("pred", "p2"),
       {"render", "--scene", "tiny.yaml", "--frames", "1", "--out", "p2", "--force"},
       {"cpsim predictions"},
       OutRule::kUnchanged,
       "p2"},
      {"run_onto_a_dataset",
       Copy("ds", "ds2"),
       {"run", "--out", "ds2", "--categories", "mug", "--frames", "1"},
       {"ds2"},
       OutRule::kUnchanged,
       "ds2"},
  };
  RunCases(cases, "force");
}

// 2. Paths built from data stay inside their folder; names are checked where read.
TEST(DataSafety, PathsFromDataStayInsideTheirFolder) {
  auto manifest = [](std::function<void(OJson&)> fn) {
    return [fn](const fs::path& d) { EditJson(d / "ds/manifest.json", fn); };
  };
  // The paths below are hostile inputs that cpsim must refuse; "path-check: allow"
  // tells SourceTree.NamesNoPathOutsideIt that they are not data the tests read.
  const std::vector<BadCase> cases = {
      {"scene_name_climbs",
       Scene("version: 1\nname: ../../x\ncategory: mug\n"),
       RenderScene(),
       {"s.yaml:2:", "'name'"}},
      {"scene_name_absolute",
       Scene("version: 1\nname: /tmp/x\ncategory: mug\n"),  // path-check: allow
       RenderScene(),
       {"s.yaml:2:", "'name'"}},
      {"scene_name_with_slash",
       Scene("version: 1\nname: a/b\ncategory: mug\n"),
       RenderScene(),
       {"s.yaml:2:", "'name'"}},
      {"scene_name_hidden",
       Scene("version: 1\nname: .cpsim\ncategory: mug\n"),
       RenderScene(),
       {"s.yaml:2:", "'name'"}},
      {"scene_name_too_long",
       Scene("version: 1\nname: " + std::string(200, 'a') + "\ncategory: mug\n"),
       RenderScene(),
       {"s.yaml:2:", "'name'"}},
      {"manifest_scene_climbs",
       manifest([](OJson& j) { j["scene"] = "../../x"; }),
       With(InferOracle(), {"--dump-heads", "dump"}),
       {"ds/manifest.json", "'scene'"}},
      {"manifest_scene_absolute",
       manifest([](OJson& j) { j["scene"] = "/tmp/x"; }),  // path-check: allow
       With(InferOracle(), {"--dump-heads", "dump"}),
       {"ds/manifest.json", "'scene'"}},
      {"manifest_category_climbs",
       manifest([](OJson& j) { j["category"] = "../x"; }),
       InferOracle(),
       {"ds/manifest.json", "'category'"}},
      {"annotation_rgb_climbs",
       EditFrame([](OJson& j) { j["image"]["rgb"] = "../../../../etc/passwd"; }),  // path-check: allow
       InferOnnx(BadModel(kProbe)),
       {kFrame, "image.rgb"}},
      {"annotation_rgb_absolute",
       EditFrame([](OJson& j) { j["image"]["rgb"] = "/dev/zero"; }),
       InferOnnx(BadModel(kProbe)),
       {kFrame, "image.rgb"}},
      {"annotation_depth_climbs",
       EditFrame([](OJson& j) { j["image"]["depth"] = "../manifest.json"; }),
       With(InferOracle(), {"--scale", "depth"}),
       {kFrame, "image.depth"}},
      {"asset_climbs",
       Scene("version: 1\ncategory: mug\n"
             "materials: {images: [../../../../etc/passwd]}\n"),  // path-check: allow
       RenderScene(),
       {"s.yaml:3:", "materials.images", "inside the scene's folder"}},
      {"asset_symlink_leads_out",
       All({Symlink("/etc/passwd", "tex.png"),
            Scene("version: 1\ncategory: mug\nmaterials: {images: [tex.png]}\n")}),
       RenderScene(),
       {"s.yaml:3:", "materials.images"}},
      {"prediction_dataset_climbs",
       EditPrediction(0, [](OJson& j) { j["dataset"] = "../../x"; }),
       Eval(),
       {"pred/predictions.jsonl:1", "dataset"}},
      {"suite_lists_a_dataset_twice",
       [](const fs::path& d) {
         CopyTree(d / "ds", d / "suite/tiny");
         WriteText(d / "suite/suite.json",
                   "{\"format\": \"cpsim-suite\", \"version\": 1, \"datasets\": [\"tiny\", \"tiny\"]}");
       },
       {"infer", "--data", "suite", "--heads", "oracle", "--out", "out"},
       {"suite/suite.json", "datasets[1]", "listed before"}},
      {"suite_entry_absolute",
       [](const fs::path& d) {
         WriteText(d / "suite/suite.json",
                   "{\"format\": \"cpsim-suite\", \"version\": 1, \"datasets\": [\"/tmp\"]}");
       },
       {"infer", "--data", "suite", "--heads", "oracle", "--out", "out"},
       {"suite/suite.json", "datasets[0]"}},
  };
  RunCases(cases, "paths");
}

// 3. Every read is bounded; no input in the documented ranges aborts.
TEST(DataSafety, ReadsAreBoundedAndNothingAborts) {
  const std::vector<BadCase> cases = {
      {"annotation_is_dev_zero", Symlink("/dev/zero", kFrame), InferOracle(), {kFrame, "not a regular file"}},
      {"manifest_is_dev_zero", Symlink("/dev/zero", "ds/manifest.json"), InferOracle(), {"ds/manifest.json"}},
      {"scene_is_dev_zero", Symlink("/dev/zero", "s.yaml"), RenderScene(), {"s.yaml", "not a regular file"}},
      {"scene_is_a_fifo", Fifo("s.yaml"), RenderScene(), {"s.yaml", "not a regular file"}},
      {"scene_is_a_folder",
       [](const fs::path& d) { fs::create_directories(d / "s.yaml"); },
       RenderScene(),
       {"s.yaml", "folder"}},
      {"scene_symlink_loop",
       Symlink("s.yaml", "s.yaml"),
       RenderScene(),
       {"s.yaml", "loop of symbolic links"}},
      {"scene_too_large",
       Scene("version: 1\ncategory: mug\n#" + std::string(17u << 20, 'x') + "\n"),
       RenderScene(),
       {"s.yaml", "at most 16 MiB"}},
      {"scene_name_100000_characters",
       NoOp,
       {"render", "--scene", kLongName, "--frames", "1", "--out", "out"},
       {"100000 characters"}},
      {"out_name_100000_characters",
       NoOp,
       {"render", "--scene", "tiny.yaml", "--frames", "1", "--out", kLongName},
       {"100000 characters"},
       OutRule::kMustNotExist,
       "out"},
      {"out_under_a_file",
       NoOp,
       {"render", "--scene", "tiny.yaml", "--frames", "1", "--out", "tiny.yaml/sub"},
       {"tiny.yaml/sub"},
       OutRule::kMustNotExist,
       "tiny.yaml/sub"},
      {"data_symlink_loop",
       Symlink("loop", "loop"),
       {"infer", "--data", "loop", "--heads", "oracle", "--out", "out"},
       {"loop"}},
      {"predictions_are_dev_zero",
       Symlink("/dev/zero", "pred/predictions.jsonl"),
       Eval(),
       {"pred/predictions.jsonl", "not a regular file"}},
      {"prediction_meta_is_dev_zero", Symlink("/dev/zero", "pred/meta.json"), Eval(), {"pred/meta.json"}},
      {"npy_is_dev_zero", Symlink("/dev/zero", kHm), InferNpy(), {kHm, "not a regular file"}},
      {"onnx_is_dev_zero",
       Symlink("/dev/zero", "m.onnx"),
       InferOnnx("m.onnx"),
       {"m.onnx", "not a regular file"}},
      {"onnx_is_a_folder",
       [](const fs::path& d) { fs::create_directories(d / "m.onnx"); },
       InferOnnx("m.onnx"),
       {"m.onnx", "folder"}},
      {"png_is_dev_zero",
       Symlink("/dev/zero", kPng),
       InferOnnx(BadModel(kProbe)),
       {kPng, "not a regular file"}},
      {"depth_is_dev_zero",
       Symlink("/dev/zero", kDepth),
       With(InferOracle(), {"--scale", "depth"}),
       {kDepth, "not a regular file"}},
      {"fx_tiny",
       Scene("version: 1\ncategory: mug\nimage: {width: 64, height: 64, fx: 1e-300}\n"),
       RenderScene(),
       {"s.yaml:3:", "image.fx"}},
      {"fx_huge",
       Scene("version: 1\ncategory: mug\nimage: {width: 64, height: 64, fx: 1e7}\n"),
       RenderScene(),
       {"s.yaml:3:", "image.fx"}},
      {"fy_huge",
       Scene("version: 1\ncategory: mug\nimage: {width: 64, height: 64, fy: 1e7}\n"),
       RenderScene(),
       {"s.yaml:3:", "image.fy"}},
      {"cx_huge",
       Scene("version: 1\ncategory: mug\nimage: {width: 64, height: 64, cx: 1e7}\n"),
       RenderScene(),
       {"s.yaml:3:", "image.cx"}},
      {"cy_negative_far",
       Scene("version: 1\ncategory: mug\nimage: {width: 64, height: 64, cy: -1e6}\n"),
       RenderScene(),
       {"s.yaml:3:", "image.cy"}},
  };
  RunCases(cases, "bounded");
}

// 4. --resume and merge verify what they keep.
TEST(DataSafety, ResumeAndMergeVerifyWhatTheyKeep) {
  const std::vector<BadCase> cases = {
      {"resume_after_the_scene_changed",
       All({Replace("tiny.yaml", "count: [0, 1]", "count: [1, 1]"), Remove("ds/frames/000002.json")}),
       Resume(),
       {"ds/scene.yaml", "scene file changed"},
       OutRule::kUnchanged,
       "ds"},
      {"resume_truncated_annotation", Truncate(kFrame, 0.5), Resume(), {kFrame}, OutRule::kUnchanged, "ds"},
      {"resume_truncated_png", Truncate(kPng, 0.5), Resume(), {kPng, "PNG"}, OutRule::kUnchanged, "ds"},
      {"resume_corrupt_png", CorruptPng(kPng), Resume(), {kPng, "CRC"}, OutRule::kUnchanged, "ds"},
      {"resume_png_of_another_size",
       ImageOfSize(kPng, 32, 32),
       Resume(),
       {kPng, "96x128", "32x32"},
       OutRule::kUnchanged,
       "ds"},
      {"resume_png_is_a_jpeg",
       ImageOfSize(kPng, 96, 128, ".jpg"),
       Resume(),
       {kPng, "JPEG"},
       OutRule::kUnchanged,
       "ds"},
      {"resume_missing_png", Remove(kPng), Resume(), {kPng, "no such file"}, OutRule::kUnchanged, "ds"},
      // Another frame's files, same size and format: only the CRC-32 the annotation records tells.
      {"resume_png_of_another_frame",
       CopyFile("ds/frames/000000.png", kPng),
       Resume(),
       {kPng, "image.crc32.rgb"},
       OutRule::kUnchanged,
       "ds"},
      {"resume_depth_of_another_frame",
       CopyFile("ds/frames/000000.depth.exr", kDepth),
       Resume(),
       {kDepth, "image.crc32.depth"},
       OutRule::kUnchanged,
       "ds"},
      {"resume_truncated_depth", Truncate(kDepth, 0.5), Resume(), {kDepth}, OutRule::kUnchanged, "ds"},
      {"resume_missing_depth", Remove(kDepth), Resume(), {kDepth}, OutRule::kUnchanged, "ds"},
      {"resume_other_png_compression",
       NoOp,
       Resume({"--png-compression", "6"}),
       {"ds/manifest.json", "encoder"},
       OutRule::kUnchanged,
       "ds"},
      {"resume_other_depth_compression",
       NoOp,
       Resume({"--depth-compression", "none"}),
       {"ds/manifest.json"},
       OutRule::kUnchanged,
       "ds"},
      {"shard_fill_other_png_compression",
       NoOp,
       {"render", "--scene", "tiny.yaml", "--frames", "3", "--seed", "3", "--out", "ds", "--shard", "1/3",
        "--png-compression", "9"},
       {"ds/manifest.json"},
       OutRule::kUnchanged,
       "ds"},
      {"merge_overlapping_shards_disagree",
       All({Copy("ds", "ds2"), ImageOfSize("ds2/frames/000001.png", 96, 128)}),
       {"merge", "ds", "ds2", "--out", "out"},
       {"ds2/frames/000001.png", "overlapping shards"}},
      {"merge_missing_png", Remove(kPng), {"merge", "ds", "--out", "out"}, {kPng}},
      {"merge_png_of_another_frame",
       CopyFile("ds/frames/000002.png", kPng),
       {"merge", "ds", "--out", "out"},
       {kPng, "image.crc32.rgb"}},
      {"merge_truncated_png", Truncate(kPng, 0.3), {"merge", "ds", "--out", "out"}, {kPng}},
      {"merge_png_of_another_size",
       ImageOfSize(kPng, 128, 96),
       {"merge", "ds", "--out", "out"},
       {kPng, "96x128"}},
      {"merge_scene_differs",
       All({Copy("ds", "ds2"),
            [](const fs::path& d) {
              WriteText(d / "ds2/scene.yaml", ReadText(d / "ds2/scene.yaml") + "#\n");
            }}),
       {"merge", "ds", "ds2", "--out", "out"},
       {"ds2/scene.yaml"}},
  };
  RunCases(cases, "resume");
}

// 5 and 6. Values that could not come out, and images that are not what the annotation says.
TEST(DataSafety, ValuesAndImagesAreWhatTheySay) {
  const std::vector<BadCase> cases = {
      {"heads_huge_finite",
       NpyOfShape("hps", 16, 128, 128, 3e38f),
       InferNpy(),
       {"heads/tiny/000000", "hps", "1e6"}},
      {"heads_just_beyond_bound",
       NpyOfShape("wh", 2, 128, 128, 1.5e6f),
       InferNpy(),
       {"heads/tiny/000000", "wh"}},
      {"height_huge", NoOp, With(InferOracle(), {"--scale", "height", "--height", "1e308"}), {"--height"}},
      {"height_zero", NoOp, With(InferOracle(), {"--scale", "height", "--height", "0"}), {"--height"}},
      {"infer_png_of_another_size",
       ImageOfSize(kPng, 48, 64),
       InferOnnx(BadModel(kProbe)),
       {kPng, "96x128", "48x64"}},
      {"infer_png_is_a_jpeg",
       ImageOfSize(kPng, 96, 128, ".jpg"),
       InferOnnx(BadModel(kProbe)),
       {kPng, "JPEG"}},
      {"infer_corrupt_png", CorruptPng(kPng), InferOnnx(BadModel(kProbe)), {kPng, "CRC"}},
      {"infer_png_of_another_frame",
       CopyFile("ds/frames/000000.png", kPng),
       InferOnnx(BadModel(kProbe)),
       {kPng, "image.crc32.rgb"}},
      {"infer_depth_of_another_frame",
       CopyFile("ds/frames/000002.depth.exr", kDepth),
       With(InferOracle(), {"--scale", "depth"}),
       {kDepth, "image.crc32.depth"},
       OutRule::kMustNotExist,
       "out"},
      {"show_png_of_another_frame",
       CopyFile("ds/frames/000000.png", kPng),
       {"show", kFrame, "--out", "o.png"},
       {kPng, "image.crc32.rgb"},
       OutRule::kMustNotExist,
       "o.png"},
      {"infer_png_not_an_image",
       [](const fs::path& d) { WriteText(d / kPng, std::string("\x01\x02garbage", 9)); },
       InferOnnx(BadModel(kProbe)),
       {kPng, "PNG"}},
      {"show_png_of_another_size",
       ImageOfSize(kPng, 48, 64),
       {"show", kFrame, "--out", "o.png"},
       {kPng, "96x128"},
       OutRule::kMustNotExist,
       "o.png"},
      {"show_corrupt_png",
       CorruptPng(kPng),
       {"show", kFrame, "--out", "o.png"},
       {kPng, "CRC"},
       OutRule::kMustNotExist,
       "o.png"},
      // A frame rendered without images (its annotation alone, docs/formats.md): every pixel reader refuses
      // it.
      {"infer_onnx_frame_without_images",
       EditFrame(NoImages),
       InferOnnx(BadModel(kProbe)),
       {kFrame, "image.rgb", "rendered without pixels"},
       OutRule::kMustNotExist,
       "out"},
      {"show_frame_without_images",
       EditFrame(NoImages),
       {"show", kFrame, "--out", "o.png"},
       {kFrame, "image.rgb", "rendered without pixels"},
       OutRule::kMustNotExist,
       "o.png"},
      {"infer_depth_scale_frame_without_images",
       EditFrame(NoImages),
       With(InferOracle(), {"--scale", "depth"}),
       {kFrame, "image.depth"},
       OutRule::kMustNotExist,
       "out"},
      {"ablate_onnx_truncated_png",
       Truncate(kPng, 0.5),
       {"ablate", "--data", "ds", "--heads", "onnx:" + BadModel(kProbe), "--input-size", "512", "--out",
        "out", "--grids", "table2", "--progress", "none"},
       {kPng}},
  };
  RunCases(cases, "values");
}

// 5. Every output is valid input to the next step: extreme but accepted inputs
// (the ends of the documented intrinsics ranges, regression heads at their
// +-1e6 bound, the extreme known heights) go through render -> infer -> eval,
// each step exiting 0 on the previous one's output.
TEST(DataSafety, OutputsOfExtremeAcceptedInputsAreValidInputsDownstream) {
  const Fixture& fx = GetFixture();
  const fs::path dir =
      fs::temp_directory_path() / "cpsim_tests" / ("reliability_extreme." + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::vector<std::string> intrinsics = {"fx: 3.2, fy: 3.2", "fx: 6400, fy: 6400", "cx: 0, cy: 0",
                                               "cx: 64, cy: 64", "fx: 6400, fy: 3.2, cx: 64, cy: 0"};
  for (size_t i = 0; i < intrinsics.size(); ++i) {
    SCOPED_TRACE(intrinsics[i]);
    const std::string n = std::to_string(i);
    WriteText(dir / ("s" + n + ".yaml"),
              "version: 1\ncategory: mug\nseed: 5\nimage: {width: 64, height: 64, " + intrinsics[i] +
                  "}\nrender: {samples_per_pixel: 1}\n");
    ASSERT_TRUE(RunOk(
        {"render", "--scene", "s" + n + ".yaml", "--frames", "2", "--out", "d" + n, "--progress", "none"},
        dir));
    for (const char* height : {"1e-4", "1e4"}) {
      const std::string p = "p" + n + "_" + height;
      ASSERT_TRUE(RunOk({"infer", "--data", "d" + n, "--heads", "synthetic:hard", "--scale", "height",
                         "--height", height, "--out", p},
                        dir));
      EXPECT_TRUE(RunOk({"eval", "--data", "d" + n, "--pred", p, "--out", "r" + p}, dir));
    }
  }
  // Heads at their bound: every regression value +-1e6 grid cells.
  CopyTree(fx.ds(), dir / "ds");
  CopyTree(fx.heads(), dir / "heads");
  for (const auto& [head, c, value] : std::vector<std::tuple<std::string, int, float>>{
           {"hps", 16, 1e6f}, {"wh", 2, 1e6f}, {"reg", 2, -1e6f}, {"scale", 3, 1e6f}}) {
    NpyOfShape(head, c, 128, 128, value)(dir);
  }
  ASSERT_TRUE(RunOk({"infer", "--data", "ds", "--heads", "npy:heads", "--out", "pbound"}, dir));
  EXPECT_TRUE(RunOk({"eval", "--data", "ds", "--pred", "pbound", "--out", "rbound"}, dir));
  std::error_code ec;
  if (!::testing::Test::HasFailure()) fs::remove_all(dir, ec);
}

}  // namespace
}  // namespace cpsim::reliability
