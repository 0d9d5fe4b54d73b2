/// The case-file reference (templates/README.md) is the output of `lamiflow help case`.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "app/case_file.hpp"

TEST(Readme, CaseReferenceIsCurrent) {
  std::ifstream in(std::string(LAMIFLOW_SOURCE_DIR) + "/templates/README.md");
  ASSERT_TRUE(in) << "templates/README.md not found";
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  const std::string b = "<!-- CASE_REFERENCE_BEGIN -->\n", e = "<!-- CASE_REFERENCE_END -->";
  const auto i = text.find(b), j = text.find(e);
  ASSERT_NE(i, std::string::npos);
  ASSERT_NE(j, std::string::npos);
  const std::string section = text.substr(i + b.size(), j - i - b.size());
  EXPECT_TRUE(section == lamiflow::app::case_reference())
      << "templates/README.md is stale: replace the section between the markers with the output of `lamiflow help case`";
}
