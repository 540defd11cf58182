#pragma once
// Files bundled into the binary at build time (cmake/EmbedFile.cmake): three.js from Debian's
// libjs-three, and the report's own script and style sheet.

#include <string_view>

namespace minemap::report::assets {

[[nodiscard]] std::string_view three_js();    // three.min.js r111, defines the global THREE
[[nodiscard]] std::string_view viewer_js();   // viewer.js: the 3D view
[[nodiscard]] std::string_view report_css();  // report.css

}  // namespace minemap::report::assets
