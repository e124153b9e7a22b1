// The version string has one source: project(cpsim VERSION ...) in the top-level
// CMakeLists.txt. Read it here independently (a text search of that file) and
// compare with what the code reports.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "pipeline/core/version.h"

namespace cpsim {
namespace {

TEST(Version, IsTheTopLevelProjectVersion) {
  std::ifstream in(std::string(CPSIM_SOURCE_DIR) + "/CMakeLists.txt");
  ASSERT_TRUE(in.good());
  std::stringstream text;
  text << in.rdbuf();
  std::smatch m;
  const std::string s = text.str();
  ASSERT_TRUE(std::regex_search(s, m, std::regex(R"(project\(cpsim\s+VERSION\s+([0-9]+\.[0-9]+\.[0-9]+))")));
  EXPECT_EQ(std::string(kCpsimVersion), m[1].str());
}

}  // namespace
}  // namespace cpsim
