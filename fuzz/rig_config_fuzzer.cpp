// libFuzzer harness: io::read_rig_config on camera/rig YAML and JSON. The first byte picks the
// format (even: .yaml, odd: .json); the rest is the file.
#include "fuzz_support.hpp"
#include "minemap/io/camera_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const auto file = minemap::fuzz::write_input(data + 1, size - 1,
                                               "rig" + minemap::fuzz::config_extension(data[0]));
  return minemap::fuzz::expect_only_input_errors([&] { (void)minemap::io::read_rig_config(file); });
}
