#pragma once
// Errors minemap reports to its users: one line naming the file, line or value at fault.

#include <filesystem>
#include <stdexcept>
#include <string>

namespace minemap {

// Input that cannot be used: a missing file, a malformed line, a value out of range.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// "<file>: <what>" or "<file>:<line>: <what>", the form compilers use.
inline std::string at_file(const std::filesystem::path& file, const std::string& what) {
  return file.string() + ": " + what;
}
inline std::string at_line(const std::filesystem::path& file, std::size_t line,
                           const std::string& what) {
  return file.string() + ":" + std::to_string(line) + ": " + what;
}

}  // namespace minemap
