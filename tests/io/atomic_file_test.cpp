#include "minemap/io/atomic_file.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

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

}  // namespace
}  // namespace minemap::io
