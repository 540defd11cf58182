// report.html in a real browser: headless chromium loads the page from disk with software
// WebGL, and the test reads the DOM it leaves and the pixels of its screenshot.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <regex>

#include "headless_chromium.hpp"
#include "minemap/report/run_report.hpp"
#include "support/test_data.hpp"
#include "synthetic_report.hpp"

namespace minemap::report {
namespace {

namespace fs = std::filesystem;

constexpr int kWindowWidth = 1280, kWindowHeight = 1400;

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// The lines chromium logs for the page's console: the page writes none unless it fails.
std::string console_lines(const std::string& log) {
  std::string lines;
  std::istringstream in(log);
  for (std::string line; std::getline(in, line);) {
    if (line.find(":CONSOLE") != std::string::npos) lines += line + "\n";
  }
  return lines;
}

// body[data-view-rect] = "x,y,width,height" of the 3D view in page pixels, set by viewer.js.
cv::Rect view_rect(const std::string& dom) {
  std::smatch m;
  const std::regex pattern(R"re(data-view-rect="(\d+),(\d+),(\d+),(\d+)")re");
  if (!std::regex_search(dom, m, pattern)) return {};
  return {std::stoi(m[1]), std::stoi(m[2]), std::stoi(m[3]), std::stoi(m[4])};
}

// Share of the pixels that differ clearly from the view's background (#1b2029).
double drawn_share(const cv::Mat& view) {
  const cv::Vec3b background(0x29, 0x20, 0x1b);  // BGR
  std::size_t drawn = 0;
  for (int y = 0; y < view.rows; ++y) {
    for (int x = 0; x < view.cols; ++x) {
      const cv::Vec3b p = view.at<cv::Vec3b>(y, x);
      int difference = 0;
      for (int c = 0; c < 3; ++c) difference = std::max(difference, std::abs(p[c] - background[c]));
      if (difference > 40) ++drawn;
    }
  }
  return static_cast<double>(drawn) / static_cast<double>(view.total());
}

TEST(ReportBrowser, ChromiumRendersThePageWithoutErrors) {
  const auto chromium = test::find_chromium();
  if (!chromium) {
    if (test::running_in_ci()) FAIL() << "CI=true but chromium is not installed";
    GTEST_SKIP() << "chromium not found (apt install chromium, or set MINEMAP_CHROMIUM): "
                    "skipping the browser test";
  }
  const fs::path dir = test::scratch_dir();
  const fs::path page = dir / "report.html", screenshot = dir / "screenshot.png";
  write_run_report(page, test::synthetic_report());

  const test::BrowserRun run = test::run_headless_chromium(
      *chromium, page, screenshot, dir, kWindowWidth, kWindowHeight, std::chrono::seconds(50));
  ASSERT_FALSE(run.timed_out) << "chromium ran past its deadline; log:\n" << run.log;
  EXPECT_FALSE(run.group_left_behind) << "a chromium process outlived the run";
  ASSERT_EQ(run.exit_code, 0) << run.log;
  EXPECT_EQ(console_lines(run.log), "") << "the page wrote to the console";

  EXPECT_NE(run.dom.find("<body data-status=\"ok\""), std::string::npos)
      << "the 3D view did not render a frame";
  EXPECT_EQ(run.dom.find("data-errors="), std::string::npos);
  EXPECT_NE(run.dom.find("<div id=\"js-errors\" class=\"js-errors\" role=\"alert\"></div>"),
            std::string::npos);
  EXPECT_EQ(count(run.dom, "<svg"), 2u) << "the trajectory and APE plots";
  EXPECT_EQ(count(run.dom, "<canvas"), 1u);

  const cv::Mat image = cv::imread(screenshot.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty()) << "no screenshot at " << screenshot;
  EXPECT_EQ(image.cols, kWindowWidth);
  const cv::Rect rect = view_rect(run.dom);
  ASSERT_GT(rect.area(), 100 * 100) << "no data-view-rect in the DOM";
  ASSERT_EQ(rect & cv::Rect(0, 0, image.cols, image.rows), rect)
      << "the 3D view is not inside the screenshot: " << rect;
  const cv::Mat view = image(rect);
  cv::Scalar mean, deviation;
  cv::meanStdDev(view, mean, deviation);
  const double share = drawn_share(view);
  EXPECT_GT(share, 0.03) << "the 3D view is (nearly) blank";
  EXPECT_LT(share, 0.9) << "the 3D view is (nearly) one colour";
  EXPECT_GT(deviation[0] + deviation[1] + deviation[2], 20.0) << "the 3D view is one colour";
}

}  // namespace
}  // namespace minemap::report
