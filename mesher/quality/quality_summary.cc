#include "mesher/quality/quality_summary.h"

#include "mesher/core/parallel.h"
#include "mesher/output/atomic_file.h"
#include "mesher/quality/order_statistics.h"
#include "mesher/report/json_text.h"

#include "mesher/quality/tet_quality.h"
#include "mesher/quality/triangle_quality.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <limits>
#include <locale>
#include <sstream>

namespace labelmesh {

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

std::size_t bin_of(const double x, const double lo, const double hi, const std::size_t n_bins) {
  const double t = (x - lo) / (hi - lo) * n_bins;
  return std::min(static_cast<std::size_t>(std::max(t, 0.)), n_bins - 1);
}

// Collects one figure over all cells. min/max/mean/thresholds/fixed-range histogram come from the
// exact doubles; the percentiles (and a data-range histogram) come from a float copy, which
// halves the memory for 20M cells and is far more precise than any quality figure needs.
//
// On many threads: the cells are cut into blocks of a fixed size, each block sums into its own
// Partial and writes its cells' floats at their indices, and the partials are merged in block
// order, so the figures are the same on any number of threads.
class FigureAccumulator {
public:
  // The exact part over some cells.
  struct Partial {
    double min = std::numeric_limits<double>::infinity();
    double max = -std::numeric_limits<double>::infinity();
    double sum = 0., compensation = 0.;
    std::vector<std::size_t> below, above, counts;
    std::size_t underflow = 0, overflow = 0;
  };

  FigureAccumulator(std::string name, FigureSpec spec, const std::size_t n_cells)
      : spec_(std::move(spec)) {
    summary_.name = std::move(name);
    for (const double t : spec_.below)
      summary_.below.emplace_back(t, 0);
    for (const double t : spec_.above)
      summary_.above.emplace_back(t, 0);
    summary_.histogram.lo = spec_.lo;
    summary_.histogram.hi = spec_.hi;
    summary_.histogram.counts.assign(std::max(spec_.n_bins, 1u), 0);
    values_.resize(n_cells);
    total_ = partial();
  }

  Partial partial() const {
    Partial p;
    p.below.assign(spec_.below.size(), 0);
    p.above.assign(spec_.above.size(), 0);
    p.counts.assign(summary_.histogram.counts.size(), 0);
    return p;
  }

  // The figure of cell i.
  void set(Partial& p, const std::size_t i, double x) const {
    // A NaN would break the ordering the percentiles rely on; only absurd input makes one.
    if (std::isnan(x))
      x = std::numeric_limits<double>::infinity();
    values_[i] = static_cast<float>(x);
    p.min = std::min(p.min, x);
    p.max = std::max(p.max, x);
    add_compensated(p, x);
    for (std::size_t k = 0; k < spec_.below.size(); ++k)
      p.below[k] += x < spec_.below[k];
    for (std::size_t k = 0; k < spec_.above.size(); ++k)
      p.above[k] += x > spec_.above[k];
    if (fixed_range())
      add_to_histogram(p, summary_.histogram.lo, summary_.histogram.hi, x);
  }

  void merge(const Partial& p) {
    total_.min = std::min(total_.min, p.min);
    total_.max = std::max(total_.max, p.max);
    total_.compensation += p.compensation;
    add_compensated(total_, p.sum);
    for (std::size_t k = 0; k < p.below.size(); ++k)
      total_.below[k] += p.below[k];
    for (std::size_t k = 0; k < p.above.size(); ++k)
      total_.above[k] += p.above[k];
    merge_histogram(p);
  }

