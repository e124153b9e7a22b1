# sim/cli: the cpsim command: its subcommands and their options (CLI11) in
# cpsim_cli, so that tests can call the command layer; the jobs and stages
# they run are libraries (sim/jobs, pipeline/). The executable is main.cc.
cpsim_add_library(cpsim_cli
  SOURCES
    cli.cc
    cmd_ablate.cc
    cmd_regress.cc
    cmd_calibrate.cc
    cmd_infer.cc
    cmd_render.cc
    cmd_run.cc
    cmd_show.cc
    shard_option.cc
  PUBLIC_DEPS
    cpsim_jobs
    CLI11::CLI11
  PRIVATE_DEPS
    cpsim_calibrate
    opencv_imgcodecs
)

add_executable(cpsim main.cc)
target_link_libraries(cpsim PRIVATE cpsim_cli cpsim_warnings cpsim_opt)
