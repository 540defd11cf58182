#include "minemap/io/atomic_file.hpp"

#include <unistd.h>

#include <fstream>
#include <string>
#include <system_error>

#include "minemap/core/error.hpp"

namespace minemap::io {

namespace fs = std::filesystem;

void write_atomically(const fs::path& path, const std::function<void(std::ostream&)>& write) {
  const fs::path parent = path.has_parent_path() ? path.parent_path() : fs::path(".");
  if (!fs::is_directory(parent)) {
    throw InputError(at_file(path, "cannot write: folder " + parent.string() + " does not exist"));
  }
  const fs::path temporary =
      parent / ("." + path.filename().string() + ".tmp" + std::to_string(::getpid()));
  try {
    {
      std::ofstream stream(temporary, std::ios::binary | std::ios::trunc);
      if (!stream) throw InputError(at_file(path, "cannot open for writing"));
      write(stream);
      stream.flush();
      if (!stream) throw InputError(at_file(path, "write failed (disk full?)"));
    }
    std::error_code error;
    fs::rename(temporary, path, error);
    if (error) throw InputError(at_file(path, "cannot rename into place: " + error.message()));
  } catch (...) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw;
  }
}

void write_text_atomically(const fs::path& path, std::string_view text) {
  write_atomically(path, [&](std::ostream& out) { out.write(text.data(), std::ssize(text)); });
}

void ensure_directory(const fs::path& directory) {
  std::error_code error;
  if (fs::is_directory(directory, error)) return;
  if (fs::exists(directory, error)) {
    throw InputError(at_file(directory, "exists and is not a folder"));
  }
  fs::create_directories(directory, error);
  if (error) throw InputError(at_file(directory, "cannot create folder: " + error.message()));
}

}  // namespace minemap::io
