#include "minemap/report/figure.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/image_io.hpp"

namespace minemap::report {

namespace {

constexpr double kPanelWidth = 560, kPanelHeight = 440;
constexpr double kLeft = 70, kRight = 20, kTop = 40, kBottom = 55;

// Primitives in pixel coordinates, shared by both back ends.
struct Line {
  std::vector<Eigen::Vector2d> points;
  Rgb8 color;
  double width;
  bool dashed;
};
struct Text {
  Eigen::Vector2d at;
  std::string text;
  double size;
  int anchor;  // -1 start, 0 middle, 1 end
  bool vertical;
};
struct Drawing {
  double width = 0, height = 0;
  std::vector<Line> lines;
  std::vector<Text> texts;
};

// 1-2-5 tick spacing giving about `count` ticks over [low, high].
double tick_step(double low, double high, int count) {
  const double raw = (high - low) / count;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (raw <= m * magnitude) return m * magnitude;
  }
  return 10.0 * magnitude;
}

std::string format_tick(double value, double step) {
  char buffer[32];
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step))));
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals,
                std::abs(value) < step * 1e-6 ? 0.0 : value);
  return buffer;
}

void layout_panel(const Panel& panel, double x0, Drawing& d) {
  Eigen::Vector2d low(INFINITY, INFINITY), high(-INFINITY, -INFINITY);
  for (const Series& s : panel.series) {
    for (const Eigen::Vector2d& p : s.points) {
      low = low.cwiseMin(p);
      high = high.cwiseMax(p);
    }
  }
  if (!std::isfinite(low.x())) low = Eigen::Vector2d(0, 0), high = Eigen::Vector2d(1, 1);
  for (int k = 0; k < 2; ++k) {
    const double pad = std::max(1e-9, (high[k] - low[k]) * 0.05);
    low[k] -= pad;
    high[k] += pad;
  }
  const double plot_w = kPanelWidth - kLeft - kRight, plot_h = kPanelHeight - kTop - kBottom;
  Eigen::Vector2d scale(plot_w / (high.x() - low.x()), plot_h / (high.y() - low.y()));
  if (panel.equal_aspect) {
    const double s = std::min(scale.x(), scale.y());
    const Eigen::Vector2d centre = 0.5 * (low + high);
    scale = Eigen::Vector2d(s, s);
    low = centre - Eigen::Vector2d(plot_w, plot_h) / (2 * s);
    high = centre + Eigen::Vector2d(plot_w, plot_h) / (2 * s);
  }
  auto to_pixel = [&](const Eigen::Vector2d& p) {
    return Eigen::Vector2d(x0 + kLeft + (p.x() - low.x()) * scale.x(),
                           kTop + plot_h - (p.y() - low.y()) * scale.y());
  };
  const Rgb8 black{0, 0, 0}, grey{200, 200, 200};
  const double left = x0 + kLeft, right = x0 + kLeft + plot_w, top = kTop, bottom = kTop + plot_h;
  for (int axis = 0; axis < 2; ++axis) {
    const double step = tick_step(low[axis], high[axis], 6);
    for (double t = std::ceil(low[axis] / step) * step; t <= high[axis]; t += step) {
      const Eigen::Vector2d p =
          to_pixel(axis == 0 ? Eigen::Vector2d(t, low.y()) : Eigen::Vector2d(low.x(), t));
      if (axis == 0) {
        d.lines.push_back({{{p.x(), top}, {p.x(), bottom}}, grey, 1, false});
        d.texts.push_back({{p.x(), bottom + 16}, format_tick(t, step), 11, 0, false});
      } else {
        d.lines.push_back({{{left, p.y()}, {right, p.y()}}, grey, 1, false});
        d.texts.push_back({{left - 6, p.y() + 4}, format_tick(t, step), 11, 1, false});
      }
    }
  }
  d.lines.push_back(
      {{{left, top}, {right, top}, {right, bottom}, {left, bottom}, {left, top}}, black, 1, false});
  d.texts.push_back({{0.5 * (left + right), 24}, panel.title, 14, 0, false});
  d.texts.push_back({{0.5 * (left + right), bottom + 38}, panel.x_label, 12, 0, false});
  d.texts.push_back({{x0 + 16, 0.5 * (top + bottom)}, panel.y_label, 12, 0, true});
  double legend_y = top + 16;
  for (const Series& s : panel.series) {
    Line line{{}, s.color, 1.6, s.dashed};
    for (const Eigen::Vector2d& p : s.points) line.points.push_back(to_pixel(p));
    d.lines.push_back(std::move(line));
    d.lines.push_back(
        {{{right - 130, legend_y - 4}, {right - 105, legend_y - 4}}, s.color, 2, s.dashed});
    d.texts.push_back({{right - 100, legend_y}, s.label, 11, -1, false});
    legend_y += 16;
  }
}