  // The percentiles and a data-range histogram, on `threads` threads; the same on any number.
  FigureSummary finish(const unsigned int threads) {
    FigureSummary& s = summary_;
    s.count = values_.size();
    if (s.count == 0) {
      s.min = s.max = s.mean = s.p01 = s.p99 = nan;
      return std::move(s);
    }
    s.min = total_.min;
    s.max = total_.max;
    for (std::size_t k = 0; k < s.below.size(); ++k)
      s.below[k].second = total_.below[k];
    for (std::size_t k = 0; k < s.above.size(); ++k)
      s.above[k].second = total_.above[k];
    s.mean = (total_.sum + total_.compensation) / s.count;
    if (!fixed_range()) {
      s.histogram.lo = s.min;
      s.histogram.hi = s.max;
      if (!std::isfinite(s.min) || !std::isfinite(s.max)) {
        // Bin the finite values over their own range; the infinite ones go to under/overflow.
        s.histogram.lo = std::numeric_limits<double>::infinity();
        s.histogram.hi = -s.histogram.lo;
        for (const float x : values_)
          if (std::isfinite(x)) {
            s.histogram.lo = std::min<double>(s.histogram.lo, x);
            s.histogram.hi = std::max<double>(s.histogram.hi, x);
          }
        if (!(s.histogram.lo <= s.histogram.hi))
          s.histogram.lo = s.histogram.hi = 0.;
      }
      // Counts are integers: per-thread partials add up to the same on any number of threads.
      std::vector<Partial> bins(std::max(1u, threads), partial());
      parallel_for_chunks(
          values_.size(), threads,
          [&](const std::size_t begin, const std::size_t end, const unsigned int t) {
            for (std::size_t i = begin; i < end; ++i)
              add_to_histogram(bins[t], s.histogram.lo, s.histogram.hi, values_[i]);
          });
      for (const Partial& p : bins)
        merge_histogram(p);
    }
    s.histogram.counts = total_.counts;
    s.histogram.underflow = total_.underflow;
    s.histogram.overflow = total_.overflow;
    const std::array<double, 2> p = percentiles({0.01, 0.99}, threads);
    s.p01 = p[0];
    s.p99 = p[1];
    // The float copy must not report values outside the exact range.
    s.p01 = std::clamp(s.p01, s.min, s.max);
    s.p99 = std::clamp(s.p99, s.min, s.max);
    values_ = std::vector<float>();
    return std::move(s);
  }

private:
  bool fixed_range() const { return spec_.lo < spec_.hi; }

  // Neumaier's compensated sum: the mean of 20M volumes stays exact to round-off.
  static void add_compensated(Partial& p, const double x) {
    const double t = p.sum + x;
    if (std::isfinite(t))
      p.compensation += std::abs(p.sum) >= std::abs(x) ? (p.sum - t) + x : (x - t) + p.sum;
    p.sum = t;
  }

  void add_to_histogram(Partial& p, const double lo, const double hi, const double x) const {
    if (fixed_range() && !(x >= lo))
      ++p.underflow;
    else if (fixed_range() && !(x <= hi))
      ++p.overflow;
    else if (!std::isfinite(x))
      ++(x < 0 ? p.underflow : p.overflow);
    else if (hi > lo)
      ++p.counts[bin_of(x, lo, hi, p.counts.size())];
    else
      ++p.counts[0]; // all values equal
  }

  void merge_histogram(const Partial& p) {
    for (std::size_t k = 0; k < p.counts.size(); ++k)
      total_.counts[k] += p.counts[k];
    total_.underflow += p.underflow;
    total_.overflow += p.overflow;
  }

  // Linear between the order statistics around p (n - 1), like numpy's default; radix selection
  // finds them for both p in two passes over the floats, without reordering them.
  std::array<double, 2> percentiles(const std::array<double, 2>& p,
                                    const unsigned int threads) const {
    std::array<double, 2> position;
    std::vector<std::size_t> k(2);
    for (int j = 0; j < 2; ++j) {
      position[j] = p[j] * (values_.size() - 1);
      k[j] = static_cast<std::size_t>(position[j]);
    }
    const auto around = order_statistics(
        values_.size(), k, [](std::size_t) { return true; },
        [&](const std::size_t i) { return values_[i]; }, threads);
    std::array<double, 2> result;
    for (int j = 0; j < 2; ++j) {
      const auto [lo, hi] = around[j];
      const double fraction = position[j] - k[j];
      result[j] = fraction == 0. ? lo : lo + fraction * (double(hi) - double(lo));
    }
    return result;
  }

