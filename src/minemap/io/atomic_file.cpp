#include "minemap/io/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <functional>
#include <streambuf>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "minemap/core/error.hpp"

namespace minemap::io {

namespace fs = std::filesystem;

namespace {

std::string system_message(int error) { return std::generic_category().message(error); }

// An open file descriptor, closed once.
class FileDescriptor {
 public:
  explicit FileDescriptor(int fd) : fd_(fd) {}
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  ~FileDescriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  [[nodiscard]] int get() const { return fd_; }
  // Closes now and reports the error (a failed close can mean lost data on NFS).
  [[nodiscard]] int close() {
    const int result = ::close(fd_);
    fd_ = -1;
    return result == 0 ? 0 : errno;
  }

 private:
  int fd_;
};

// A buffered std::streambuf over a file descriptor; the first failed write() is kept.
class DescriptorBuffer : public std::streambuf {
 public:
  explicit DescriptorBuffer(int fd) : fd_(fd) {
    setp(buffer_.data(), buffer_.data() + buffer_.size());
  }
  [[nodiscard]] int error() const { return error_; }

 protected:
  int_type overflow(int_type c) override {
    if (!drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }
  int sync() override { return drain() ? 0 : -1; }

 private:
  bool drain() {
    const char* data = pbase();
    std::size_t left = static_cast<std::size_t>(pptr() - pbase());
    while (left > 0 && error_ == 0) {
      const ssize_t written = ::write(fd_, data, left);
      if (written < 0 && errno == EINTR) continue;
      if (written <= 0) {
        error_ = written < 0 ? errno : EIO;
        break;
      }
      data += written;
      left -= static_cast<std::size_t>(written);
    }
    setp(buffer_.data(), buffer_.data() + buffer_.size());
    return error_ == 0;
  }

  int fd_;
  int error_ = 0;
  std::array<char, 1 << 16> buffer_{};
};

// ".<name>.tmp.<pid>.<thread>.<n>": unique per process (pid), per thread and per writer
// within a thread (a process-wide counter); O_EXCL refuses any name still taken.
fs::path temporary_name(const fs::path& path) {
  static std::atomic<unsigned long long> writers{0};  // the one process-wide piece of state
  const std::size_t thread = std::hash<std::thread::id>{}(std::this_thread::get_id());
  return path.parent_path() /
         ("." + path.filename().string() + ".tmp." + std::to_string(::getpid()) + "." +
          std::to_string(thread % 1000000) + "." + std::to_string(writers.fetch_add(1)));
}

// Creates the temporary file with the permissions an ordinary new file gets (0666 & ~umask).
int create_temporary(const fs::path& path, fs::path& temporary) {
  for (int attempt = 0; attempt < 100; ++attempt) {
    temporary = temporary_name(path);
    const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) return fd;
    if (errno != EEXIST) {
      throw InputError(at_file(path, "cannot open for writing: " + system_message(errno)));
    }
  }
  throw InputError(at_file(path, "cannot open for writing: no free temporary name"));
}

// fsync of a folder makes a rename or a new entry in it durable.
void sync_directory(const fs::path& directory, const fs::path& for_file) {
  const int fd = ::open(directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) {
    throw InputError(at_file(for_file, "cannot open folder " + directory.string() +
                                           " to sync it: " + system_message(errno)));
  }
  FileDescriptor folder(fd);
  if (::fsync(folder.get()) != 0 && errno != EINVAL) {  // EINVAL: a file system without it
    throw InputError(at_file(
        for_file, "cannot sync folder " + directory.string() + ": " + system_message(errno)));
  }
}

void write_and_sync(const fs::path& path, int fd, const std::function<void(std::ostream&)>& write) {
  FileDescriptor file(fd);
  DescriptorBuffer buffer(file.get());
  std::ostream stream(&buffer);
  write(stream);
  stream.flush();
  if (buffer.error() != 0) {
    throw InputError(at_file(path, "write failed: " + system_message(buffer.error())));
  }
  if (!stream) throw InputError(at_file(path, "write failed"));
  if (::fsync(file.get()) != 0) {
    throw InputError(at_file(path, "cannot sync to disk: " + system_message(errno)));
  }
  if (const int error = file.close(); error != 0) {
    throw InputError(at_file(path, "write failed on close: " + system_message(error)));
  }
}

// The folder path is written into; InputError naming path when it is not a folder.
fs::path existing_parent(const fs::path& path) {
  const fs::path parent = path.has_parent_path() ? path.parent_path() : fs::path(".");
  if (!fs::is_directory(parent)) {
    throw InputError(
        at_file(path, "cannot write: " + parent.string() +
                          (fs::exists(parent) ? " is not a folder" : " does not exist")));
  }
  return parent;
}

// Runs finish (which writes and syncs the temporary file), renames the temporary file onto
// path and syncs the folder; on any exception the temporary file is removed.
void commit_temporary(const fs::path& temporary, const fs::path& path, const fs::path& parent,
                      const std::function<void()>& finish) {
  try {
    finish();
    std::error_code error;
    fs::rename(temporary, path, error);
    if (error) throw InputError(at_file(path, "cannot rename into place: " + error.message()));
  } catch (...) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw;
  }
  sync_directory(parent, path);
}

}  // namespace

void write_atomically(const fs::path& path, const std::function<void(std::ostream&)>& write) {
  const fs::path parent = existing_parent(path);
  fs::path temporary;
  const int fd = create_temporary(parent / path.filename(), temporary);
  commit_temporary(temporary, path, parent, [&] { write_and_sync(path, fd, write); });
}

void write_file_atomically(const fs::path& path,
                           const std::function<void(const fs::path&)>& write) {
  const fs::path parent = existing_parent(path);
  fs::path temporary;
  ::close(create_temporary(parent / path.filename(), temporary));  // reserves the name
  commit_temporary(temporary, path, parent, [&] {
    write(temporary);
    const int fd = ::open(temporary.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw InputError(at_file(path, "written file is gone: " + system_message(errno)));
    FileDescriptor file(fd);
    if (::fsync(file.get()) != 0) {
      throw InputError(at_file(path, "cannot sync to disk: " + system_message(errno)));
    }
  });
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
  // The folders that do not exist yet, outermost first, so each is synced into its parent.
  std::vector<fs::path> created;
  for (fs::path p = directory; !p.empty() && !fs::exists(p, error); p = p.parent_path()) {
    created.insert(created.begin(), p);
    if (p == p.parent_path()) break;
  }
  fs::create_directories(directory, error);
  if (error) throw InputError(at_file(directory, "cannot create folder: " + error.message()));
  for (const fs::path& p : created) {
    sync_directory(p.has_parent_path() ? p.parent_path() : fs::path("."), p);
  }
}

}  // namespace minemap::io
