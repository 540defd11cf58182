#include "minemap/report/run_report.hpp"

#include "minemap/io/atomic_file.hpp"
namespace minemap::report {
void write_run_report(const std::filesystem::path& file, const RunReport& report) {
  io::write_text_atomically(
      file, "<html><body><pre>" + report.run_json.dump(2) + "</pre></body></html>\n");
}
}  // namespace minemap::report
