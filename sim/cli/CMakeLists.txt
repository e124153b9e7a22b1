# sim/cli: the cpsim command. cpsim_app holds the orchestration of the stages
# (render, infer, eval, run, ...) and cpsim_cli the command-line layer (CLI11),
# so that tests can call and inspect both; the executable is main.cc.
cpsim_add_library(cpsim_app
  SOURCES
    ablate_job.cc
    infer_job.cc
    report_html.cc
    run_job.cc
    viz.cc
  PUBLIC_DEPS
    cpsim_dataset
    cpsim_decode
    cpsim_eval
    cpsim_heads
    cpsim_infer
    cpsim_pose
    cpsim_core
    opencv_core
  PRIVATE_DEPS
    opencv_imgcodecs
    opencv_imgproc
)

cpsim_add_library(cpsim_cli
  SOURCES
    cli.cc
    cmd_ablate.cc
    cmd_calibrate.cc
    cmd_infer.cc
    cmd_render.cc
    cmd_run.cc
    cmd_show.cc
    shard_option.cc
  PUBLIC_DEPS
    cpsim_app
    CLI11::CLI11
  PRIVATE_DEPS
    cpsim_calibrate
    opencv_imgcodecs
)

add_executable(cpsim main.cc)
target_link_libraries(cpsim PRIVATE cpsim_cli cpsim_warnings cpsim_opt)
