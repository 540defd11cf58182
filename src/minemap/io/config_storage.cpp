#include "minemap/io/config_storage.hpp"

#include <algorithm>
#include <string_view>
#include <vector>

#include "minemap/core/error.hpp"
#include "minemap/io/binary_buffer.hpp"

namespace minemap::io {

namespace fs = std::filesystem;

namespace {

// Far beyond any configuration minemap writes (3 levels), well within OpenCV's stack.
constexpr int kMaxNesting = 32;
constexpr std::size_t kMaxIndent = 128;

bool is_yaml(const fs::path& file) {
  const std::string e = file.extension().string();
  return e == ".yaml" || e == ".yml";
}

// A YAML line outside a flow collection must be a comment, a directive, a document marker,
// a sequence item or hold a "key:"; anything else is refused.
bool plain_yaml_line(std::string_view body) {
  if (body.empty() || body[0] == '#' || body[0] == '%' || body[0] == '[' || body[0] == '{')
    return true;
  if (body == "---" || body == "...") return true;
  if (body[0] == '-' && (body.size() == 1 || body[1] == ' ')) return true;
  return body.find(':') != std::string_view::npos;
}

// A quote at i starts a quoted value only where a value starts (an apostrophe inside a plain
// value such as O'Brien does not).
bool opens_value(std::string_view line, std::size_t i) {
  const std::size_t before = line.find_last_not_of(" \t", i == 0 ? 0 : i - 1);
  if (i == 0 || before == std::string_view::npos) return true;
  const char c = line[before];
  return c == ':' || c == '-' || c == '[' || c == '{' || c == ',';
}

// Updates the flow nesting depth with one line (quotes and comments skipped).
int nesting_after(std::string_view line, int depth, const fs::path& file, std::size_t number) {
  char quote = 0;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quote) {
      if (c == quote) quote = 0;
    } else if ((c == '"' || c == '\'') && opens_value(line, i)) {
      quote = c;
    } else if (c == '#' && (i == 0 || line[i - 1] == ' ' || line[i - 1] == '\t')) {
      break;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxNesting) {
        throw InputError(
            at_line(file, number, "nested deeper than " + std::to_string(kMaxNesting) + " levels"));
      }
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  if (quote) throw InputError(at_line(file, number, "cannot parse: a quoted value does not end on its line"));
  return depth;
}

void check_config_text(const std::vector<unsigned char>& bytes, const fs::path& file) {
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  for (const char c : text) {
    if (static_cast<unsigned char>(c) < 0x20 && c != '\n' && c != '\r' && c != '\t')
      throw InputError(at_file(file, "cannot parse: holds a control character (not a text configuration)"));
  }
  const bool yaml = is_yaml(file);
  int depth = 0;
  std::size_t number = 0, start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    start = end + 1;
    ++number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::size_t indent = std::min(line.find_first_not_of(" \t"), line.size());
    if (yaml && indent > kMaxIndent)
      throw InputError(at_line(file, number, "cannot parse: indented deeper than 128 columns"));
    if (yaml && depth == 0 && !plain_yaml_line(line.substr(indent))) {
      throw InputError(
          at_line(file, number, "cannot parse: expected 'key: value', not '" + std::string(line) + "'"));
    }
    depth = nesting_after(line, depth, file, number);
  }
  if (depth > 0) throw InputError(at_file(file, "cannot parse: a '[' or '{' is never closed"));
}

}  // namespace

void open_config_storage(cv::FileStorage& storage, const fs::path& file, const std::string& what) {
  check_config_text(read_file_bytes(file), file);
  try {
    storage.open(file.string(), cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw InputError(at_file(file, "cannot parse " + what + ": " + e.err));
  } catch (const std::exception& e) {
    throw InputError(at_file(file, "cannot parse " + what + ": " + e.what()));
  }
  if (!storage.isOpened()) throw InputError(at_file(file, "cannot parse " + what));
}

}  // namespace minemap::io
