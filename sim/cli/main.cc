// cpsim: offline synthetic-validation simulator for CenterPose-style
// category-level 6-DoF pose estimation. `cpsim --help`; docs/cli.md.
#include "sim/cli/command.h"

int main(int argc, char** argv) { return cpsim::cli::RunCli(argc, argv); }