  FigureSpec spec_;
  FigureSummary summary_;
  mutable std::vector<float> values_; // set() writes distinct indices from many threads
  Partial total_;
};

// Calls figures(c, partials) for every cell on `threads` threads, partials being one block's
// Partial per accumulator, and merges the blocks in order.
template <typename Figures>
void accumulate_blocks(const std::size_t n, const unsigned int threads,
                       const std::vector<FigureAccumulator*>& accumulators, std::size_t& n_inverted,
                       const Figures& figures) {
  constexpr std::size_t block = 1 << 16;
  const std::size_t n_blocks = number_of_blocks(n, block);
  std::vector<std::vector<FigureAccumulator::Partial>> partials(n_blocks);
  std::vector<std::size_t> inverted(n_blocks, 0);
  parallel_for_blocks(
      n, block, threads,
      [&](const std::size_t b, const std::size_t begin, const std::size_t end, unsigned int) {
        for (const auto* a : accumulators)
          partials[b].push_back(a->partial());
        for (std::size_t c = begin; c < end; ++c)
          inverted[b] += !figures(c, partials[b]);
      });
  for (std::size_t b = 0; b < n_blocks; ++b) {
    for (std::size_t k = 0; k < accumulators.size(); ++k)
      accumulators[k]->merge(partials[b][k]);
    n_inverted += inverted[b];
  }
}

// The figures' percentiles and histograms, one figure after the other on all threads (seven
// figures would keep two threads unevenly busy).
void finish_all(const std::vector<FigureAccumulator*>& accumulators, const unsigned int threads,
                QualitySummary& s) {
  s.figures.resize(accumulators.size());
  for (std::size_t k = 0; k < accumulators.size(); ++k)
    s.figures[k] = accumulators[k]->finish(threads);
}

FigureSpec ratio_spec() {
  return {{0.1, 0.2, 0.3}, {}, 0., 1., 20};
}
FigureSpec edge_ratio_spec() {
  return {{}, {3., 5., 10.}, 1., 5., 20};
}
FigureSpec size_spec() {
  return {{0.}, {}, 0., 0., 20};
}
FigureSpec angle_spec(std::vector<double> below, std::vector<double> above) {
  return {std::move(below), std::move(above), 0., 180., 18};
}

// Numbers for JSON and SVG: locale-independent, round-trippable enough, null if not finite.
std::string number(double x) {
  return json_number(x);
}

std::string svg_number(const double x) {
  std::ostringstream out;
  out.imbue(std::locale::classic());
  out.precision(6);
  out << x;
  return out.str();
}

} // namespace

const FigureSummary& QualitySummary::figure(const std::string& name) const {
  for (const FigureSummary& f : figures)
    if (f.name == name)
      return f;
  throw Error("quality summary has no figure '" + name + "'");
}

FigureSummary summarize_values(const std::string& name, const std::vector<double>& values,
                               const FigureSpec& spec) {
  FigureAccumulator acc(name, spec, values.size());
  auto p = acc.partial();
  for (std::size_t i = 0; i < values.size(); ++i)
    acc.set(p, i, values[i]);
  acc.merge(p);
  return acc.finish(1);
}

namespace {

QualitySummary summarize_tets(const SimplexMesh<3>& mesh, const unsigned int threads) {
  const std::size_t n = mesh.n_cells();
  QualitySummary s;
  s.dim = 3;
  s.n_cells = n;
  FigureAccumulator volume("volume", size_spec(), n), liu_joe("liu_joe", ratio_spec(), n),
      edge_ratio("edge_ratio", edge_ratio_spec(), n),
      min_dihedral("min_dihedral", angle_spec({5., 10., 15., 20.}, {}), n),
      max_dihedral("max_dihedral", angle_spec({}, {150., 160., 170.}), n),
      scaled_jacobian("scaled_jacobian", ratio_spec(), n),
      edge_length("edge_length", size_spec(), n); // the element sizes of an adaptive mesh
  const std::vector<FigureAccumulator*> figures = {
      &volume, &liu_joe, &edge_ratio, &min_dihedral, &max_dihedral, &scaled_jacobian, &edge_length};
  accumulate_blocks(n, threads, figures, s.n_inverted, [&](const std::size_t i, auto& p) {
    const auto& c = mesh.cells[i];
    const TetQuality q = tet_quality(mesh.vertices[c[0]], mesh.vertices[c[1]], mesh.vertices[c[2]],
                                     mesh.vertices[c[3]]);
    double edges = 0;
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b)
        edges += (mesh.vertices[c[a]] - mesh.vertices[c[b]]).norm();
    volume.set(p[0], i, q.volume);
    liu_joe.set(p[1], i, q.liu_joe);
    edge_ratio.set(p[2], i, q.edge_ratio);
    min_dihedral.set(p[3], i, q.min_dihedral);
    max_dihedral.set(p[4], i, q.max_dihedral);
    scaled_jacobian.set(p[5], i, q.scaled_jacobian);
    edge_length.set(p[6], i, edges / 6);
    return q.volume > 0.;
  });
  finish_all(figures, threads, s);
  return s;
}

