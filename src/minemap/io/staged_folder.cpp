#include "minemap/io/staged_folder.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <string>
#include <system_error>
#include <vector>

#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"

namespace minemap::io {

namespace fs = std::filesystem;

namespace {

fs::path staging_name(const fs::path& destination) {
  static std::atomic<unsigned long long> folders{0};  // unique per writer within the process
  const fs::path parent = destination.has_parent_path() ? destination.parent_path() : ".";
  return parent / ("." + destination.filename().string() + ".partial." +
                   std::to_string(::getpid()) + "." + std::to_string(folders.fetch_add(1)));
}

// A rename is durable once the folder that holds it is synced (the files were synced when
// written, write_atomically).
void sync_folder(const fs::path& folder) {
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw InputError(at_file(folder, "cannot open to sync"));
  const int result = ::fsync(fd);
  const int error = errno;
  ::close(fd);
  if (result != 0 && error != EINVAL) throw InputError(at_file(folder, "cannot sync"));
}

void move_into_place(const fs::path& from, const fs::path& to) {
  std::error_code error;
  fs::rename(from, to, error);
  if (error) throw InputError(at_file(to, "cannot move into place: " + error.message()));
}

}  // namespace

StagedFolder::StagedFolder(fs::path destination) : destination_(std::move(destination)) {
  if (destination_.filename().empty()) destination_ = destination_.parent_path();
  if (fs::exists(destination_) && !fs::is_directory(destination_)) {
    throw InputError(at_file(destination_, "exists and is not a folder"));
  }
  staging_ = staging_name(destination_);
  ensure_directory(staging_);
}

StagedFolder::~StagedFolder() {
  if (committed_) return;
  std::error_code ignored;
  fs::remove_all(staging_, ignored);
}

void StagedFolder::commit() {
  if (!fs::exists(destination_)) {
    move_into_place(staging_, destination_);
  } else {
    std::vector<fs::path> files;
    for (const fs::directory_entry& e : fs::recursive_directory_iterator(staging_)) {
      if (!e.is_directory()) files.push_back(e.path());
    }
    for (const fs::path& file : files) {
      const fs::path target = destination_ / fs::relative(file, staging_);
      ensure_directory(target.parent_path());
      move_into_place(file, target);
    }
    std::error_code ignored;
    fs::remove_all(staging_, ignored);
  }
  committed_ = true;
  sync_folder(destination_.has_parent_path() ? destination_.parent_path() : ".");
  sync_folder(destination_);
  for (const fs::directory_entry& e : fs::recursive_directory_iterator(destination_)) {
    if (e.is_directory()) sync_folder(e.path());
  }
}

}  // namespace minemap::io
