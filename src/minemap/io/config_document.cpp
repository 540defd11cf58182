#include "minemap/io/config_document.hpp"

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <optional>
#include <vector>

#include "minemap/core/error.hpp"
#include "minemap/io/binary_buffer.hpp"

namespace minemap::io {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Far beyond any configuration minemap writes (3 levels).
constexpr int kMaxDepth = 32;

bool is_space(char c) { return c == ' ' || c == '\t'; }

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

// Well-formed UTF-8 (YAML and JSON are UTF-8 text), checked by nlohmann_json's own encoder,
// so that no string of the document can make a later dump() throw.
bool is_utf8(std::string_view s) {
  try {
    (void)json(std::string(s)).dump();
    return true;
  } catch (const json::type_error&) {
    return false;
  }
}

bool is_item(std::string_view text) { return text == "-" || text.starts_with("- "); }

// YAML 1.2 core-schema numbers: [-+]? (digits [. digits*] | . digits) ([eE] [-+]? digits)?,
// and .inf / .nan in three spellings.
std::optional<json> number(std::string_view s) {
  std::string_view body = s;
  const bool negative = !body.empty() && body[0] == '-';
  if (!body.empty() && (body[0] == '-' || body[0] == '+')) body.remove_prefix(1);
  if (body == ".inf" || body == ".Inf" || body == ".INF") {
    return json(negative ? -std::numeric_limits<double>::infinity()
                         : std::numeric_limits<double>::infinity());
  }
  if (s == ".nan" || s == ".NaN" || s == ".NAN") return json(std::nan(""));
  std::size_t i = 0, digits = 0;
  while (i < body.size() && std::isdigit(static_cast<unsigned char>(body[i]))) ++i, ++digits;
  bool integral = true;
  if (i < body.size() && body[i] == '.') {
    integral = false;
    ++i;
    while (i < body.size() && std::isdigit(static_cast<unsigned char>(body[i]))) ++i, ++digits;
  }
  if (digits == 0) return std::nullopt;
  if (i < body.size() && (body[i] == 'e' || body[i] == 'E')) {
    integral = false;
    ++i;
    if (i < body.size() && (body[i] == '-' || body[i] == '+')) ++i;
    const std::size_t exponent = i;
    while (i < body.size() && std::isdigit(static_cast<unsigned char>(body[i]))) ++i;
    if (i == exponent) return std::nullopt;
  }
  if (i != body.size()) return std::nullopt;
  const std::string_view text = s[0] == '+' ? s.substr(1) : s;
  if (integral) {
    std::int64_t v = 0;
    const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
    if (r.ec == std::errc() && r.ptr == text.data() + text.size()) return json(v);
  }
  // strtod: overflow gives +-HUGE_VAL, underflow 0 (the validated grammar above has no
  // locale-dependent part but the '.', and minemap never changes the C locale).
  return json(std::strtod(std::string(text).c_str(), nullptr));
}

json plain_scalar(std::string_view s) {
  if (s == "true" || s == "True" || s == "TRUE") return true;
  if (s == "false" || s == "False" || s == "FALSE") return false;
  if (s == "~" || s == "null" || s == "Null" || s == "NULL") return nullptr;
  if (auto n = number(s)) return *n;
  return std::string(s);
}

// One logical line: comment stripped, flow collections spanning lines joined.
struct Line {
  std::size_t number;
  std::size_t indent;
  std::string text;
};

class YamlReader {
 public:
  YamlReader(std::string_view text, const fs::path& file, const std::string& what)
      : file_(file), what_(what) {
    split(text);
  }

  json document() {
    if (lines_.empty()) return json::object();
    json root = block(lines_[0].indent, 0);
    if (pos_ < lines_.size()) fail(lines_[pos_].number, "unexpected indentation");
    return root;
  }

 private:
  [[noreturn]] void fail(std::size_t line, const std::string& why) const {
    throw InputError(at_line(file_, line, "cannot parse " + what_ + ": " + why));
  }