QualitySummary summarize_triangles(const SimplexMesh<2>& mesh, const unsigned int threads) {
  const std::size_t n = mesh.n_cells();
  QualitySummary s;
  s.dim = 2;
  s.n_cells = n;
  FigureAccumulator area("area", size_spec(), n), mean_ratio("mean_ratio", ratio_spec(), n),
      edge_ratio("edge_ratio", edge_ratio_spec(), n),
      min_angle("min_angle", angle_spec({10., 20., 30.}, {}), n),
      max_angle("max_angle", angle_spec({}, {120., 150., 170.}), n),
      edge_length("edge_length", size_spec(), n);
  const std::vector<FigureAccumulator*> figures = {&area,      &mean_ratio, &edge_ratio,
                                                   &min_angle, &max_angle,  &edge_length};
  accumulate_blocks(n, threads, figures, s.n_inverted, [&](const std::size_t i, auto& p) {
    const auto& c = mesh.cells[i];
    const TriangleQuality q =
        triangle_quality(mesh.vertices[c[0]], mesh.vertices[c[1]], mesh.vertices[c[2]]);
    area.set(p[0], i, q.area);
    mean_ratio.set(p[1], i, q.mean_ratio);
    edge_ratio.set(p[2], i, q.edge_ratio);
    min_angle.set(p[3], i, q.min_angle);
    max_angle.set(p[4], i, q.max_angle);
    edge_length.set(p[5], i,
                    ((mesh.vertices[c[0]] - mesh.vertices[c[1]]).norm() +
                     (mesh.vertices[c[1]] - mesh.vertices[c[2]]).norm() +
                     (mesh.vertices[c[2]] - mesh.vertices[c[0]]).norm()) /
                        3);
    return q.area > 0.;
  });
  finish_all(figures, threads, s);
  return s;
}

} // namespace

template <int dim>
QualitySummary summarize_quality(const SimplexMesh<dim>& mesh, const unsigned int threads) {
  if constexpr (dim == 3)
    return summarize_tets(mesh, std::max(1u, threads));
  else
    return summarize_triangles(mesh, std::max(1u, threads));
}

template QualitySummary summarize_quality(const SimplexMesh<2>&, unsigned int);
template QualitySummary summarize_quality(const SimplexMesh<3>&, unsigned int);

std::string to_json(const QualitySummary& summary) {
  std::ostringstream out;
  out << "{\n  \"dim\": " << summary.dim << ",\n  \"n_cells\": " << summary.n_cells
      << ",\n  \"n_inverted\": " << summary.n_inverted << ",\n  \"figures\": {";
  const auto thresholds = [&](const std::vector<std::pair<double, std::size_t>>& list) {
    out << '{';
    for (std::size_t i = 0; i < list.size(); ++i)
      out << (i ? ", " : "") << '"' << number(list[i].first) << "\": " << list[i].second;
    out << '}';
  };
  for (std::size_t i = 0; i < summary.figures.size(); ++i) {
    const FigureSummary& f = summary.figures[i];
    const Histogram& h = f.histogram;
    out << (i ? "," : "") << "\n    \"" << f.name << "\": {\n      \"count\": " << f.count
        << ", \"min\": " << number(f.min) << ", \"max\": " << number(f.max)
        << ", \"mean\": " << number(f.mean) << ", \"p01\": " << number(f.p01)
        << ", \"p99\": " << number(f.p99) << ",\n      \"below\": ";
    thresholds(f.below);
    out << ", \"above\": ";
    thresholds(f.above);
    out << ",\n      \"histogram\": {\"lo\": " << number(h.lo) << ", \"hi\": " << number(h.hi)
        << ", \"bin_width\": " << number(h.bin_width()) << ", \"underflow\": " << h.underflow
        << ", \"overflow\": " << h.overflow << ", \"counts\": [";
    for (std::size_t b = 0; b < h.counts.size(); ++b)
      out << (b ? ", " : "") << h.counts[b];
    out << "]}\n    }";
  }
  out << "\n  }\n}\n";
  return out.str();
}

