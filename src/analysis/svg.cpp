#include "analysis/svg.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace openmaster::analysis {

namespace {
constexpr int kLeft = 64, kRight = 16, kTop = 28, kBottom = 44;

// "Nice" tick step for a range.
double tick_step(double range, int target_ticks) {
  if (range <= 0) return 1.0;
  const double raw = range / target_ticks;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double norm = raw / mag;
  const double nice = norm < 1.5 ? 1 : norm < 3 ? 2 : norm < 7 ? 5 : 10;
  return nice * mag;
}

std::string format_tick(double v, double step) {
  if (std::abs(v) < step * 1e-9) v = 0.0;
  const int decimals = step >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(step)));
  return fmt::format("{:.{}f}", v, std::min(decimals, 6));
}
}  // namespace

std::string html_escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

SvgPlot::SvgPlot(std::string title, std::string x_label, std::string y_label, int width, int height)
    : title_(std::move(title)),
      x_label_(std::move(x_label)),
      y_label_(std::move(y_label)),
      width_(width),
      height_(height) {}

SvgPlot::Line::Line(std::size_t stride)
    : stride_(stride),
      span_{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
            std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(), 0} {}

void SvgPlot::Line::add(double x, double y) {
  if (std::isfinite(x) && std::isfinite(y)) {
    span_.x_lo = std::min(span_.x_lo, x);
    span_.x_hi = std::max(span_.x_hi, x);
    span_.y_lo = std::min(span_.y_lo, y);
    span_.y_hi = std::max(span_.y_hi, y);
    ++span_.drawn;
  }
  if (next_++ % stride_ == 0) {
    x_.push_back(x);
    y_.push_back(y);
  }
}

SvgPlot::Line SvgPlot::begin_line(std::size_t samples) const {
  // At most ~2 samples per pixel column of the plot area.
  const auto columns = static_cast<std::size_t>(std::max(1, 2 * (width_ - kLeft - kRight)));
  Line l(std::max<std::size_t>(1, samples / columns));
  const std::size_t kept = samples == 0 ? 0 : (samples - 1) / l.stride_ + 1;
  l.x_.reserve(kept);
  l.y_.reserve(kept);
  return l;
}

void SvgPlot::add_series(Line samples, const std::string& color, const std::string& label,
                         bool as_points) {
  series_.push_back(
      {std::move(samples.x_), std::move(samples.y_), color, label, as_points, samples.span_});
}

void SvgPlot::line(Line line, const std::string& color, const std::string& label) {
  add_series(std::move(line), color, label, false);
}

void SvgPlot::line(const std::vector<double>& x, const std::vector<double>& y,
                   const std::string& color, const std::string& label) {
  const std::size_t n = std::min(x.size(), y.size());
  Line l = begin_line(n);
  for (std::size_t i = 0; i < n; ++i) l.add(x[i], y[i]);
  line(std::move(l), color, label);
}

void SvgPlot::points(const std::vector<double>& x, const std::vector<double>& y,
                     const std::string& color, const std::string& label) {
  Line l(1);
  const std::size_t n = std::min(x.size(), y.size());
  for (std::size_t i = 0; i < n; ++i) l.add(x[i], y[i]);
  add_series(std::move(l), color, label, true);
}
void SvgPlot::bars(const std::vector<std::string>& categories, const std::vector<double>& values,
                   const std::string& color, const std::string& label) {
  if (categories_.empty()) categories_ = categories;
  bars_.push_back({values, color, label});
}
void SvgPlot::hline(double y, const std::string& color, const std::string& label) {
  hlines_.push_back({y, color, label});
}
void SvgPlot::y_range(double lo, double hi) {
  fixed_y_ = true;
  y_lo_ = lo;
  y_hi_ = hi;
}

