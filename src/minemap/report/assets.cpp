#include "minemap/report/assets.hpp"

#include <cstddef>

namespace minemap::report {
namespace detail {
extern const unsigned char kThreeJs[];
extern const std::size_t kThreeJs_size;
extern const unsigned char kViewerJs[];
extern const std::size_t kViewerJs_size;
extern const unsigned char kReportCss[];
extern const std::size_t kReportCss_size;
}  // namespace detail

namespace {
std::string_view view(const unsigned char* bytes, std::size_t size) {
  return {reinterpret_cast<const char*>(bytes), size};
}
}  // namespace

std::string_view assets::three_js() { return view(detail::kThreeJs, detail::kThreeJs_size); }
std::string_view assets::viewer_js() { return view(detail::kViewerJs, detail::kViewerJs_size); }
std::string_view assets::report_css() { return view(detail::kReportCss, detail::kReportCss_size); }

}  // namespace minemap::report