namespace {

// One histogram panel with its top-left corner at (x0, y0).
void svg_panel(std::ostream& out, const FigureSummary& f, const std::string& title, const double x0,
               const double y0) {
  const double w = 460., h = 260., left = 60., top = 40., plot_w = w - left - 20.,
               plot_h = h - top - 50.;
  const Histogram& hist = f.histogram;
  const std::size_t max_count =
      hist.counts.empty() ? 0 : *std::max_element(hist.counts.begin(), hist.counts.end());
  const double log_max = std::log10(max_count + 1.);
  const auto bar_height = [&](const std::size_t n) {
    return log_max > 0. ? plot_h * std::log10(n + 1.) / log_max : 0.;
  };
  const double px = x0 + left, py = y0 + top; // plot origin: top-left of the plot area

  out << "<text x=\"" << svg_number(x0 + w / 2) << "\" y=\"" << svg_number(y0 + 20)
      << "\" text-anchor=\"middle\" font-size=\"14\">" << title << "</text>\n";
  // Bars.
  const std::size_t n_bins = hist.counts.size();
  for (std::size_t b = 0; b < n_bins; ++b) {
    const double bw = plot_w / n_bins, bh = bar_height(hist.counts[b]);
    out << "<rect x=\"" << svg_number(px + b * bw + 1) << "\" y=\"" << svg_number(py + plot_h - bh)
        << "\" width=\"" << svg_number(std::max(bw - 2, 1.)) << "\" height=\"" << svg_number(bh)
        << "\" fill=\"#4a7ab5\"><title>[" << svg_number(hist.lo + b * hist.bin_width()) << ", "
        << svg_number(hist.lo + (b + 1) * hist.bin_width()) << "): " << hist.counts[b]
        << "</title></rect>\n";
  }
  // Axes, decade ticks on the count axis, a few ticks on the value axis.
  out << "<path d=\"M" << svg_number(px) << ' ' << svg_number(py) << " V" << svg_number(py + plot_h)
      << " H" << svg_number(px + plot_w) << "\" fill=\"none\" stroke=\"black\"/>\n";
  for (double decade = 1.; decade <= max_count; decade *= 10.) {
    const double y = py + plot_h - bar_height(static_cast<std::size_t>(decade));
    out << "<line x1=\"" << svg_number(px - 4) << "\" y1=\"" << svg_number(y) << "\" x2=\""
        << svg_number(px) << "\" y2=\"" << svg_number(y) << "\" stroke=\"black\"/>"
        << "<text x=\"" << svg_number(px - 6) << "\" y=\"" << svg_number(y + 4)
        << "\" text-anchor=\"end\" font-size=\"10\">" << svg_number(decade) << "</text>\n";
  }
  const std::size_t tick_every = n_bins > 10 ? (n_bins % 4 == 0 ? 4 : 3) : 1;
  for (std::size_t b = 0; b <= n_bins; b += tick_every) {
    const double x = px + plot_w * b / std::max<std::size_t>(n_bins, 1);
    out << "<line x1=\"" << svg_number(x) << "\" y1=\"" << svg_number(py + plot_h) << "\" x2=\""
        << svg_number(x) << "\" y2=\"" << svg_number(py + plot_h + 4) << "\" stroke=\"black\"/>"
        << "<text x=\"" << svg_number(x) << "\" y=\"" << svg_number(py + plot_h + 16)
        << "\" text-anchor=\"middle\" font-size=\"10\">"
        << svg_number(hist.lo + b * hist.bin_width()) << "</text>\n";
  }
  out << "<text x=\"" << svg_number(px) << "\" y=\"" << svg_number(py + plot_h + 32)
      << "\" font-size=\"10\">n = " << f.count << ", min " << svg_number(f.min) << ", p01 "
      << svg_number(f.p01) << ", mean " << svg_number(f.mean) << ", max " << svg_number(f.max)
      << "</text>\n<text x=\"" << svg_number(px) << "\" y=\"" << svg_number(py + plot_h + 45)
      << "\" font-size=\"10\">outside the axis: " << hist.underflow << " below, " << hist.overflow
      << " above</text>\n";
}

} // namespace

void write_histogram_svg(const QualitySummary& summary, const std::string& filename) {
  const bool tets = summary.dim == 3;
  const FigureSummary& ratio = summary.figure(tets ? "liu_joe" : "mean_ratio");
  const FigureSummary& angle = summary.figure(tets ? "min_dihedral" : "min_angle");

  std::ostringstream out;
  out.imbue(std::locale::classic());
  out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"1380\" height=\"290\" "
         "viewBox=\"0 0 1380 290\" font-family=\"sans-serif\">\n"
      << "<rect width=\"1380\" height=\"290\" fill=\"white\"/>\n";
  svg_panel(out, ratio,
            tets ? "Liu-Joe mean ratio (cells, log scale)" : "Mean ratio (cells, log scale)", 0.,
            10.);
  svg_panel(out, angle,
            tets ? "Minimum dihedral angle, degrees (cells, log scale)"
                 : "Minimum angle, degrees (cells, log scale)",
            460., 10.);
  // The sizes: one peak for a uniform mesh, one per level for an adaptive one.
  svg_panel(out, summary.figure("edge_length"), "Mean edge length, world units (cells, log scale)",
            920., 10.);
  out << "</svg>\n";

  AtomicFile file(filename); // a full disk leaves no truncated picture behind
  file.stream() << out.str();
  file.commit();
}

} // namespace labelmesh