SvgPlot::Range SvgPlot::data_range() const {
  const double inf = std::numeric_limits<double>::infinity();
  Range r{inf, -inf, inf, -inf, 0};
  for (const auto& s : series_) {
    r.x_lo = std::min(r.x_lo, s.span.x_lo);
    r.x_hi = std::max(r.x_hi, s.span.x_hi);
    r.y_lo = std::min(r.y_lo, s.span.y_lo);
    r.y_hi = std::max(r.y_hi, s.span.y_hi);
    r.drawn += s.span.drawn;
  }
  if (!bars_.empty()) {
    r.x_lo = 0;
    r.x_hi = static_cast<double>(categories_.size());
    r.y_lo = std::min(r.y_lo, 0.0);
    for (const auto& b : bars_) {
      for (double v : b.values) {
        if (!std::isfinite(v)) continue;
        r.y_lo = std::min(r.y_lo, v);
        r.y_hi = std::max(r.y_hi, v);
        ++r.drawn;
      }
    }
  }
  for (const auto& h : hlines_) {
    r.y_lo = std::min(r.y_lo, h.y);
    r.y_hi = std::max(r.y_hi, h.y);
  }
  if (fixed_y_) {
    r.y_lo = y_lo_;
    r.y_hi = y_hi_;
  }
  if (!(r.x_hi > r.x_lo)) {
    r.x_lo = std::isfinite(r.x_lo) ? r.x_lo - 1 : 0;
    r.x_hi = r.x_lo + 2;
  }
  if (!(r.y_hi > r.y_lo)) {
    r.y_lo = std::isfinite(r.y_lo) ? r.y_lo - 1 : 0;
    r.y_hi = r.y_lo + 2;
  }
  if (!fixed_y_) {
    const double pad = 0.05 * (r.y_hi - r.y_lo);
    r.y_hi += pad;
    if (r.y_lo != 0.0) r.y_lo -= pad;
  }
  return r;
}