  // Splits into lines; strips comments; joins a flow collection's lines into one.
  void split(std::string_view text) {
    std::size_t number = 0, start = 0;
    bool in_document = false, ended = false;
    std::string pending;
    std::size_t pending_number = 0, pending_indent = 0;
    int flow = 0;
    while (start < text.size()) {
      std::size_t end = text.find('\n', start);
      if (end == std::string_view::npos) end = text.size();
      std::string_view raw = text.substr(start, end - start);
      start = end + 1;
      ++number;
      if (!raw.empty() && raw.back() == '\r') raw.remove_suffix(1);
      for (const char c : raw) {
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t')
          fail(number, "holds a control character (not a text configuration)");
      }
      const int flow_at_start = flow;
      const std::string_view body = strip_comment(raw, number, flow);
      const std::size_t indent = raw.find_first_not_of(' ');
      if (flow_at_start > 0) {  // a continuation of the pending flow collection
        pending += ' ';
        pending += trim(body);
        if (flow == 0) lines_.push_back({pending_number, pending_indent, std::move(pending)});
        continue;
      }
      const std::string_view content = trim(body);
      if (content.empty()) continue;
      if (indent != std::string_view::npos && raw[indent] == '\t')
        fail(number, "a tab in the indentation (YAML indents with spaces)");
      if (ended) fail(number, "text after the document's end ('...')");
      if (content[0] == '%' && indent == 0 && !in_document) continue;  // %YAML:1.0
      if (content == "---") {
        if (in_document) fail(number, "a second document ('---'): one per file");
        in_document = true;
        continue;
      }
      if (content.starts_with("---") || content.starts_with("...")) {
        if (content != "...") fail(number, "'" + std::string(content) + "' is no document marker");
        ended = true;
        continue;
      }
      in_document = true;
      if (flow > 0) {
        pending = std::string(content);
        pending_number = number;
        pending_indent = indent;
        continue;
      }
      lines_.push_back({number, indent, std::string(content)});
    }
    if (flow > 0) fail(pending_number, "a '[' or '{' is never closed");
  }

  // The line up to a comment; updates the flow depth (quotes skipped). Quotes open only
  // where a value starts, so an apostrophe inside a plain value (O'Brien) is text.
  std::string_view strip_comment(std::string_view line, std::size_t number, int& flow) {
    char quote = 0;
    for (std::size_t i = 0; i < line.size(); ++i) {
      const char c = line[i];
      if (quote == '"' && c == '\\') {
        ++i;
      } else if (quote == '\'' && c == '\'' && i + 1 < line.size() && line[i + 1] == '\'') {
        ++i;
      } else if (quote) {
        if (c == quote) quote = 0;
      } else if ((c == '"' || c == '\'') && opens_value(line, i)) {
        quote = c;
      } else if (c == '#' && (i == 0 || is_space(line[i - 1]))) {
        return line.substr(0, i);
      } else if (c == '[' || c == '{') {
        if (++flow > kMaxDepth)
          fail(number, "nested deeper than " + std::to_string(kMaxDepth) + " levels");
      } else if (c == ']' || c == '}') {
        if (--flow < 0) fail(number, std::string("a '") + c + "' closes nothing");
      }
    }
    if (quote) fail(number, "a quoted value does not end on its line");
    return line;
  }

  static bool opens_value(std::string_view line, std::size_t i) {
    std::size_t j = i;
    while (j > 0 && is_space(line[j - 1])) --j;
    if (j == 0) return true;
    const char c = line[j - 1];
    return c == ':' || c == '-' || c == '[' || c == '{' || c == ',';
  }

  json block(std::size_t indent, int depth) {
    const Line& line = lines_[pos_];
    if (depth > kMaxDepth) fail(line.number, "nested deeper than 32 levels");
    if (line.text[0] == '[' || line.text[0] == '{') {  // a flow collection as the block
      ++pos_;
      json v = value(line.text, line.number, depth + 1);
      expect_indent(indent);
      return v;
    }
    return is_item(line.text) ? sequence(indent, depth) : mapping(indent, depth);
  }

  void expect_indent(std::size_t indent) const {
    if (pos_ < lines_.size() && lines_[pos_].indent > indent)
      fail(lines_[pos_].number, "unexpected indentation");
  }

