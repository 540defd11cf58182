// libFuzzer harness: feasible::load_distance_field, minemap's ESDF file. The harness repairs
// the trailing checksum so that mutations reach the decoder.
#include "fuzz_support.hpp"
#include "minemap/feasible/esdf_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::vector<unsigned char> bytes = minemap::fuzz::with_checksum(data, size);
  const auto file = minemap::fuzz::write_input(bytes.data(), bytes.size(), "input.esdf");
  return minemap::fuzz::expect_only_input_errors(
      [&] { (void)minemap::feasible::load_distance_field(file); });
}