std::string SvgPlot::render() const {
  const Range r = data_range();
  const double x_lo = r.x_lo, x_hi = r.x_hi, y_lo = r.y_lo, y_hi = r.y_hi;
  const std::size_t drawn = r.drawn;
  const bool categorical = !bars_.empty();
  const double pw = width_ - kLeft - kRight;
  const double ph = height_ - kTop - kBottom;
  auto X = [&](double x) { return kLeft + (x - x_lo) / (x_hi - x_lo) * pw; };
  auto Y = [&](double y) { return kTop + (1.0 - (y - y_lo) / (y_hi - y_lo)) * ph; };

  std::string svg = fmt::format(
      "<svg class=\"plot\" xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" "
      "viewBox=\"0 0 {} {}\" data-drawn=\"{}\" font-family=\"sans-serif\" font-size=\"11\">\n",
      width_, height_, width_, height_, drawn);
  svg += fmt::format("<rect x=\"0\" y=\"0\" width=\"{}\" height=\"{}\" fill=\"white\"/>\n", width_,
                     height_);
  svg += fmt::format("<text x=\"{}\" y=\"16\" font-size=\"13\" font-weight=\"bold\">{}</text>\n",
                     kLeft, html_escape(title_));
  // Axes and ticks.
  svg += fmt::format(
      "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#888\"/>\n", kLeft,
      kTop, pw, ph);
  // At most kMaxTicks ticks an axis: far from zero a step below the values' resolution would not
  // advance (a nice step gives about six).
  constexpr int kMaxTicks = 1000;
  const double ys = tick_step(y_hi - y_lo, 5);
  int ticks = 0;
  for (double v = std::ceil(y_lo / ys) * ys; v <= y_hi + 1e-12 && ticks < kMaxTicks;
       v += ys, ++ticks) {
    svg += fmt::format(
        "<line x1=\"{:.1f}\" x2=\"{:.1f}\" y1=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"#eee\"/>"
        "<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"end\">{}</text>\n",
        static_cast<double>(kLeft), kLeft + pw, Y(v), Y(v), kLeft - 4.0, Y(v) + 4,
        format_tick(v, ys));
  }
  if (!categorical) {
    const double xs = tick_step(x_hi - x_lo, 6);
    ticks = 0;
    for (double v = std::ceil(x_lo / xs) * xs; v <= x_hi + 1e-12 && ticks < kMaxTicks;
         v += xs, ++ticks) {
      svg += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\">{}</text>\n", X(v),
                         kTop + ph + 14, format_tick(v, xs));
    }
  } else {
    for (std::size_t c = 0; c < categories_.size(); ++c) {
      svg += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\">{}</text>\n",
                         X(c + 0.5), kTop + ph + 14, html_escape(categories_[c]));
    }
  }
  svg += fmt::format("<text x=\"{:.1f}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n",
                     kLeft + pw / 2, height_ - 6, html_escape(x_label_));
  svg += fmt::format(
      "<text x=\"12\" y=\"{:.1f}\" text-anchor=\"middle\" transform=\"rotate(-90 12 {:.1f})\">{}"
      "</text>\n",
      kTop + ph / 2, kTop + ph / 2, html_escape(y_label_));
  // Data.
  int legend = 0;
  auto add_legend = [&](const std::string& color, const std::string& label) {
    if (label.empty()) return;
    const double lx = kLeft + pw - 150;
    const double ly = kTop + 12 + 14 * legend++;
    svg += fmt::format(
        "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"10\" height=\"10\" fill=\"{}\"/>"
        "<text x=\"{:.1f}\" y=\"{:.1f}\">{}</text>\n",
        lx, ly - 9, color, lx + 14, ly, html_escape(label));
  };
  for (const auto& s : series_) {
    const std::size_t n = std::min(s.x.size(), s.y.size());
    if (s.as_points) {
      svg += fmt::format("<g class=\"series\" fill=\"{}\">", s.color);
      for (std::size_t i = 0; i < n; ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
        svg += fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"3\"/>", X(s.x[i]), Y(s.y[i]));
      }
      svg += "</g>\n";
    } else {
      // The samples were decimated by line().
      std::string d;
      bool pen_down = false;
      for (std::size_t i = 0; i < n; ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
          pen_down = false;
          continue;
        }
        d += fmt::format("{}{:.1f},{:.1f} ", pen_down ? "L" : "M", X(s.x[i]),
                         Y(std::clamp(s.y[i], y_lo, y_hi)));
        pen_down = true;
      }
      svg += fmt::format(
          "<path class=\"series\" d=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.3\"/>\n", d,
          s.color);
    }
    add_legend(s.color, s.label);
  }
  if (categorical) {
    const double group = pw / static_cast<double>(std::max<std::size_t>(1, categories_.size()));
    const double bw = 0.8 * group / static_cast<double>(bars_.size());
    for (std::size_t b = 0; b < bars_.size(); ++b) {
      svg += fmt::format("<g class=\"series\" fill=\"{}\">", bars_[b].color);
      for (std::size_t c = 0; c < bars_[b].values.size() && c < categories_.size(); ++c) {
        const double v = bars_[b].values[c];
        if (!std::isfinite(v)) continue;
        const double x0 = kLeft + group * c + 0.1 * group + bw * b;
        const double y0 = Y(std::max(v, 0.0));
        const double y1 = Y(std::min(v, 0.0));
        svg += fmt::format("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\"/>",
                           x0, y0, bw, std::max(0.5, y1 - y0));
      }
      svg += "</g>\n";
      add_legend(bars_[b].color, bars_[b].label);
    }
  }
  for (const auto& h : hlines_) {
    svg += fmt::format(
        "<line x1=\"{}\" x2=\"{:.1f}\" y1=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"{}\" "
        "stroke-dasharray=\"5,4\"/>\n",
        kLeft, kLeft + pw, Y(h.y), Y(h.y), h.color);
    add_legend(h.color, h.label);
  }
  svg += "</svg>\n";
  return svg;
}

}  // namespace openmaster::analysis
