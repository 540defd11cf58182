// libFuzzer harness: sim::read_occupancy_grid, the simulator's ground-truth .mmocc file.
#include "fuzz_support.hpp"
#include "minemap/sim/occupancy_grid.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = minemap::fuzz::write_input(data, size, "input.mmocc");
  return minemap::fuzz::expect_only_input_errors(
      [&] { (void)minemap::sim::read_occupancy_grid(file); });
}
