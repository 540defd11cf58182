// libFuzzer harness: io::read_tum_list on an rgb.txt and a depth.txt, then io::associate.
// The input holds both lists, split at the first form feed (the same list twice without one).
#include "fuzz_support.hpp"
#include "minemap/io/tum_dataset.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto [rgb_bytes, depth_bytes] = minemap::fuzz::split_lists({data, size});
  const auto rgb = minemap::fuzz::write_input(rgb_bytes.data(), rgb_bytes.size(), "rgb.txt");
  const auto depth =
      minemap::fuzz::write_input(depth_bytes.data(), depth_bytes.size(), "depth.txt");
  return minemap::fuzz::expect_only_input_errors([&] {
    const auto rgb_list = minemap::io::read_tum_list(rgb);
    const auto depth_list = minemap::io::read_tum_list(depth);
    (void)minemap::io::associate(rgb_list, depth_list, 0.02);
  });
}