  json sequence(std::size_t indent, int depth) {
    json items = json::array();
    while (pos_ < lines_.size() && lines_[pos_].indent == indent && is_item(lines_[pos_].text)) {
      Line& line = lines_[pos_];
      const std::string_view rest = std::string_view(line.text).substr(1);
      const std::string_view content = trim(rest);
      if (content.empty()) {
        ++pos_;
        if (pos_ < lines_.size() && lines_[pos_].indent > indent) {
          items.push_back(block(lines_[pos_].indent, depth + 1));
        } else {
          items.push_back(nullptr);
        }
      } else if (is_item(content) || key_end(content, line.number)) {
        // "- key: value" or "- - x": a block starting at the content's column.
        line.indent += 1 + rest.size() - content.size();
        line.text = std::string(content);
        items.push_back(block(line.indent, depth + 1));
      } else {
        ++pos_;
        items.push_back(value(content, line.number, depth + 1));
      }
      expect_indent(indent);
    }
    return items;
  }

  // Where a block map's key ends (its ':' followed by a space or the line's end); nullopt
  // when the line holds no key. A quoted key ends at its closing quote.
  std::optional<std::size_t> key_end(std::string_view text, std::size_t number) const {
    if (text.empty() || text[0] == '[' || text[0] == '{') return std::nullopt;
    std::size_t from = 0;
    if (text[0] == '"' || text[0] == '\'') {
      from = text.find(text[0], 1);
      if (from == std::string_view::npos) fail(number, "a quoted key does not end");
    }
    for (std::size_t i = from; i < text.size(); ++i) {
      if (text[i] == ':' && (i + 1 == text.size() || is_space(text[i + 1]))) return i;
    }
    return std::nullopt;
  }

  json mapping(std::size_t indent, int depth) {
    json map = json::object();
    while (pos_ < lines_.size() && lines_[pos_].indent == indent) {
      const Line& line = lines_[pos_];
      if (is_item(line.text)) fail(line.number, "a list item where a key was expected");
      const auto end = key_end(line.text, line.number);
      if (!end) fail(line.number, "expected 'key: value', not '" + line.text + "'");
      const std::string key = key_text(trim(std::string_view(line.text).substr(0, *end)), line);
      if (map.contains(key)) fail(line.number, "key '" + key + "' appears twice");
      const std::string_view rest = trim(std::string_view(line.text).substr(*end + 1));
      const std::size_t number = line.number;
      ++pos_;
      if (!rest.empty()) {
        map[key] = value(rest, number, depth + 1);
      } else if (pos_ < lines_.size() && lines_[pos_].indent > indent) {
        map[key] = block(lines_[pos_].indent, depth + 1);
      } else if (pos_ < lines_.size() && lines_[pos_].indent == indent &&
                 is_item(lines_[pos_].text)) {
        map[key] = sequence(indent, depth + 1);  // "key:\n- a": a list at the key's column
      } else {
        map[key] = nullptr;
      }
      expect_indent(indent);
    }
    return map;
  }

  std::string key_text(std::string_view key, const Line& line) const {
    if (key.empty()) fail(line.number, "an empty key");
    if (key[0] == '"' || key[0] == '\'') {
      std::size_t i = 0;
      std::string text = quoted(key, i, line.number);
      if (i != key.size()) fail(line.number, "text after a quoted key");
      return text;
    }
    return std::string(key);
  }

  // A value after "key:" or "- ": a flow collection or a scalar, nothing after it.
  json value(std::string_view text, std::size_t number, int depth) {
    const char c = text[0];
    if (c == '!' || c == '&' || c == '*' || c == '|' || c == '>' || c == '@' || c == '`') {
      fail(number,
           std::string("'") + c + "' (tags, anchors, aliases and block scalars are not supported)");
    }
    std::size_t i = 0;
    json v;
    if (c == '[' || c == '{') {
      v = flow_value(text, i, number, depth);
    } else if (c == '"' || c == '\'') {
      v = quoted(text, i, number);
    } else {
      return plain_scalar(text);
    }
    while (i < text.size() && is_space(text[i])) ++i;
    if (i != text.size()) fail(number, "text after a value: '" + std::string(text.substr(i)) + "'");
    return v;
  }

  std::string quoted(std::string_view s, std::size_t& i, std::size_t number) const {
    const char q = s[i++];
    std::string out;
    while (i < s.size()) {
      const char c = s[i++];
      if (q == '\'' && c == '\'') {
        if (i < s.size() && s[i] == '\'') {
          out += '\'';
          ++i;
          continue;
        }
        return out;
      }
      if (q == '"' && c == '"') return out;
      if (q == '"' && c == '\\') {
        if (i == s.size()) break;
        const char e = s[i++];
        switch (e) {
          case 'n':
            out += '\n';
            break;
          case 't':
            out += '\t';
            break;
          case '\\':
          case '"':
          case '\'':
          case '/':
            out += e;
            break;
          default:
            fail(number, std::string("unknown escape '\\") + e + "' in a quoted value");
        }
        continue;
      }
      out += c;
    }
    fail(number, "a quoted value does not end");
  }

