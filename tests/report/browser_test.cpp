// report.html in a real browser: headless chromium loads the page from disk with software
// WebGL, a probe drives the 3D view like a user, and the test reads the DOM chromium leaves
// and the pixels of its screenshot.
#include <gtest/gtest.h>

#include <fstream>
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

// Appended to a copy of the page: drags (rotate), right-drags (pan), zooms, toggles a layer
// off and on and resets with a double-click, as a user would; any error lands in the page's
// error box. It counts the images that decoded and the resources the page fetched (Resource
// Timing: data: URLs are not fetches). data-probe="done" says it ran.
constexpr const char* kInteractionProbe = R"js(<script>
setTimeout(function () {
  var canvas = document.querySelector("#viewer canvas");
  function pointer(type, x, y, button) {
    canvas.dispatchEvent(new PointerEvent(type, {clientX: x, clientY: y, button: button,
                                                 pointerId: 1, bubbles: true}));
  }
  try {
    pointer("pointerdown", 400, 300, 0); pointer("pointermove", 520, 340, 0);
    pointer("pointerup", 520, 340, 0);
    pointer("pointerdown", 400, 300, 2); pointer("pointermove", 300, 260, 2);
    pointer("pointerup", 300, 260, 2);
    canvas.dispatchEvent(new WheelEvent("wheel", {deltaY: -300, bubbles: true,
                                                  cancelable: true}));
    document.getElementById("show-cloud").click();
    document.getElementById("show-cloud").click();
    canvas.dispatchEvent(new MouseEvent("dblclick", {bubbles: true}));
  } catch (e) {
    window.minemapReportError("interaction: " + e.message);
  }
  document.body.dataset.images = String(Array.prototype.filter.call(document.images,
      function (image) { return image.complete && image.naturalWidth > 0; }).length);
  document.body.dataset.requests = String(performance.getEntriesByType("resource").length);
  document.body.dataset.probe = "done";
}, 200);
</script>
)js";

void append_probe(const fs::path& page) {
  std::string html = test::slurp(page);
  const auto body_end = html.rfind("</body>");
  ASSERT_NE(body_end, std::string::npos);
  html.insert(body_end, kInteractionProbe);
  std::ofstream(page, std::ios::binary) << html;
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
  append_probe(page);

  const test::BrowserRun run = test::run_headless_chromium(
      *chromium, page, screenshot, dir, kWindowWidth, kWindowHeight, std::chrono::seconds(50));
  ASSERT_FALSE(run.timed_out) << "chromium ran past its deadline; log:\n" << run.log;
  EXPECT_FALSE(run.group_left_behind) << "a chromium process outlived the run";
  ASSERT_EQ(run.exit_code, 0) << run.log;
  EXPECT_EQ(console_lines(run.log), "") << "the page wrote to the console";

  EXPECT_NE(run.dom.find("<body data-status=\"ok\""), std::string::npos)
      << "the 3D view did not render a frame";
  EXPECT_NE(run.dom.find("data-probe=\"done\""), std::string::npos) << "the probe did not run";
  EXPECT_EQ(run.dom.find("data-errors="), std::string::npos);
  EXPECT_NE(run.dom.find("data-images=\"1\""), std::string::npos) << "the PNG did not decode";
  EXPECT_NE(run.dom.find("data-requests=\"0\""), std::string::npos) << "the page fetched";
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
