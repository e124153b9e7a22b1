// The cpsim command line: building the CLI11 app and running a parsed command.
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/version.h"
#include "sim/cli/command.h"

namespace {

// The deepest parsed subcommand's name ("cpsim render").
std::string CommandPath(const CLI::App& root) {
  std::string path = "cpsim";
  const CLI::App* app = &root;
  while (true) {
    const auto subs = app->get_subcommands();
    if (subs.empty()) break;
    app = subs.front();
    path += " " + app->get_name();
  }
  return path;
}

std::string OneLine(std::string s) {
  for (char& c : s) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

}  // namespace

namespace cpsim::cli {

// cmd_ablate.cc (declared here until command.h lists it).
void RegisterRegress(CLI::App& root, CommandList& commands);
// cmd_calibrate.cc.
void RegisterCalibrate(CLI::App& root, CommandList& commands);

void BuildCli(CLI::App& root, CommandList& commands) {
  root.name("cpsim");
  root.description(
      "cpsim: an Embree ray tracer renders cuboid-annotated objects of the Objectron categories with exact "
      "ground truth, then the full CenterPose pipeline (heads, keypoint decoding, PnP, scale recovery, "
      "Objectron metrics) runs on them. Exit codes: 0 success, 2 bad input, 1 a failed check.");
  root.require_subcommand(1);
  root.set_help_all_flag("--help-all", "Print help for every subcommand");
  root.set_version_flag("--version", std::string("cpsim ") + kCpsimVersion);
  root.footer("Run 'cpsim COMMAND --help' for a command's options. Documentation: docs/cli.md.");
  RegisterRun(root, commands);
  RegisterRender(root, commands);
  RegisterMerge(root, commands);
  RegisterInfer(root, commands);
  RegisterEval(root, commands);
  RegisterAblate(root, commands);
  RegisterRegress(root, commands);
  RegisterCalibrate(root, commands);
  RegisterShow(root, commands);
  RegisterScenes(root, commands);
}

int RunCli(int argc, char** argv) {
  CLI::App root;
  cpsim::cli::CommandList commands;
  cpsim::cli::BuildCli(root, commands);

  try {
    root.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return root.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return root.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return root.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "%s: error: %s (see '%s --help')\n", CommandPath(root).c_str(),
                 OneLine(e.what()).c_str(), CommandPath(root).c_str());
    return 2;
  }
  const std::string name = CommandPath(root);
  try {
    for (const auto& c : commands) {
      if (c.app->parsed()) return c.run();
    }
    std::fprintf(stderr, "cpsim: error: no command given (see 'cpsim --help')\n");
    return 2;
  } catch (const cpsim::InputError& e) {
    std::fprintf(stderr, "%s: error: %s\n", name.c_str(), OneLine(e.what()).c_str());
    return 2;
  } catch (const std::filesystem::filesystem_error& e) {
    // A file-system call without an error code threw: its own text ("filesystem
    // error: status: ... [path]") is replaced by cpsim's form, naming the path.
    std::fprintf(stderr, "%s: error: %s: %s\n", name.c_str(), OneLine(cpsim::DisplayPath(e.path1())).c_str(),
                 cpsim::AccessProblem(e.code()).c_str());
    return 2;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "%s: error: out of memory\n", name.c_str());
    return 2;
  } catch (const std::exception& e) {
    // A library threw something that is not an InputError: report it on one line.
    std::fprintf(stderr, "%s: error: %s\n", name.c_str(), OneLine(e.what()).c_str());
    return 2;
  }
}

}  // namespace cpsim::cli
