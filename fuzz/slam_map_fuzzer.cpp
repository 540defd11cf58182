// libFuzzer harness: slam::decode_slam_state, the reader of minemap's .slam map files. The
// harness repairs the payload size and the trailing CRC-32 so that mutations reach the payload
// decoder and the state checks. A state that decodes must encode and decode again.
#include <cstdlib>

#include "fuzz_support.hpp"
#include "minemap/slam/map_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<unsigned char> bytes(data, data + size);
  if (bytes.size() >= 24) {
    const std::uint64_t payload = bytes.size() - 24;
    for (int i = 0; i < 8; ++i) bytes[12 + i] = static_cast<unsigned char>(payload >> (8 * i));
    const std::uint32_t sum = minemap::slam::crc32(bytes.data(), bytes.size() - 4);
    for (int i = 0; i < 4; ++i) {
      bytes[bytes.size() - 4 + i] = static_cast<unsigned char>(sum >> (8 * i));
    }
  }
  return minemap::fuzz::expect_only_input_errors([&] {
    const minemap::slam::SlamState state = minemap::slam::decode_slam_state(bytes, "input.slam");
    try {
      (void)minemap::slam::decode_slam_state(minemap::slam::encode_slam_state(state), "again");
    } catch (const minemap::InputError&) {
      std::abort();  // what was accepted once must be accepted again
    }
  });
}
