#include "minemap/io/image_sequence.hpp"

#include <gtest/gtest.h>

#include "minemap/core/error.hpp"
#include "support/test_data.hpp"
#include "test_files.hpp"

namespace minemap::io {
namespace {

namespace fs = std::filesystem;

TEST(ImageSequence, OnlySecondsWithADecimalPointAreTimeStamps) {
  EXPECT_TRUE(is_time_stamp_name("1305031102.175304"));
  EXPECT_TRUE(is_time_stamp_name("0.5"));
  for (const char* name : {"000007", "7", "left_3", "1.2.3", ".5", "5.", "1e9", "-1.5", ""}) {
    EXPECT_FALSE(is_time_stamp_name(name)) << name;
  }
}

TEST(ImageSequence, NumberedFramesAreTimedByFrameRate) {
  const fs::path dir = test::scratch_dir();
  for (const char* name : {"000010.png", "000000.png", "000001.png", "notes.txt"})
    test::write_file(dir / name, "x");
  const ImageSequence s = read_image_sequence(dir, 30.0);
  ASSERT_EQ(s.images.size(), 3u);
  EXPECT_FALSE(s.timed_by_names);
  EXPECT_EQ(s.images[2].filename(), "000010.png");
  EXPECT_DOUBLE_EQ(s.timestamps_s[1], 1.0 / 30.0);
  EXPECT_DOUBLE_EQ(s.timestamps_s[2], 2.0 / 30.0);  // the third frame, not 10 s
}

TEST(ImageSequence, TimeStampNamesAreSortedByTime) {
  const fs::path dir = test::scratch_dir();
  for (const char* name : {"10.25.png", "9.5.png", "100.0.jpg"}) test::write_file(dir / name, "x");
  const ImageSequence s = read_image_sequence(dir, 30.0);
  EXPECT_TRUE(s.timed_by_names);
  EXPECT_EQ(s.timestamps_s, (std::vector<double>{9.5, 10.25, 100.0}));
  EXPECT_EQ(s.images[0].filename(), "9.5.png");
}

TEST(ImageSequence, BadNamesAndTimeListsAreNamed) {
  const fs::path dir = test::scratch_dir();
  test::write_file(dir / "mixed" / "1.5.png", "x");
  test::write_file(dir / "mixed" / "000002.png", "x");
  test::expect_input_error([&] { (void)read_image_sequence(dir / "mixed", 30.0); },
                           {"000002.png", "not a time stamp"});
  test::write_file(dir / "two" / "a.png", "x");
  test::write_file(dir / "two" / "b.png", "x");
  test::write_file(dir / "times.txt", "# t\n5.0\n4.0\n");
  test::expect_input_error([&] { (void)read_image_sequence(dir / "two", 30.0, dir / "times.txt"); },
                           {"times.txt:3", "not after"});
  test::write_file(dir / "one.txt", "5.0\n");
  test::expect_input_error([&] { (void)read_image_sequence(dir / "two", 30.0, dir / "one.txt"); },
                           {"one.txt", "1 time stamps", "2 images"});
  test::write_file(dir / "ok.txt", "5.0 a.png\n6.0 b.png\n");
  EXPECT_EQ(read_image_sequence(dir / "two", 30.0, dir / "ok.txt").timestamps_s,
            (std::vector<double>{5.0, 6.0}));
  test::expect_input_error([&] { (void)read_image_sequence(dir / "none", 30.0); },
                           {"none", "not found"});
}

}  // namespace
}  // namespace minemap::io
