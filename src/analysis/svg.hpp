#pragma once
// Minimal SVG plotting for self-contained HTML reports: line, scatter, bar and step (CDF) plots
// with automatic axes. Output is plain SVG text (no scripts), so a report opens offline.

#include <string>
#include <vector>

namespace openmaster::analysis {

class SvgPlot {
 public:
  SvgPlot(std::string title, std::string x_label, std::string y_label, int width = 640,
          int height = 300);

  // The axes' span over every finite value drawn (padded; the fixed y range where set).
  struct Range {
    double x_lo, x_hi, y_lo, y_hi;
    std::size_t drawn;  // values drawn
  };
  // A line's samples, given one by one: it keeps only the ones it draws (about two per pixel
  // column of the plot it was begun for) and the span and count of every finite one, so a plot of
  // a long trace holds kilobytes, not the trace.
  class Line {
   public:
    void add(double x, double y);

   private:
    friend class SvgPlot;
    explicit Line(std::size_t stride);
    std::size_t stride_, next_ = 0;
    std::vector<double> x_, y_;
    Range span_;
  };
  // A line of `samples` samples, for this plot's width.
  [[nodiscard]] Line begin_line(std::size_t samples) const;
  void line(Line line, const std::string& color, const std::string& label);
  // The same from whole series (the first min(x.size(), y.size()) samples).
  void line(const std::vector<double>& x, const std::vector<double>& y, const std::string& color,
            const std::string& label);
  void points(const std::vector<double>& x, const std::vector<double>& y, const std::string& color,
              const std::string& label);
  // Categorical bars: one group per category, one bar per series.
  void bars(const std::vector<std::string>& categories, const std::vector<double>& values,
            const std::string& color, const std::string& label);
  // Horizontal reference line (e.g. a threshold).
  void hline(double y, const std::string& color, const std::string& label);
  // Fixes the y range (otherwise automatic).
  void y_range(double lo, double hi);

  [[nodiscard]] std::string render() const;
  [[nodiscard]] bool empty() const { return series_.empty() && bars_.empty(); }

 private:
  struct Series {
    std::vector<double> x, y;  // the samples drawn (a line: every stride-th of the input)
    std::string color, label;
    bool as_points = false;
    Range span;  // over every finite sample of the input (unpadded)
  };
  struct BarSeries {
    std::vector<double> values;
    std::string color, label;
  };
  struct HLine {
    double y;
    std::string color, label;
  };
  void add_series(Line samples, const std::string& color, const std::string& label, bool as_points);
  [[nodiscard]] Range data_range() const;
  std::string title_, x_label_, y_label_;
  int width_, height_;
  std::vector<Series> series_;
  std::vector<std::string> categories_;
  std::vector<BarSeries> bars_;
  std::vector<HLine> hlines_;
  bool fixed_y_ = false;
  double y_lo_ = 0, y_hi_ = 1;
};

// Escapes text for HTML/SVG.
std::string html_escape(const std::string& text);

}  // namespace openmaster::analysis
