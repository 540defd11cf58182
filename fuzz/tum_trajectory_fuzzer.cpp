// libFuzzer harness: io::read_tum_trajectory (TUM "t tx ty tz qx qy qz qw" lines).
#include "fuzz_support.hpp"
#include "minemap/io/trajectory_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = minemap::fuzz::write_input(data, size, "trajectory.txt");
  return minemap::fuzz::expect_only_input_errors(
      [&] { (void)minemap::io::read_tum_trajectory(file); });
}
