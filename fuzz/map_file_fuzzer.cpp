// libFuzzer harness: occupancy::decode_map, the reader of minemap's .mmap files. The harness
// repairs the trailing checksum so that mutations reach the header and block decoder.
#include "fuzz_support.hpp"
#include "minemap/occupancy/map_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::vector<unsigned char> bytes = minemap::fuzz::with_checksum(data, size);
  return minemap::fuzz::expect_only_input_errors(
      [&] { (void)minemap::occupancy::decode_map(bytes, "input.mmap"); });
}
