#include "minemap/io/text_lines.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "minemap/core/error.hpp"

namespace minemap::io {

std::vector<TextLine> read_text_lines(const std::filesystem::path& file, std::string& storage) {
  if (!std::filesystem::exists(file)) throw InputError(at_file(file, "file not found"));
  if (std::filesystem::is_directory(file))
    throw InputError(at_file(file, "is a folder, not a file"));
  std::ifstream stream(file, std::ios::binary);
  if (!stream) throw InputError(at_file(file, "cannot open"));
  std::ostringstream buffer;
  buffer << stream.rdbuf();
  storage = buffer.str();

  std::vector<TextLine> lines;
  std::string_view text(storage);
  std::size_t number = 0;
  while (!text.empty()) {
    const std::size_t end = text.find('\n');
    std::string_view line = text.substr(0, end);
    text = end == std::string_view::npos ? std::string_view() : text.substr(end + 1);
    ++number;
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) {
      line = line.substr(0, hash);
    }
    TextLine parsed{number, {}};
    std::size_t pos = 0;
    while (pos < line.size()) {
      while (pos < line.size() && std::isspace(static_cast<unsigned char>(line[pos]))) ++pos;
      std::size_t stop = pos;
      while (stop < line.size() && !std::isspace(static_cast<unsigned char>(line[stop]))) ++stop;
      if (stop > pos) parsed.fields.push_back(line.substr(pos, stop - pos));
      pos = stop;
    }
    if (!parsed.fields.empty()) lines.push_back(std::move(parsed));
  }
  return lines;
}

double parse_double(std::string_view text, const std::filesystem::path& file, std::size_t line,
                    std::string_view what) {
  double value = 0.0;
  const char* end = text.data() + text.size();
  const auto [ptr, error] = std::from_chars(text.data(), end, value);
  if (error != std::errc() || ptr != end) {
    throw InputError(
        at_line(file, line, std::string(what) + " '" + std::string(text) + "' is not a number"));
  }
  if (!std::isfinite(value)) {
    throw InputError(
        at_line(file, line, std::string(what) + " '" + std::string(text) + "' is not finite"));
  }
  return value;
}

}  // namespace minemap::io
