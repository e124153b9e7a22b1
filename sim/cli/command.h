// The cpsim command line (docs/cli.md). Each subcommand registers its options
// on the CLI11 app and an action run after parsing; main() maps errors to exit
// codes: 0 success, 2 bad input (one line on stderr: "cpsim <cmd>: error: ..."),
// 1 a check that failed (for example a regression outside tolerance).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace cpsim::cli {

struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};
using CommandList = std::vector<Command>;

void RegisterRun(CLI::App& root, CommandList& commands);
void RegisterRender(CLI::App& root, CommandList& commands);
void RegisterMerge(CLI::App& root, CommandList& commands);
void RegisterScenes(CLI::App& root, CommandList& commands);
void RegisterInfer(CLI::App& root, CommandList& commands);
void RegisterEval(CLI::App& root, CommandList& commands);
void RegisterAblate(CLI::App& root, CommandList& commands);
void RegisterShow(CLI::App& root, CommandList& commands);
void RegisterBench(CLI::App& root, CommandList& commands);

// Registers every subcommand on `root` (what `cpsim` runs; tests inspect it).
void BuildCli(CLI::App& root, CommandList& commands);
// Parses and runs; returns the exit code.
int RunCli(int argc, char** argv);

// "--threads" etc. shared option helpers.
void AddThreadsOption(CLI::App* app, int* threads);
// Validator for unsigned options: decimal digits only ("-1" would otherwise
// wrap around to 2^64 - 1). Message: "a non-negative integer, got '...'".
CLI::Validator NonNegativeInteger();
// Splits a comma-separated list, skipping empty items. Throws InputError(option)
// when `text` is not empty but holds no item (",,," must not mean "the default").
std::vector<std::string> SplitNonEmptyList(const std::string& text, const std::string& option);

}  // namespace cpsim::cli
