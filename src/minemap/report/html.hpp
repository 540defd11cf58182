#pragma once
// Small pieces for writing report.html: escaping, base64 and number formatting.

#include <span>
#include <string>
#include <string_view>

namespace minemap::report::html {

// Escapes & < > " ' so the text is safe in element content and in quoted attributes.
[[nodiscard]] std::string escape(std::string_view text);

// RFC 4648 base64 with padding, for data: URLs and the 3D view's blobs.
[[nodiscard]] std::string base64(std::span<const unsigned char> bytes);

// printf-style "%.<decimals>f"; "–" for NaN.
[[nodiscard]] std::string fixed(double value, int decimals);

}  // namespace minemap::report::html