  void skip_space(std::string_view s, std::size_t& i) const {
    while (i < s.size() && is_space(s[i])) ++i;
  }

  // A value inside a flow collection: a nested collection, a quoted or a plain scalar (up to
  // the next ',', ']', '}' or, for a key, ':').
  json flow_value(std::string_view s, std::size_t& i, std::size_t number, int depth,
                  bool key = false) {
    if (depth > kMaxDepth) fail(number, "nested deeper than 32 levels");
    skip_space(s, i);
    if (i == s.size()) fail(number, "a '[' or '{' is never closed");
    if (s[i] == '[' || s[i] == '{') return flow_collection(s, i, number, depth);
    if (s[i] == '"' || s[i] == '\'') return quoted(s, i, number);
    const std::size_t start = i;
    while (i < s.size() && s[i] != ',' && s[i] != ']' && s[i] != '}' &&
           !(key && s[i] == ':' && (i + 1 == s.size() || is_space(s[i + 1])))) {
      if (s[i] == '[' || s[i] == '{' || s[i] == '"') fail(number, "a misplaced bracket or quote");
      ++i;
    }
    const std::string_view text = trim(s.substr(start, i - start));
    if (text.empty()) fail(number, "an empty value in a list or map");
    return plain_scalar(text);
  }

  json flow_collection(std::string_view s, std::size_t& i, std::size_t number, int depth) {
    const bool list = s[i++] == '[';
    const char close = list ? ']' : '}';
    json out = list ? json::array() : json::object();
    skip_space(s, i);
    if (i < s.size() && s[i] == close) return ++i, out;
    while (true) {
      if (list) {
        out.push_back(flow_value(s, i, number, depth + 1));
      } else {
        const json k = flow_value(s, i, number, depth + 1, true);
        if (k.is_structured()) fail(number, "a list or map as a key");
        const std::string key = k.is_string() ? k.get<std::string>() : k.dump();
        skip_space(s, i);
        if (i == s.size() || s[i] != ':') fail(number, "expected ':' after key '" + key + "'");
        ++i;
        skip_space(s, i);
        if (out.contains(key)) fail(number, "key '" + key + "' appears twice");
        out[key] = i < s.size() && (s[i] == ',' || s[i] == '}')
                       ? json(nullptr)
                       : flow_value(s, i, number, depth + 1);
      }
      skip_space(s, i);
      if (i == s.size()) fail(number, "a '[' or '{' is never closed");
      if (s[i] == close) return ++i, out;
      if (s[i] != ',') fail(number, std::string("expected ',' or '") + close + "'");
      ++i;
    }
  }

  const fs::path& file_;
  const std::string& what_;
  std::vector<Line> lines_;
  std::size_t pos_ = 0;
};

// Nesting of a JSON text (strings skipped), so that no document deeper than kMaxDepth is
// built.
void check_json_depth(std::string_view text, const fs::path& file, const std::string& what) {
  int depth = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\')
        ++i;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if ((c == '[' || c == '{') && ++depth > kMaxDepth) {
      throw InputError(at_file(file, "cannot parse " + what + ": nested deeper than 32 levels"));
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
}

}  // namespace

json parse_config_yaml(std::string_view text, const fs::path& file, const std::string& what) {
  if (!is_utf8(text)) throw InputError(at_file(file, "cannot parse " + what + ": not UTF-8 text"));
  return YamlReader(text, file, what).document();
}

json read_config_document(const fs::path& file, const std::string& what) {
  const std::vector<unsigned char> bytes = read_file_bytes(file);
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  const std::string extension = file.extension().string();
  if (extension == ".yaml" || extension == ".yml") return parse_config_yaml(text, file, what);
  check_json_depth(text, file, what);
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    std::string why = e.what();
    if (const auto p = why.find("] "); p != std::string::npos) why = why.substr(p + 2);
    throw InputError(at_file(file, "cannot parse " + what + ": " + why));
  }
}

}  // namespace minemap::io