std::string hex(const Rgb8& c) {
  char buffer[8];
  std::snprintf(buffer, sizeof buffer, "#%02x%02x%02x", c.r, c.g, c.b);
  return buffer;
}

std::string escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '&')
      out += "&amp;";
    else
      out += c;
  }
  return out;
}

std::string to_svg(const Drawing& d) {
  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << d.width << "\" height=\""
      << d.height << "\" viewBox=\"0 0 " << d.width << ' ' << d.height
      << "\" font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  for (const Line& l : d.lines) {
    svg << "<polyline fill=\"none\" stroke=\"" << hex(l.color) << "\" stroke-width=\"" << l.width
        << "\"" << (l.dashed ? " stroke-dasharray=\"6,4\"" : "") << " points=\"";
    for (const Eigen::Vector2d& p : l.points) svg << p.x() << ',' << p.y() << ' ';
    svg << "\"/>\n";
  }
  for (const Text& t : d.texts) {
    const char* anchor = t.anchor < 0 ? "start" : t.anchor == 0 ? "middle" : "end";
    svg << "<text x=\"" << t.at.x() << "\" y=\"" << t.at.y() << "\" font-size=\"" << t.size
        << "\" text-anchor=\"" << anchor << "\"";
    if (t.vertical) svg << " transform=\"rotate(-90 " << t.at.x() << ' ' << t.at.y() << ")\"";
    svg << ">" << escape(t.text) << "</text>\n";
  }
  svg << "</svg>\n";
  return svg.str();
}

cv::Mat to_raster(const Drawing& d) {
  cv::Mat image(static_cast<int>(d.height), static_cast<int>(d.width), CV_8UC3,
                cv::Scalar(255, 255, 255));
  for (const Line& l : d.lines) {
    std::vector<cv::Point> points;
    for (const Eigen::Vector2d& p : l.points)
      points.emplace_back(static_cast<int>(p.x()), static_cast<int>(p.y()));
    const cv::Scalar color(l.color.b, l.color.g, l.color.r);
    const int width = std::max(1, static_cast<int>(std::lround(l.width)));
    if (!l.dashed) {
      cv::polylines(image, points, false, color, width, cv::LINE_AA);
      continue;
    }
    for (std::size_t i = 0; i + 1 < points.size(); i += 2) {
      cv::line(image, points[i], points[i + 1], color, width, cv::LINE_AA);
    }
  }
  for (const Text& t : d.texts) {
    const double font_scale = t.size / 28.0;
    int baseline = 0;
    const cv::Size size =
        cv::getTextSize(t.text, cv::FONT_HERSHEY_SIMPLEX, font_scale, 1, &baseline);
    if (t.vertical) {
      cv::Mat strip(size.height + baseline + 2, size.width + 2, CV_8UC3, cv::Scalar(255, 255, 255));
      cv::putText(strip, t.text, {1, size.height}, cv::FONT_HERSHEY_SIMPLEX, font_scale,
                  cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      cv::rotate(strip, strip, cv::ROTATE_90_COUNTERCLOCKWISE);
      const int x =
          std::clamp(static_cast<int>(t.at.x()) - strip.cols / 2, 0, image.cols - strip.cols);
      const int y =
          std::clamp(static_cast<int>(t.at.y()) - strip.rows / 2, 0, image.rows - strip.rows);
      strip.copyTo(image(cv::Rect(x, y, strip.cols, strip.rows)));
      continue;
    }
    const double shift = t.anchor < 0 ? 0 : t.anchor == 0 ? size.width / 2.0 : size.width;
    cv::putText(image, t.text, {static_cast<int>(t.at.x() - shift), static_cast<int>(t.at.y())},
                cv::FONT_HERSHEY_SIMPLEX, font_scale, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  return image;
}

Drawing layout(const std::vector<Panel>& panels) {
  Drawing drawing;
  drawing.width = kPanelWidth * static_cast<double>(std::max<std::size_t>(1, panels.size()));
  drawing.height = kPanelHeight;
  for (std::size_t i = 0; i < panels.size(); ++i) {
    layout_panel(panels[i], kPanelWidth * static_cast<double>(i), drawing);
  }
  return drawing;
}

}  // namespace

std::string figure_svg(const std::vector<Panel>& panels) { return to_svg(layout(panels)); }

void write_figure(const std::filesystem::path& file, const std::vector<Panel>& panels) {
  const Drawing drawing = layout(panels);
  const std::string extension = file.extension().string();
  if (extension == ".svg") {
    io::write_text_atomically(file, to_svg(drawing));
  } else if (extension == ".png") {
    io::write_image(file, to_raster(drawing));
  } else {
    throw InputError(at_file(file, "plot must end in .svg or .png"));
  }
}

}  // namespace minemap::report
