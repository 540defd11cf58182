#pragma once
// Access to ../shared/data for tests: a test that needs it skips with a visible
// message when the folder is absent, and fails instead when CI=true.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace minemap::test {

inline std::filesystem::path shared_data_dir() { return MINEMAP_SHARED_DATA_DIR; }

inline bool running_in_ci() {
  const char* ci = std::getenv("CI");
  return ci && std::string(ci) == "true";
}

// A fresh empty folder under the system temp dir, unique per test.
inline std::filesystem::path scratch_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "minemap-tests" /
                                    (std::string(info->test_suite_name()) + "." + info->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace minemap::test

// Use at the top of a test: binds `data` to ../shared/data/<sub>.
#define MINEMAP_REQUIRE_DATA(data, sub)                                                           \
  const std::filesystem::path data = ::minemap::test::shared_data_dir() / (sub);                  \
  if (!std::filesystem::exists(data)) {                                                           \
    if (::minemap::test::running_in_ci()) FAIL() << "CI=true but test data is missing: " << data; \
    GTEST_SKIP() << "test data not found, skipping: " << data;                                    \
  }
