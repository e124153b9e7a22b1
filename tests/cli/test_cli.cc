// The command line: every option is described; bad options and missing files
// give one clear line and exit code 2.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <set>
#include <string>

#include <unistd.h>

#include "sim/cli/command.h"
#include "tests/testing/matchers.h"

namespace cpsim::cli {
namespace {

struct Output {
  int code = -1;
  std::string stdout_text;
  std::string stderr_text;
};

// Runs the built cpsim binary with `args`.
Output RunCpsim(const std::string& args) {
  // One folder per test and process: ctest -j runs tests (and other build
  // folders' tests) at the same time.
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const auto dir = std::filesystem::temp_directory_path() / "cpsim_tests" /
                   (std::string("cli_run.") + info->name() + "." + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string out = (dir / "stdout").string(), err = (dir / "stderr").string();
  const std::string cmd = std::string(CPSIM_BINARY_DIR) + "/cpsim " + args + " >" + out + " 2>" + err;
  const int status = std::system(cmd.c_str());
  Output o;
  o.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  {
    std::ifstream so(out), se(err);
    o.stdout_text.assign(std::istreambuf_iterator<char>(so), {});
    o.stderr_text.assign(std::istreambuf_iterator<char>(se), {});
  }
  std::filesystem::remove_all(dir);
  return o;
}

size_t Lines(const std::string& s) { return static_cast<size_t>(std::count(s.begin(), s.end(), '\n')); }

TEST(Cli, EveryOptionOfEverySubcommandIsDescribed) {
  CLI::App root;
  CommandList commands;
  BuildCli(root, commands);
  const auto subs = root.get_subcommands([](CLI::App*) { return true; });
  std::set<std::string> names;
  for (CLI::App* sub : subs) {
    names.insert(sub->get_name());
    EXPECT_FALSE(sub->get_description().empty()) << sub->get_name();
    const std::string help = sub->help();
    for (const CLI::Option* opt : sub->get_options()) {
      EXPECT_FALSE(opt->get_description().empty()) << sub->get_name() << " " << opt->get_name();
      EXPECT_NE(help.find(opt->get_name(false, true).substr(0, 20)), std::string::npos)
          << sub->get_name() << " help lacks " << opt->get_name();
    }
  }
  for (const char* expected :
       {"run", "render", "merge", "infer", "eval", "show", "scenes", "ablate", "regress"}) {
    EXPECT_TRUE(names.count(expected)) << expected;
  }
}

TEST(Cli, HelpExitsZeroForEverySubcommand) {
  for (const char* sub :
       {"", "run", "render", "merge", "infer", "eval", "show", "scenes", "ablate", "regress"}) {
    const Output o = RunCpsim(std::string(sub) + " --help");
    EXPECT_EQ(o.code, 0) << sub;
    EXPECT_NE(o.stdout_text.find("Usage"), std::string::npos) << sub;
  }
}

TEST(Cli, UnknownOptionIsOneLineAndExitTwo) {
  // The --out folder is never written: the option error comes first.
  const Output o = RunCpsim("render --scene mug --frames 1 --out /tmp/x --bogus");  // path-check: allow
  EXPECT_EQ(o.code, 2);
  EXPECT_EQ(Lines(o.stderr_text), 1u) << o.stderr_text;
  EXPECT_NE(o.stderr_text.find("--bogus"), std::string::npos) << o.stderr_text;
  EXPECT_EQ(RunCpsim("frobnicate").code, 2);
  EXPECT_EQ(RunCpsim("").code, 2);
}

TEST(Cli, MissingFilesAreOneLineAndExitTwo) {
  const auto dir = testing::TestTempDir();
  struct Case {
    std::string args;
    std::string mention;
  };
  const std::vector<Case> cases = {
      {"render --scene /nonexistent/scene.yaml --frames 1 --out " + (dir / "a").string(),
       "/nonexistent/scene.yaml"},
      {"render --scene notacategory --frames 1 --out " + (dir / "b").string(), "notacategory"},
      {"infer --data /nonexistent/data --heads oracle --out " + (dir / "c").string(), "/nonexistent/data"},
      {"eval --data /nonexistent/data --pred /nonexistent/pred --out " + (dir / "d").string(),
       "/nonexistent"},
      {"show /nonexistent/000000.json", "/nonexistent/000000.json"},
      {"infer --data /nonexistent --heads npy:/nonexistent/heads --out " + (dir / "e").string(),
       "/nonexistent"},
  };
  for (const auto& c : cases) {
    const Output o = RunCpsim(c.args);
    EXPECT_EQ(o.code, 2) << c.args;
    EXPECT_EQ(Lines(o.stderr_text), 1u) << c.args << ": " << o.stderr_text;
    EXPECT_NE(o.stderr_text.find(c.mention), std::string::npos) << c.args << ": " << o.stderr_text;
    EXPECT_EQ(o.stderr_text.find("internal error"), std::string::npos);
  }
  // No partial output was left behind.
  for (const char* d : {"a", "b", "c", "d", "e"}) EXPECT_FALSE(std::filesystem::exists(dir / d)) << d;
}

// docs/cli.md's reference section is the current `cpsim --help-all`
// (regenerate it with tools/update-cli-doc).
TEST(Cli, DocsCliMdIsCurrent) {
  const Output o = RunCpsim("--help-all");
  ASSERT_EQ(o.code, 0);
  std::ifstream in(std::string(CPSIM_SOURCE_DIR) + "/docs/cli.md");
  ASSERT_TRUE(in.good());
  const std::string doc((std::istreambuf_iterator<char>(in)), {});
  const std::string begin = "<!-- BEGIN cpsim --help-all -->\n```text\n";
  const std::string end = "```\n<!-- END cpsim --help-all -->";
  const size_t b = doc.find(begin), e = doc.find(end);
  ASSERT_NE(b, std::string::npos);
  ASSERT_NE(e, std::string::npos);
  const std::string documented = doc.substr(b + begin.size(), e - b - begin.size());
  EXPECT_TRUE(documented == o.stdout_text)
      << "docs/cli.md is out of date: run tools/update-cli-doc (" << documented.size() << " vs "
      << o.stdout_text.size() << " bytes)";
}

}  // namespace
}  // namespace cpsim::cli
