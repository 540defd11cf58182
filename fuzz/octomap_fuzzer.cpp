// libFuzzer harness: occupancy::read_octomap, the import of OctoMap .bt (binary) and .ot files.
#include "fuzz_support.hpp"
#include "minemap/occupancy/octomap_interop.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = minemap::fuzz::write_input(data, size, "input.bt");
  return minemap::fuzz::expect_only_input_errors(
      [&] { (void)minemap::occupancy::read_octomap(file); });
}
