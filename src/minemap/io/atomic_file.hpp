#pragma once
// Outputs are written beside their destination, flushed to disk and renamed into place, so
// a failure or a power cut leaves the previous file or the new one, never a partial one.

#include <filesystem>
#include <functional>
#include <ostream>
#include <string_view>

namespace minemap::io {

// Calls write(stream) on a temporary file next to path (a name no other process, thread or
// writer uses), fsyncs it, renames it onto path and fsyncs the folder. On any exception the
// temporary file is removed and the exception propagates.
void write_atomically(const std::filesystem::path& path,
                      const std::function<void(std::ostream&)>& write);

void write_text_atomically(const std::filesystem::path& path, std::string_view text);

// The same for a file another library writes by name (a rosbag): write(temporary) fills the
// temporary file beside path, which is then synced and renamed onto path.
void write_file_atomically(const std::filesystem::path& path,
                           const std::function<void(const std::filesystem::path&)>& write);

// Creates the folder (and parents, each synced into its parent); throws InputError naming it
// if that fails or a non-folder is in the way.
void ensure_directory(const std::filesystem::path& directory);

}  // namespace minemap::io
