// libFuzzer harness: io::read_ply (ASCII and binary little-endian PLY).
#include "fuzz_support.hpp"
#include "minemap/io/ply.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = minemap::fuzz::write_input(data, size, "input.ply");
  return minemap::fuzz::expect_only_input_errors([&] { (void)minemap::io::read_ply(file); });
}
