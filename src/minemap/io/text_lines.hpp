#pragma once
// Line-oriented reading of the whitespace-separated text files of our field
// (TUM lists and trajectories), with '#' comments and file:line errors.

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace minemap::io {

struct TextLine {
  std::size_t number = 0;  // 1-based line number in the file
  std::vector<std::string_view> fields;
};

// The file's non-empty, non-comment lines split on whitespace. The returned views
// point into `storage`, which must outlive them. Throws InputError if unreadable.
std::vector<TextLine> read_text_lines(const std::filesystem::path& file, std::string& storage);

// Parses a finite double; throws InputError "file:line: <what> '<text>' is not a number".
double parse_double(std::string_view text, const std::filesystem::path& file, std::size_t line,
                    std::string_view what);

}  // namespace minemap::io
