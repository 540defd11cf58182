// report.html as text: no external request, escaping, which plots appear, the caps on the 3D
// view, and the atomic write.
#include "minemap/report/run_report.hpp"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <fstream>
#include <limits>
#include <regex>
#include <sstream>

#include "minemap/core/error.hpp"
#include "minemap/report/assets.hpp"
#include "minemap/report/html.hpp"
#include "support/test_data.hpp"
#include "synthetic_report.hpp"

namespace minemap::report {
namespace {

namespace fs = std::filesystem;

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string page_of(const RunReport& report) {
  const fs::path file = test::scratch_dir() / "report.html";
  write_run_report(file, report);
  return read_text(file);
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// From the first `from` up to the next `to`.
std::string section(const std::string& text, const std::string& from, const std::string& to) {
  const auto begin = text.find(from);
  if (begin == std::string::npos) return {};
  return text.substr(begin, text.find(to, begin) - begin);
}

TEST(ReportPage, MakesNoExternalRequest) {
  const std::string page = page_of(test::synthetic_report());
  const std::regex external(R"((src|href|action)\s*=\s*["']?\s*(https?:|//))", std::regex::icase);
  EXPECT_FALSE(std::regex_search(page, external));
  const std::regex css_url(R"(url\(\s*["']?\s*(https?:|//))", std::regex::icase);
  EXPECT_FALSE(std::regex_search(page, css_url));
  EXPECT_EQ(count(page, "<link"), 0u);
  EXPECT_EQ(count(page, "<script src"), 0u);
  EXPECT_EQ(count(page, "@import"), 0u);
  EXPECT_NE(page.find("REVISION=\"111\""), std::string::npos) << "three.js is not inlined";
}

TEST(ReportPage, BundledScriptsCannotCloseTheirScriptElement) {
  EXPECT_EQ(assets::three_js().find("</script"), std::string_view::npos);
  EXPECT_EQ(assets::viewer_js().find("</script"), std::string_view::npos);
  EXPECT_NE(assets::three_js().find("THREE"), std::string_view::npos);
}

TEST(ReportPage, EscapesEveryString) {
  RunReport report = test::synthetic_report();
  const std::string evil = "<script>alert(1)</script>";
  report.title = evil;
  report.facts.emplace_back(evil, evil);
  report.warnings.push_back(evil);
  report.tables.push_back({evil, {evil}, {{evil, "a & b"}}, evil});
  report.timings.push_back({evil, 1.0, 1, 1, 1, 1});
  report.images.push_back({evil, evil, {1, 2, 3}});
  report.run_json["note"] = evil;
  const std::string page = page_of(report);
  EXPECT_EQ(count(page, "<script>alert(1)"), 0u);
  EXPECT_EQ(count(page, "alert(1)</script>"), 0u);
  EXPECT_GE(count(page, "&lt;script&gt;alert(1)&lt;/script&gt;"), 10u);
  EXPECT_NE(page.find("a &amp; b"), std::string::npos);
  EXPECT_NE(page.find("not a PNG"), std::string::npos);
}

TEST(ReportPage, PlotsTheTrajectoryAgainstGroundTruthAndItsError) {
  const std::string page = page_of(test::synthetic_report());
  EXPECT_NE(page.find("<section id=\"trajectory\">"), std::string::npos);
  EXPECT_NE(page.find(">Top view</text>"), std::string::npos);
  EXPECT_NE(page.find(">Side view</text>"), std::string::npos);
  EXPECT_NE(page.find(">ground truth</text>"), std::string::npos);
  EXPECT_NE(page.find(">Absolute position error</text>"), std::string::npos);
  EXPECT_EQ(count(page, "<svg"), 2u);
  EXPECT_NE(page.find("<td>track</td>"), std::string::npos);
  EXPECT_NE(page.find("<td class=\"num\">58.10</td>"), std::string::npos);
  EXPECT_NE(page.find("<details>"), std::string::npos);
}

TEST(ReportPage, OmitsGroundTruthAndErrorPlotsWithoutGroundTruth) {
  RunReport report = test::synthetic_report();
  report.groundtruth.clear();
  report.ape_over_time.clear();
  const std::string page = page_of(report);
  EXPECT_NE(page.find(">Top view</text>"), std::string::npos);
  EXPECT_EQ(page.find(">ground truth</text>"), std::string::npos);
  EXPECT_EQ(page.find("Absolute position error"), std::string::npos);
  EXPECT_EQ(count(page, "<svg"), 1u);
}

TEST(ReportPage, EmbedsImagesAsDataUrls) {
  RunReport report = test::synthetic_report();
  const std::vector<unsigned char> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 0, 0};
  report.images.push_back({"Top-view slice", "z = 1 m", png});
  const std::string page = page_of(report);
  EXPECT_NE(page.find("src=\"data:image/png;base64," + html::base64(png) + "\""),
            std::string::npos);
  EXPECT_NE(page.find("<figcaption>z = 1 m</figcaption>"), std::string::npos);
}

TEST(ReportPage, CapsTheThreeDViewDeterministically) {
  RunReport report = test::synthetic_report();
  report.dense_cloud = test::tube(700, 500, 10.0, 2.0);  // 350k points
  report.occupied_voxels.clear();                        // a 500 x 500 floor of 5 cm voxels
  for (int i = 0; i < 250'000; ++i) {
    report.occupied_voxels.emplace_back(0.05f * (i % 500), 0.05f * (i / 500), -1.9f);
  }
  report.voxel_size_m = 0.05;
  const std::string page = page_of(report);
  EXPECT_NE(page.find("300000 of 350000 points"), std::string::npos);
  EXPECT_NE(page.find("200000 of 250000 voxels"), std::string::npos);
  EXPECT_LT(page.size(), 7u << 20) << "the page should stay a few MB";
  EXPECT_EQ(page, page_of(report)) << "the same report gives the same page";
}

TEST(ReportPage, LeavesOutNonFiniteValues) {
  RunReport report = test::synthetic_report();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  report.dense_cloud.points[7].x() = std::numeric_limits<float>::infinity();
  report.occupied_voxels[3].z() = std::numeric_limits<float>::quiet_NaN();
  report.path[2].y() = nan;
  report.estimate[5].world_from_camera =
      Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(nan, 0, 0));
  report.ape_over_time[4].y() = nan;
  const std::string page = page_of(report);
  const std::string plots = section(page, "<section id=\"trajectory\">", "</section>");
  EXPECT_EQ(plots.find("nan"), std::string::npos);
  EXPECT_EQ(plots.find("inf"), std::string::npos);
  const std::string data_tag = "<script id=\"viewer-data\" type=\"application/json\">";
  const auto data =
      nlohmann::json::parse(section(page, data_tag, "</script>").substr(data_tag.size()));
  for (const auto& v : {data["origin"], data["points"]["low"], data["points"]["step"],
                        data["voxels"]["low"], data["voxels"]["step"]}) {
    for (const auto& x : v) EXPECT_TRUE(x.is_number() && std::isfinite(x.get<double>())) << v;
  }
  EXPECT_NE(page.find(">Top view</text>"), std::string::npos);
  EXPECT_NE(page.find("Showing 4799 of 4800 points (the non-finite ones left out)"),
            std::string::npos);
}

TEST(ReportPage, Base64MatchesRfc4648) {
  const std::string text = "foobar";
  const std::vector<unsigned char> bytes(text.begin(), text.end());
  const std::span<const unsigned char> all(bytes);
  EXPECT_EQ(html::base64(all.first(0)), "");
  EXPECT_EQ(html::base64(all.first(1)), "Zg==");
  EXPECT_EQ(html::base64(all.first(2)), "Zm8=");
  EXPECT_EQ(html::base64(all.first(3)), "Zm9v");
  EXPECT_EQ(html::base64(all), "Zm9vYmFy");
}

// A write cut short (here by a file-size limit, which binds root too) leaves the previous
// report as it was and no temporary file beside it.
TEST(ReportPageWrite, AFailedWriteKeepsThePreviousReport) {
  const fs::path dir = test::scratch_dir();
  const fs::path file = dir / "report.html";
  write_run_report(file, test::synthetic_report());
  const std::string before = read_text(file);
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = 64 * 1024;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  std::string message;
  try {
    write_run_report(file, test::synthetic_report());
  } catch (const InputError& e) {
    message = e.what();
  }
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_NE(message.find(file.string()), std::string::npos) << message;
  EXPECT_EQ(read_text(file), before);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}

TEST(ReportPageWrite, ADirectoryInTheWayIsAnErrorNamingIt) {
  const fs::path dir = test::scratch_dir();
  const fs::path file = dir / "report.html";
  fs::create_directories(file / "inside");
  try {
    write_run_report(file, test::synthetic_report());
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::is_directory(file / "inside"));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}

TEST(ReportPageWrite, AReadOnlyFolderKeepsThePreviousReport) {
  if (geteuid() == 0) GTEST_SKIP() << "running as root: a read-only folder does not stop root";
  const fs::path dir = test::scratch_dir();
  const fs::path file = dir / "report.html";
  write_run_report(file, test::synthetic_report());
  const std::string before = read_text(file);
  fs::permissions(dir, fs::perms::owner_read | fs::perms::owner_exec);
  RunReport changed = test::synthetic_report();
  changed.title = "changed";
  EXPECT_THROW(
      {
        try {
          write_run_report(file, changed);
        } catch (const InputError& e) {
          EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
          throw;
        }
      },
      InputError);
  fs::permissions(dir, fs::perms::owner_all);
  EXPECT_EQ(read_text(file), before);
}

}  // namespace
}  // namespace minemap::report
