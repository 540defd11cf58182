// libFuzzer harness: io::read_pcd (ascii, binary and binary_compressed LZF PCD).
#include "fuzz_support.hpp"
#include "minemap/io/pcd.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = minemap::fuzz::write_input(data, size, "input.pcd");
  return minemap::fuzz::expect_only_input_errors([&] { (void)minemap::io::read_pcd(file); });
}
