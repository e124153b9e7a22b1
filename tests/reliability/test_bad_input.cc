// Bad input through the real `cpsim` binary (docs/reliability.md, item 1):
// every malformed scene file, annotation, manifest, prediction file, .npy head,
// ONNX model and command-line argument must give
//   - exit code 2,
//   - exactly one line on stderr, "cpsim <command>: error: ...", naming the file
//     (or option) and the location (line, key, element) of the problem,
//   - nothing on stdout, no "internal error" / uncaught-exception text,
//   - no output folder afterwards (or, for an existing folder, unchanged bytes).
// Each case copies the fixture (fixture.h) into its own folder, corrupts one
// thing and runs one command there (relative paths, as a user would type them).
#include <limits>

#include "tests/reliability/bad_case.h"

namespace cpsim::reliability {
namespace {

TEST(BadInput, SceneFiles) {
  const std::vector<BadCase> cases = {
      {"truncated", Scene("version: 1\ncategory: mug\nimage: {width: 64\n"), RenderScene(), {"s.yaml:", "valid YAML"}},
      {"empty_file", Scene(""), RenderScene(), {"s.yaml:1:1", "empty"}},
      {"binary_garbage", Scene(std::string("\x00\x01\xff\xfe version", 12)), RenderScene(), {"s.yaml:"}},
      {"lone_comma", Scene(","), RenderScene(), {"s.yaml:"}},  // hung yaml-cpp's LoadAll (fuzz_scene)
      {"two_documents", Scene("version: 1\ncategory: mug\n---\nversion: 1\n"), RenderScene(), {"s.yaml:3:", "one YAML document"}},
      {"unknown_key", Scene("version: 1\ncategory: mug\ncamera: {elevation_degrees: 30}\n"), RenderScene(),
       {"s.yaml:3:", "camera.elevation_degrees"}},
      {"wrong_type", Scene("version: 1\ncategory: mug\nimage: {width: abc}\n"), RenderScene(), {"s.yaml:3:", "image.width"}},
      {"nan", Scene("version: 1\ncategory: mug\ncamera: {elevation_deg: .nan}\n"), RenderScene(),
       {"s.yaml:3:", "camera.elevation_deg"}},
      {"infinite", Scene("version: 1\ncategory: mug\nlights: {irradiance: [1, .inf]}\n"), RenderScene(),
       {"s.yaml:3:", "lights.irradiance"}},
      {"negative_size", Scene("version: 1\ncategory: mug\nimage: {width: -64}\n"), RenderScene(), {"s.yaml:3:", "image.width"}},
      {"zero_focal_length", Scene("version: 1\ncategory: mug\nimage: {fx: 0}\n"), RenderScene(), {"s.yaml:3:", "image.fx"}},
      {"unknown_category", Scene("version: 1\ncategory: spaceship\n"), RenderScene(), {"s.yaml:2:", "category"}},
      {"unknown_distractor_category", Scene("version: 1\ncategory: mug\ndistractors: {categories: [spaceship]}\n"),
       RenderScene(), {"s.yaml:3:", "distractors.categories"}},
      {"missing_version", Scene("category: mug\n"), RenderScene(), {"s.yaml:1:", "version"}},
      {"wrong_version", Scene("version: 2\ncategory: mug\n"), RenderScene(), {"s.yaml:1:", "version"}},
      {"reversed_range", Scene("version: 1\ncategory: mug\ncamera: {elevation_deg: [70, 10]}\n"), RenderScene(),
       {"s.yaml:3:", "camera.elevation_deg"}},
      {"empty_list", Scene("version: 1\ncategory: mug\ndistractors: {primitives: []}\n"), RenderScene(),
       {"s.yaml:3:", "distractors.primitives"}},
      {"missing_asset", Scene("version: 1\ncategory: mug\nmaterials: {images: [no_such_texture.png]}\n"), RenderScene(),
       {"s.yaml:3:", "materials.images"}},
      {"missing_file", NoOp, {"render", "--scene", "nope.yaml", "--frames", "1", "--out", "out"}, {"nope.yaml"}},
  };
  RunCases(cases, "scene");
}

TEST(BadInput, Annotations) {
  const std::vector<BadCase> cases = {
      {"truncated", Truncate(kFrame, 0.5), InferOracle(), {kFrame, "valid JSON"}},
      {"empty_file", Truncate(kFrame, 0.0), InferOracle(), {kFrame, "empty"}},
      {"wrong_type", EditFrame([](OJson& j) { j["frame_index"] = "1"; }), InferOracle(), {kFrame, "'frame_index'"}},
      {"number_overflow", Replace(kFrame, "\"visible_fraction\": ", "\"visible_fraction\": 1e999, \"x\": "),
       InferOracle(), {kFrame, "number overflow"}},
      {"negative_dims", EditFrame([](OJson& j) { j["objects"][0]["dims"][1] = -0.1; }), InferOracle(),
       {kFrame, "objects[0].dims"}},
      {"absurd_dims", EditFrame([](OJson& j) { j["objects"][0]["dims"] = {1e300, 1e300, 1e300}; }), InferOracle(),
       {kFrame, "objects[0].dims"}},
      {"eight_keypoints", EditFrame([](OJson& j) { j["objects"][0]["keypoints_2d"].erase(8); }), InferOracle(),
       {kFrame, "objects[0].keypoints_2d"}},
      {"keypoints_in_dope_order", EditFrame([](OJson& j) { PermuteToDope(j["objects"][0]["keypoints_3d"]); }),
       InferOracle(), {kFrame, "objects[0].keypoints_3d[1]"}},
      {"keypoints_2d_inconsistent", EditFrame([](OJson& j) { j["objects"][0]["keypoints_2d"][3][0] = 1.0; }),
       InferOracle(), {kFrame, "objects[0].keypoints_2d[3]"}},
      {"relative_dims_inconsistent", EditFrame([](OJson& j) { j["objects"][0]["relative_dims"][0] = 3.0; }),
       InferOracle(), {kFrame, "objects[0].relative_dims"}},
      {"zero_focal_length", EditFrame([](OJson& j) { j["intrinsics"]["fx"] = 0.0; }), InferOracle(),
       {kFrame, "intrinsics.fx"}},
      {"zero_width", EditFrame([](OJson& j) { j["image"]["width"] = 0; }), InferOracle(), {kFrame, "image.width"}},
      {"huge_image", EditFrame([](OJson& j) { j["image"]["width"] = 100000; }), InferOracle(), {kFrame, "image.width"}},
      {"non_unit_quaternion", EditFrame([](OJson& j) { j["objects"][0]["cam_from_object"]["quaternion_xyzw"] = {0, 0, 0, 0}; }),
       InferOracle(), {kFrame, "objects[0].cam_from_object.quaternion_xyzw"}},
      {"fraction_out_of_range", EditFrame([](OJson& j) { j["objects"][0]["visible_fraction"] = 1.5; }), InferOracle(),
       {kFrame, "objects[0].visible_fraction"}},
      {"empty_objects_list_type", EditFrame([](OJson& j) { j["objects"] = OJson::object(); }), InferOracle(),
       {kFrame, "'objects'"}},
      {"unknown_key", EditFrame([](OJson& j) { j["objects"][0]["colour"] = "red"; }), InferOracle(),
       {kFrame, "objects[0].colour"}},
      {"frame_index_of_another_file", EditFrame([](OJson& j) { j["frame_index"] = 2; }), InferOracle(),
       {kFrame, "'frame_index'"}},
      {"deep_nesting", EditFrame([](OJson& j) {
         OJson deep = OJson::array();
         for (int i = 0; i < 200; ++i) deep = OJson::array({deep});
         j["objects"][0]["attributes"]["deep"] = deep;
       }),
       InferOracle(), {kFrame, "nested at most"}},
      {"truncated_png", Truncate("ds/frames/000001.png", 0.5), InferOnnx(BadModel("../../data/onnx/letterbox_probe.onnx")),
       {"ds/frames/000001.png", "PNG"}},
      {"missing_png", [](const fs::path& d) { fs::remove(d / "ds/frames/000002.png"); },
       InferOnnx(BadModel("../../data/onnx/letterbox_probe.onnx")), {"ds/frames/000002.png"}},
      {"manifest_wrong_type", [](const fs::path& d) { EditJson(d / "ds/manifest.json", [](OJson& j) { j["frame_count"] = "3"; }); },
       InferOracle(), {"ds/manifest.json", "'frame_count'"}},
      {"manifest_missing_frame", [](const fs::path& d) { EditJson(d / "ds/manifest.json", [](OJson& j) { j["frame_count"] = 4; }); },
       InferOracle(), {"ds/frames/000003.json", "frame 3 is missing"}},
      {"manifest_wrong_format", [](const fs::path& d) { EditJson(d / "ds/manifest.json", [](OJson& j) { j["format"] = "dope"; }); },
       InferOracle(), {"ds/manifest.json", "'format'"}},
      {"suite_escapes_folder",
       [](const fs::path& d) {
         WriteText(d / "suite/suite.json", "{\"format\": \"cpsim-suite\", \"version\": 1, \"datasets\": [\"../ds\"]}");
       },
       {"infer", "--data", "suite", "--heads", "oracle", "--out", "out"}, {"suite/suite.json", "datasets[0]"}},
      {"not_a_dataset", NoOp, {"infer", "--data", "heads", "--heads", "oracle", "--out", "out"}, {"heads"}},
  };
  RunCases(cases, "annotation");
}

TEST(BadInput, Predictions) {
  const std::vector<BadCase> cases = {
      {"truncated_line", Truncate("pred/predictions.jsonl", 0.8), Eval(), {"pred/predictions.jsonl:3"}},
      {"score_out_of_range", EditPrediction(0, [](OJson& j) { j["objects"][0]["score"] = 1.5; }), Eval(),
       {"pred/predictions.jsonl:1", "objects[0].score"}},
      {"nan_literal", Replace("pred/predictions.jsonl", "\"score\":1.0", "\"score\":NaN"), Eval(),
       {"pred/predictions.jsonl:1", "valid JSON"}},
      {"seven_keypoints", EditPrediction(1, [](OJson& j) { j["objects"][0]["kps_displacement_mean"].erase(0); }), Eval(),
       {"pred/predictions.jsonl:2", "objects[0].kps_displacement_mean"}},
      {"empty_keypoint_list", EditPrediction(0, [](OJson& j) { j["objects"][0]["kps_pnp"] = OJson::array(); }), Eval(),
       {"pred/predictions.jsonl:1", "objects[0].kps_pnp"}},
      {"unknown_status", EditPrediction(0, [](OJson& j) { j["objects"][0]["pose_status"] = "great"; }), Eval(),
       {"pred/predictions.jsonl:1", "objects[0].pose_status"}},
      {"absurd_box", EditPrediction(0, [](OJson& j) {
         for (auto& p : j["objects"][0]["kps_3d_cam"]) p = {1e300, 1e300, 1e300};
       }),
       Eval(), {"pred/predictions.jsonl:1", "objects[0].kps_3d_cam[0]"}},
      {"negative_scale_factor", EditPrediction(0, [](OJson& j) { j["objects"][0]["scale_factor"] = -2.0; }), Eval(),
       {"pred/predictions.jsonl:1", "objects[0].scale_factor"}},
      {"behind_camera_but_ok", EditPrediction(0, [](OJson& j) {
         for (auto& p : j["objects"][0]["kps_3d_cam"]) p[2] = -p[2].get<double>();
       }),
       Eval(), {"pred/predictions.jsonl:1", "objects[0].kps_3d_cam"}},
      {"frame_not_in_dataset", EditPrediction(2, [](OJson& j) { j["frame_index"] = 7; }), Eval(),
       {"pred/predictions.jsonl", "frame 7"}},
      {"unknown_dataset", EditPrediction(0, [](OJson& j) { j["dataset"] = "other"; }), Eval(),
       {"pred/predictions.jsonl", "'other'"}},
      {"duplicate_frame", EditPrediction(1, [](OJson& j) { j["frame_index"] = 0; }), Eval(),
       {"pred/predictions.jsonl", "frame 0", "given before"}},
      {"missing_frames", Truncate("pred/predictions.jsonl", 0.0), Eval(), {"pred/predictions.jsonl", "3 missing"}},
      {"meta_wrong_format", [](const fs::path& d) { EditJson(d / "pred/meta.json", [](OJson& j) { j["format"] = "x"; }); },
       Eval(), {"pred/meta.json", "'format'"}},
      {"meta_wrong_version", [](const fs::path& d) { EditJson(d / "pred/meta.json", [](OJson& j) { j["version"] = 2; }); },
       Eval(), {"pred/meta.json", "'version'"}},
      {"meta_missing", [](const fs::path& d) { fs::remove(d / "pred/meta.json"); }, Eval(), {"pred", "meta.json"}},
      {"show_bad_prediction", Truncate("pred/predictions.jsonl", 0.8),
       {"show", kFrame, "--pred", "pred", "--out", "out"}, {"pred/predictions.jsonl:3"}},
  };
  RunCases(cases, "prediction");
}

TEST(BadInput, NpyHeadsAndOnnxModels) {
  const std::vector<BadCase> cases = {
      {"npy_truncated", Truncate(kHm, 0.9), InferNpy(), {kHm, "truncated"}},
      {"npy_not_npy", [](const fs::path& d) { WriteText(d / kHm, "hello"); }, InferNpy(), {kHm, "NUMPY"}},
      {"npy_float64", [](const fs::path& d) {
         WriteText(d / kHm, Npy("{'descr': '<f8', 'fortran_order': False, 'shape': (1, 2, 2), }", std::string(32, '\0')));
       },
       InferNpy(), {kHm, "<f4"}},
      {"npy_fortran_order", [](const fs::path& d) {
         WriteText(d / kHm, Npy("{'descr': '<f4', 'fortran_order': True, 'shape': (1, 2, 2), }", std::string(16, '\0')));
       },
       InferNpy(), {kHm, "Fortran"}},
      {"npy_nan", NpyOfShape("hm", 1, 128, 128, std::numeric_limits<float>::quiet_NaN()), InferNpy(), {kHm, "element (0, 0, 0)"}},
      {"npy_heatmap_above_one", NpyOfShape("hm", 1, 128, 128, 2.0f), InferNpy(), {kHm, "[0, 1]"}},
      {"npy_grid_mismatch", NpyOfShape("wh", 2, 64, 64, 1.0f), InferNpy(), {"heads/tiny/000000"}},
      {"npy_wrong_channel_count", NpyOfShape("hps", 15, 128, 128, 0.0f), InferNpy(), {"heads/tiny/000000/hps.npy", "16"}},
      {"npy_huge_shape", [](const fs::path& d) {
         WriteText(d / kHm, Npy("{'descr': '<f4', 'fortran_order': False, 'shape': (100000, 100000, 100000), }", ""));
       },
       InferNpy(), {kHm, "shape"}},
      {"npy_rank_two", [](const fs::path& d) {
         WriteText(d / kHm, Npy("{'descr': '<f4', 'fortran_order': False, 'shape': (128, 128), }", std::string(65536, '\0')));
       },
       InferNpy(), {kHm, "3-D"}},
      {"npy_transform_truncated", Truncate("heads/tiny/000000/transform.json", 0.3), InferNpy(),
       {"heads/tiny/000000/transform.json:"}},
      {"npy_missing_frame", [](const fs::path& d) { fs::remove_all(d / "heads/tiny/000002"); }, InferNpy(),
       {"heads", "000002"}},
      {"onnx_garbage", [](const fs::path& d) { WriteText(d / "m.onnx", std::string(300, 'x')); }, InferOnnx("m.onnx"),
       {"m.onnx", "ONNX"}},
      {"onnx_empty", [](const fs::path& d) { WriteText(d / "m.onnx", ""); }, InferOnnx("m.onnx"), {"m.onnx"}},
      {"onnx_truncated", [](const fs::path& d) {
         WriteText(d / "m.onnx", ReadText(std::string(CPSIM_SOURCE_DIR) + "/tests/data/onnx/letterbox_probe.onnx").substr(0, 400));
       },
       InferOnnx("m.onnx"), {"m.onnx"}},
      {"onnx_missing_heads", NoOp, InferOnnx(BadModel("three_outputs.onnx")), {"three_outputs.onnx", "outputs"}},
      {"onnx_wrong_channels", NoOp, InferOnnx(BadModel("hps_15.onnx")), {"hps_15.onnx", "hps", "16"}},
      {"onnx_nan_heads", NoOp, InferOnnx(BadModel("nan_heads.onnx")), {"nan_heads.onnx", "nan"}},
      {"onnx_missing_file", NoOp, InferOnnx("nope.onnx"), {"nope.onnx"}},
      // The network input size against the model's declared input shape
      // (tests/data/onnx/make_input_size_models.py; the mug model is 1x3x256x192).
      {"onnx_input_size_conflict", NoOp, InferOnnx(std::string(CPSIM_SOURCE_DIR) + "/assets/models/mug.onnx"),
       {"--input-size", "mug.onnx", "declares, 192x256", "got 512x512"}},
      {"onnx_dynamic_without_input_size", NoOp,
       {"infer", "--data", "ds", "--heads", "onnx:" + Probe("dynamic_hw.onnx"), "--out", "out"},
       {"--input-size", "dynamic_hw.onnx", "dynamic"}},
      {"onnx_run_input_size_conflict", NoOp,
       {"run", "--categories", "mug", "--frames", "1", "--heads", "onnx:" + Probe("fixed_64x96.onnx"), "--input-size",
        "96x64", "--out", "out"},
       {"--input-size", "fixed_64x96.onnx", "declares, 64x96", "got 96x64"}},
      {"onnx_four_channels", NoOp, InferOnnx(Probe("input_4_channels.onnx")),
       {"input_4_channels.onnx:input 'input'", "3 colour channels"}},
      {"onnx_side_not_multiple_of_32", NoOp, InferOnnx(Probe("input_side_100.onnx")),
       {"input_side_100.onnx:input 'input'", "multiples of 32"}},
      {"onnx_mug_truncated", [](const fs::path& d) {
         WriteText(d / "m.onnx", ReadText(std::string(CPSIM_SOURCE_DIR) + "/assets/models/mug.onnx").substr(0, 100000));
       },
       {"infer", "--data", "ds", "--heads", "onnx:m.onnx", "--out", "out"}, {"m.onnx", "ONNX"}},
      // TAO's decoded layout (tests/data/onnx/make_tao_decoded_model.py): a missing or
      // misshapen output (the latter found while running: the output is removed
      // again), and what needs the dense heads.
      {"onnx_decoded_missing_output", NoOp, InferOnnx(Probe("tao_missing_output.onnx")),
       {"tao_missing_output.onnx:outputs", "missing kps_heatmap_mean"}},
      {"onnx_decoded_misshapen_output", NoOp, InferOnnx(Probe("tao_misshapen.onnx")),
       {"tao_misshapen.onnx:output 'obj_scale'", "[1, K, 3]", "1x100x2"}},
      {"onnx_decoded_sampling", NoOp,
       {"infer", "--data", "ds", "--heads", "onnx:" + Probe("tao_decoded.onnx"), "--strategy", "sampling", "--out", "out"},
       {"--strategy", "tao_decoded.onnx", "sampling"}},
      {"onnx_decoded_dump_heads", NoOp,
       {"infer", "--data", "ds", "--heads", "onnx:" + Probe("tao_decoded.onnx"), "--dump-heads", "h", "--out", "out"},
       {"--dump-heads", "tao_decoded.onnx"}},
      {"calibrate_decoded_layout", NoOp,
       {"calibrate", "--data", "ds", "--heads", "onnx:" + Probe("tao_decoded.onnx"), "--out", "out"},
       {"--heads", "tao_decoded.onnx", "decoded layout"}},
  };
  RunCases(cases, "heads");
}

TEST(BadInput, CommandLineArguments) {
  auto render = [](std::vector<std::string> extra) {
    std::vector<std::string> a = {"render", "--scene", "tiny.yaml", "--frames", "1", "--out", "out"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  auto infer = [](std::vector<std::string> extra) {
    std::vector<std::string> a = InferOracle();
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  const std::vector<BadCase> cases = {
      {"frames_zero", NoOp, {"render", "--scene", "tiny.yaml", "--frames", "0", "--out", "out"}, {"--frames"}},
      {"frames_1e12", NoOp, {"render", "--scene", "tiny.yaml", "--frames", "1000000000000", "--out", "out"}, {"--frames"}},
      {"frames_not_a_number", NoOp, {"render", "--scene", "tiny.yaml", "--frames", "abc", "--out", "out"}, {"--frames"}},
      {"frames_overflow", NoOp, {"render", "--scene", "tiny.yaml", "--frames", "99999999999999999999999", "--out", "out"},
       {"--frames"}},
      {"shard_out_of_range", NoOp, render({"--shard", "4/4"}), {"--shard"}},
      {"shard_malformed", NoOp, render({"--shard", "1of4"}), {"--shard"}},
      {"seed_negative", NoOp, render({"--seed", "-1"}), {"--seed"}},
      {"threads_negative", NoOp, render({"--threads", "-1"}), {"--threads"}},
      {"png_compression", NoOp, render({"--png-compression", "12"}), {"--png-compression"}},
      {"png_compression_word", NoOp, render({"--png-compression", "fastest"}), {"--png-compression"}},
      {"depth_compression", NoOp, render({"--depth-compression", "lz4"}), {"--depth-compression"}},
      {"resume_and_force", NoOp, render({"--resume", "--force"}), {"--resume"}},
      {"unknown_format", NoOp, render({"--format", "coco"}), {"--format"}},
      {"unknown_option", NoOp, render({"--bogus"}), {"--bogus"}},
      {"input_size_not_multiple", NoOp, infer({"--input-size", "500"}), {"input_width"}},
      {"input_size_huge", NoOp, infer({"--input-size", "100000"}), {"input_width"}},
      {"heads_unknown", NoOp, {"infer", "--data", "ds", "--heads", "bogus:x", "--out", "out"}, {"--heads"}},
      {"strategy_unknown", NoOp, infer({"--strategy", "nope"}), {"--strategy"}},
      {"synthetic_unknown_key", NoOp, {"infer", "--data", "ds", "--heads", "synthetic", "--synthetic", "foo=1", "--out", "out"},
       {"'foo'"}},
      {"height_missing", NoOp, infer({"--scale", "height"}), {"--height"}},
      {"keep_threshold_nan", NoOp, infer({"--keep-threshold", "nan"}), {"keep_threshold"}},
      {"vertex_threshold_negative", NoOp, infer({"--vertex-threshold", "-5"}), {"vertex_threshold"}},
      {"samples_per_vertex_zero", NoOp, infer({"--strategy", "sampling", "--samples-per-vertex", "0"}), {"samples_per_vertex"}},
      {"protocol_unknown", NoOp, {"eval", "--data", "ds", "--pred", "pred", "--out", "out", "--protocol", "x"}, {"--protocol"}},
      {"run_unknown_category", NoOp, {"run", "--out", "out", "--categories", "mug,spaceship", "--frames", "1"}, {"spaceship"}},
      {"run_frames_zero", NoOp, {"run", "--out", "out", "--frames", "0"}, {"--frames"}},
      {"run_frames_1e12", NoOp, {"run", "--out", "out", "--frames", "1000000000000"}, {"--frames"}},
      // Unsigned options: "-1" must not wrap around to 2^64 - 1 (it did for these three).
      {"run_data_seed_negative", NoOp, {"run", "--out", "out", "--frames", "1", "--data-seed", "-1"}, {"--data-seed"}},
      {"infer_seed_negative", NoOp, infer({"--seed", "-1"}), {"--seed", "non-negative"}},
      {"ablate_data_seed_negative", NoOp, {"ablate", "--out", "out", "--frames", "1", "--data-seed", "-3"}, {"--data-seed"}},
      // A list of nothing must not mean "the default list" (it ran all 10 categories).
      {"run_categories_empty", NoOp, {"run", "--out", "out", "--frames", "1", "--categories", ",,,"}, {"--categories"}},
      {"ablate_categories_empty", NoOp, {"ablate", "--out", "out", "--frames", "1", "--categories", ","}, {"--categories"}},
      {"ablate_grids_empty", NoOp, {"ablate", "--out", "out", "--frames", "1", "--grids", ","}, {"--grids"}},
      {"show_scale_out_of_range", NoOp, {"show", kFrame, "--scale", "100", "--out", "out"}, {"--scale"}},
      {"show_folder_without_sheet", NoOp, {"show", "ds", "--out", "out"}, {"ds"}},
      {"merge_not_a_dataset", NoOp, {"merge", "ds", "pred", "--out", "out"}, {"pred"}},
      {"scenes_unknown", NoOp, {"scenes", "--show", "spaceship"}, {"spaceship"}},
  };
  RunCases(cases, "args");
}

// Commands that must refuse to touch an existing folder (or a folder holding another dataset).
TEST(BadInput, ExistingOutputIsNeverOverwritten) {
  auto existing = [](const fs::path& d) { WriteText(d / "out/keep.txt", "precious\n"); };
  const std::vector<BadCase> cases = {
      {"render_existing", existing, {"render", "--scene", "tiny.yaml", "--frames", "1", "--out", "out"}, {"out", "--force"},
       OutRule::kUnchanged},
      {"render_resume_other_dataset", NoOp,
       {"render", "--scene", "tiny.yaml", "--frames", "3", "--seed", "4", "--out", "ds", "--resume"},
       {"ds/manifest.json", "different dataset"}, OutRule::kUnchanged, "ds"},
      {"render_resume_other_frame_count", NoOp,
       {"render", "--scene", "tiny.yaml", "--frames", "5", "--out", "ds", "--resume"}, {"ds/manifest.json"},
       OutRule::kUnchanged, "ds"},
      {"render_resume_not_a_dataset", existing,
       {"render", "--scene", "tiny.yaml", "--frames", "1", "--out", "out", "--resume"}, {"out"}, OutRule::kUnchanged},
      {"infer_existing", NoOp, {"infer", "--data", "ds", "--heads", "oracle", "--out", "pred"}, {"pred", "--force"},
       OutRule::kUnchanged, "pred"},
      {"eval_existing", existing, Eval(), {"out", "--force"}, OutRule::kUnchanged},
      {"merge_existing", existing, {"merge", "ds", "--out", "out"}, {"out", "--force"}, OutRule::kUnchanged},
      {"run_existing_not_a_run", existing, {"run", "--out", "out", "--categories", "mug", "--frames", "1"}, {"out", "--force"},
       OutRule::kUnchanged},
      {"render_into_a_file", [](const fs::path& d) { WriteText(d / "out", "a file\n"); },
       {"render", "--scene", "tiny.yaml", "--frames", "1", "--out", "out"}, {"out"}, OutRule::kUnchanged},
  };
  RunCases(cases, "existing");
}

}  // namespace
}  // namespace cpsim::reliability
