#include "minemap/io/atomic_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "minemap/core/error.hpp"
#include "support/test_data.hpp"
#include "test_files.hpp"

namespace minemap::io {
namespace {

std::string read_all(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(AtomicFile, FailureKeepsThePreviousFileAndLeavesNoTemporary) {
  const auto dir = test::scratch_dir();
  write_text_atomically(dir / "out.txt", "good\n");
  EXPECT_THROW(write_atomically(dir / "out.txt",
                                [](std::ostream& out) {
                                  out << "half";
                                  throw InputError("failed midway");
                                }),
               InputError);
  EXPECT_EQ(read_all(dir / "out.txt"), "good\n");
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1u);
}

TEST(AtomicFile, MissingFolderIsNamed) {
  const auto dir = test::scratch_dir();
  test::expect_input_error([&] { write_text_atomically(dir / "no/such/out.txt", "x"); },
                           {"does not exist"});
}

std::size_t count_entries(const std::filesystem::path& dir) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir)) ++n;
  return n;
}

TEST(AtomicFile, WritersOnManyThreadsOfOneProcessNeverCollide) {
  const auto dir = test::scratch_dir();
  constexpr int kThreads = 8, kWrites = 40;
  std::set<std::string> contents;  // what each thread writes, each a different length
  for (int t = 0; t < kThreads; ++t) contents.insert(std::string(20000 + 1000 * t, 'a' + t));
  std::atomic<int> failures{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      const std::string text(20000 + 1000 * t, 'a' + t);
      for (int i = 0; i < kWrites; ++i) {
        try {
          write_text_atomically(dir / "shared.txt", text);
          write_text_atomically(dir / ("own" + std::to_string(t) + ".txt"), text);
        } catch (const std::exception&) {
          ++failures;
        }
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_EQ(contents.count(read_all(dir / "shared.txt")), 1u) << "a torn or mixed file";
  for (int t = 0; t < kThreads; ++t) {
    EXPECT_EQ(read_all(dir / ("own" + std::to_string(t) + ".txt")),
              std::string(20000 + 1000 * t, 'a' + t));
  }
  EXPECT_EQ(count_entries(dir), 1u + kThreads) << "temporary files left behind";
}

TEST(AtomicFile, AWriterKilledMidwayLeavesThePreviousFile) {
  const auto dir = test::scratch_dir();
  write_text_atomically(dir / "out.txt", "previous\n");
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {  // dies as a power cut would, halfway through the new content
    write_atomically(dir / "out.txt", [](std::ostream& out) {
      out << std::string(100000, 'x');
      out.flush();
      ::_exit(3);
    });
    ::_exit(0);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 3);
  EXPECT_EQ(read_all(dir / "out.txt"), "previous\n");
}

TEST(AtomicFile, NewFilesGetOrdinaryPermissions) {
  const auto dir = test::scratch_dir();
  write_text_atomically(dir / "out.txt", "x");
  const mode_t mask = ::umask(022);
  ::umask(mask);
  struct stat info {};
  ASSERT_EQ(::stat((dir / "out.txt").c_str(), &info), 0);
  EXPECT_EQ(info.st_mode & 0777, 0666 & ~mask);
}

// Run only under AtomicFile.FileAndFolderAreSyncedAroundTheRename, which traces it.
TEST(AtomicFile, TracedWriter) {
  const char* out = std::getenv("MINEMAP_TRACED_WRITE");
  if (!out) return;  // only the traced run writes
  write_text_atomically(out, "durable\n");
}

// The durability the rename alone does not give: the data reaches the disk before the rename
// (fsync of the file) and the rename itself does (fsync of the folder). Seen with strace.
TEST(AtomicFile, FileAndFolderAreSyncedAroundTheRename) {
  if (std::system("strace -V > /dev/null 2>&1") != 0) GTEST_SKIP() << "strace is not installed";
  const auto dir = test::scratch_dir();
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  const std::string command = "MINEMAP_TRACED_WRITE=" + (dir / "out.txt").string() +
                              " strace -f -qq -e trace=fsync,rename,renameat,renameat2 -o " +
                              (dir / "trace.log").string() + " " + self +
                              " --gtest_filter=AtomicFile.TracedWriter > /dev/null 2>&1";
  if (std::system(command.c_str()) != 0 || !std::filesystem::exists(dir / "out.txt")) {
    GTEST_SKIP() << "strace cannot trace here (ptrace not permitted?)";
  }
  std::vector<std::string> calls;  // "fsync" or "rename", in order
  std::istringstream log(read_all(dir / "trace.log"));
  for (std::string line; std::getline(log, line);) {
    if (line.find("out.txt") != std::string::npos && line.find("rename") != std::string::npos)
      calls.push_back("rename");
    else if (line.find("fsync(") != std::string::npos && line.find("= 0") != std::string::npos)
      calls.push_back("fsync");
  }
  const auto rename = std::find(calls.begin(), calls.end(), "rename");
  ASSERT_NE(rename, calls.end()) << read_all(dir / "trace.log");
  EXPECT_NE(std::find(calls.begin(), rename, "fsync"), rename) << "no fsync of the file";
  EXPECT_NE(std::find(rename, calls.end(), "fsync"), calls.end()) << "no fsync of the folder";
  EXPECT_EQ(read_all(dir / "out.txt"), "durable\n");
}

}  // namespace
}  // namespace minemap::io
