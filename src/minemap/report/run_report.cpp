#include "minemap/report/run_report.hpp"

#include <algorithm>
#include <ostream>
#include <sstream>

#include "minemap/io/atomic_file.hpp"
#include "minemap/report/assets.hpp"
#include "minemap/report/html.hpp"
#include "minemap/report/svg_plots.hpp"
#include "minemap/report/viewer.hpp"

namespace minemap::report {

namespace {

using html::escape;

// Registered first: any later script error lands in the visible #js-errors box and in
// body[data-status="error"], where a reader and a headless browser both see it.
constexpr const char* kErrorScript = R"js(<script>
(function () {
  var errors = [];
  window.minemapReportError = function (message) {
    errors.push(String(message));
    if (document.body) {
      document.body.dataset.status = "error";
      document.body.dataset.errors = String(errors.length);
    }
    var box = document.getElementById("js-errors");
    if (box) box.textContent = "JavaScript error on this page:\n" + errors.join("\n");
    if (window.console) console.error("minemap report: " + message);
  };
  window.addEventListener("error", function (e) {
    window.minemapReportError((e.message || "error") + " (" + (e.filename || "page") + ":" +
                              (e.lineno || 0) + ")");
  });
  window.addEventListener("unhandledrejection", function (e) {
    window.minemapReportError("unhandled rejection: " + e.reason);
  });
})();
</script>
)js";

void write_head(std::ostream& out, const RunReport& r) {
  out << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
      << "<title>" << escape(r.title) << "</title>\n<style>\n"
      << assets::report_css() << "</style>\n"
      << kErrorScript << "</head>\n<body data-status=\"loading\">\n";
  out << "<header class=\"page\"><div class=\"inner\"><h1>" << escape(r.title)
      << "</h1><div class=\"subtitle\">minemap run report &middot; one self-contained page, "
         "works offline</div></div></header>\n<main>\n";
}

void write_summary(std::ostream& out, const RunReport& r) {
  if (!r.facts.empty()) {
    out << "<section class=\"facts\">\n";
    for (const auto& [key, value] : r.facts) {
      out << "<div class=\"fact\"><div class=\"key\">" << escape(key)
          << "</div><div class=\"value\">" << escape(value) << "</div></div>\n";
    }
    out << "</section>\n";
  }
  if (!r.warnings.empty()) {
    out << "<section class=\"warnings\" role=\"alert\"><strong>" << r.warnings.size()
        << (r.warnings.size() == 1 ? " warning" : " warnings") << "</strong><ul>\n";
    for (const std::string& w : r.warnings) out << "<li>" << escape(w) << "</li>\n";
    out << "</ul></section>\n";
  }
  out << "<div id=\"js-errors\" class=\"js-errors\" role=\"alert\"></div>\n";
}

bool numeric(const std::string& cell) {
  std::size_t digits = 0;
  for (const char c : cell) {
    if (c >= '0' && c <= '9') {
      ++digits;
    } else if (std::string_view("+-.eE%x ").find(c) == std::string_view::npos) {
      return false;
    }
  }
  return digits > 0;
}

// A column whose cells all read as numbers (or are empty or a dash) is right-aligned, head
// included, so figures line up.
std::vector<bool> numeric_columns(const Table& table, std::size_t columns) {
  std::vector<bool> is_numeric(columns, !table.rows.empty());
  for (const auto& row : table.rows) {
    for (std::size_t c = 0; c < columns; ++c) {
      const std::string cell = c < row.size() ? row[c] : std::string();
      if (!cell.empty() && cell != "\u2013" && !numeric(cell)) is_numeric[c] = false;
    }
  }
  return is_numeric;
}

void write_row(std::ostream& out, const std::vector<std::string>& cells,
               const std::vector<bool>& is_numeric, const char* tag) {
  out << "<tr>";
  for (std::size_t c = 0; c < is_numeric.size(); ++c) {
    const std::string cell = c < cells.size() ? cells[c] : std::string();
    out << '<' << tag << (is_numeric[c] ? " class=\"num\">" : ">") << escape(cell) << "</" << tag
        << '>';
  }
  out << "</tr>\n";
}

void write_table(std::ostream& out, const Table& table) {
  std::size_t columns = table.header.size();
  for (const auto& row : table.rows) columns = std::max(columns, row.size());
  const std::vector<bool> is_numeric = numeric_columns(table, columns);
  out << "<h3>" << escape(table.title) << "</h3>\n<table>\n";
  if (!table.header.empty()) {
    out << "<thead>";
    write_row(out, table.header, is_numeric, "th");
    out << "</thead>\n";
  }
  out << "<tbody>\n";
  for (const auto& row : table.rows) write_row(out, row, is_numeric, "td");
  out << "</tbody>\n</table>\n";
  if (!table.note.empty()) out << "<p class=\"note\">" << escape(table.note) << "</p>\n";
}

Table timings_table(const std::vector<StageTiming>& timings) {
  Table table{"Stage timings",
              {"stage", "total (s)", "calls", "median (ms)", "p95 (ms)", "max (ms)"},
              {},
              "Wall time; per-call figures for stages run "
              "per frame or per call, \u2013 for one-off stages."};
  for (const StageTiming& t : timings) {
    const bool per_call = t.calls > 0;
    auto ms = [&](double v) { return per_call ? html::fixed(v, 2) : std::string("\u2013"); };
    table.rows.push_back({t.stage, html::fixed(t.total_s, 3),
                          per_call ? std::to_string(t.calls) : std::string("\u2013"),
                          ms(t.median_ms), ms(t.p95_ms), ms(t.max_ms)});
  }
  return table;
}

bool is_png(const std::vector<unsigned char>& bytes) {
  static constexpr unsigned char kSignature[] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  return bytes.size() > sizeof kSignature &&
         std::equal(std::begin(kSignature), std::end(kSignature), bytes.begin());
}

void write_image(std::ostream& out, const Image& image) {
  out << "<figure>\n<h3>" << escape(image.title) << "</h3>\n";
  if (is_png(image.png)) {
    out << "<img alt=\"" << escape(image.title) << "\" src=\"data:image/png;base64,"
        << html::base64(image.png) << "\">\n";
  } else {
    out << "<p class=\"warnings\">This image is missing: its bytes are not a PNG ("
        << image.png.size() << " bytes).</p>\n";
  }
  if (!image.caption.empty()) out << "<figcaption>" << escape(image.caption) << "</figcaption>\n";
  out << "</figure>\n";
}

void write_sections(std::ostream& out, const RunReport& r) {
  out << detail::viewer_section(r, detail::ViewerLimits{});
  const std::string trajectory = detail::trajectory_svg(r), ape = detail::ape_svg(r);
  if (!trajectory.empty())
    out << "<section id=\"trajectory\">\n<h2>Trajectory</h2>\n" << trajectory;
  if (!ape.empty()) out << "<h3>Position error</h3>\n" << ape;
  if (!trajectory.empty()) out << "</section>\n";
  if (!r.timings.empty()) {
    out << "<section id=\"timings\">\n<h2>Timings</h2>\n";
    write_table(out, timings_table(r.timings));
    out << "</section>\n";
  }
  if (!r.tables.empty()) {
    out << "<section id=\"tables\">\n<h2>Results</h2>\n";
    for (const Table& t : r.tables) write_table(out, t);
    out << "</section>\n";
  }
  if (!r.images.empty()) {
    out << "<section id=\"images\">\n<h2>Images</h2>\n";
    for (const Image& image : r.images) write_image(out, image);
    out << "</section>\n";
  }
}

void write_tail(std::ostream& out, const RunReport& r) {
  if (!r.run_json.is_null()) {
    out << "<section id=\"run-json\">\n<h2>run.json</h2>\n<details><summary>Show run.json"
           "</summary>\n<pre class=\"json\">"
        << escape(r.run_json.dump(2, ' ', false, nlohmann::json::error_handler_t::replace))
        << "</pre></details>\n</section>\n";
  }
  out << "<footer>Written by minemap. The 3D view uses three.js r111 (MIT licence), "
         "bundled in this page.</footer>\n</main>\n<script>\n"
      << assets::three_js() << "\n</script>\n<script>\n"
      << assets::viewer_js() << "</script>\n</body>\n</html>\n";
}

}  // namespace

void write_run_report(const std::filesystem::path& file, const RunReport& report) {
  io::write_atomically(file, [&](std::ostream& out) {
    write_head(out, report);
    write_summary(out, report);
    write_sections(out, report);
    write_tail(out, report);
  });
}

}  // namespace minemap::report
