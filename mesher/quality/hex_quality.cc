#include "mesher/quality/hex_quality.h"

#include "mesher/core/parallel.h"

#include "mesher/output/atomic_file.h"

#include <algorithm>
#include <fstream>
#include <limits>
#include <sstream>

namespace labelmesh {

template <int dim>
CubeQuality<dim> cube_quality(const CubePoints<dim, double>& x) {
  CubeQuality<dim> q;
  q.min_jacobian = q.min_scaled_jacobian = std::numeric_limits<double>::infinity();
  q.max_condition = q.max_oddy = -std::numeric_limits<double>::infinity();
  for (int at = 0; at <= (1 << dim); ++at) {
    const Matrix<dim> j = cube_jacobian<dim, double>(x, at);
    CornerQuality& c = q.at[at];
    c.jacobian = determinant_of<double, dim>(j);
    c.scaled_jacobian = scaled_jacobian_of<double, dim>(j);
    if (!std::isfinite(c.scaled_jacobian))
      c.scaled_jacobian = 0; // a zero-length edge
    if (c.jacobian > 0) {
      c.condition = std::min(cube_metric_huge, 1.0 / inverse_condition_of<double, dim>(j));
      c.oddy = std::min(cube_metric_huge, std::max(0.0, oddy_of<double, dim>(j)));
    } else
      c.condition = c.oddy = cube_metric_huge;
    q.min_jacobian = std::min(q.min_jacobian, c.jacobian);
    q.min_scaled_jacobian = std::min(q.min_scaled_jacobian, c.scaled_jacobian);
    q.max_condition = std::max(q.max_condition, c.condition);
    q.max_oddy = std::max(q.max_oddy, c.oddy);
  }
  q.volume = cube_measure<dim>(x);
  return q;
}

template <int dim>
double cube_min_jacobian(const CubePoints<dim, double>& x) {
  double m = std::numeric_limits<double>::infinity();
  for (int at = 0; at <= (1 << dim); ++at)
    m = std::min(m, determinant_of<double, dim>(cube_jacobian<dim, double>(x, at)));
  return m;
}

template <int dim>
double cube_min_scaled_jacobian(const CubePoints<dim, double>& x) {
  double m = std::numeric_limits<double>::infinity();
  for (int at = 0; at <= (1 << dim); ++at) {
    const double s = scaled_jacobian_of<double, dim>(cube_jacobian<dim, double>(x, at));
    m = std::min(m, std::isfinite(s) ? s : 0.0);
  }
  return m;
}

template <int dim>
double cube_measure(const CubePoints<dim, double>& x) {
  // det J of a multilinear map has degree <= 2 in each reference coordinate: the 2-point Gauss
  // rule per axis is exact.
  const double g[2] = {0.5 - 0.5 / std::sqrt(3.0), 0.5 + 0.5 / std::sqrt(3.0)};
  double sum = 0;
  for (int q = 0; q < (1 << dim); ++q) {
    double xi[dim];
    for (int d = 0; d < dim; ++d)
      xi[d] = g[(q >> d) & 1];
    Matrix<dim> j = Matrix<dim>::Zero();
    for (int k = 0; k < (1 << dim); ++k)
      for (int d = 0; d < dim; ++d) {
        // d phi_k / d xi_d
        double w = ((k >> d) & 1) ? 1.0 : -1.0;
        for (int e = 0; e < dim; ++e)
          if (e != d)
            w *= ((k >> e) & 1) ? xi[e] : 1.0 - xi[e];
        j.col(d) += w * x[k];
      }
    sum += j.determinant();
  }
  return sum / double(1 << dim);
}

template <int dim>
QualitySummary summarize_quality(const CubeMesh<dim>& mesh, unsigned int threads) {
  const std::size_t n = mesh.n_cells();
  std::vector<double> volume(n), jacobian(n), scaled(n), condition(n), oddy(n);
  QualitySummary s;
  s.dim = dim;
  s.n_cells = n;
  threads = std::max(1u, threads);
  std::vector<std::size_t> inverted(threads, 0);
  parallel_for_chunks(n, threads, [&](std::size_t begin, std::size_t end, unsigned int t) {
    std::size_t n_inverted = 0; // not inverted[t]: no false sharing
    for (std::size_t c = begin; c < end; ++c) {
      const auto x = cell_points(mesh, c);
      const auto q = cube_quality<dim>(x);
      volume[c] = q.volume;
      jacobian[c] = q.min_jacobian;
      scaled[c] = q.min_scaled_jacobian;
      condition[c] = q.max_condition;
      oddy[c] = q.max_oddy;
      n_inverted += !cube_is_valid<dim>(x);
    }
    inverted[t] = n_inverted;
  });
  for (const auto i : inverted)
    s.n_inverted += i;
  s.figures.push_back(
      summarize_values(dim == 3 ? "volume" : "area", volume, {{0.}, {}, 0., 0., 20}));
  s.figures.push_back(summarize_values("min_jacobian", jacobian, {{0.}, {}, 0., 0., 20}));
  s.figures.push_back(
      summarize_values("scaled_jacobian", scaled, {{0.1, 0.2, 0.3, 0.5}, {}, 0., 1., 20}));
  s.figures.push_back(
      summarize_values("condition", condition, {{}, {2., 3., 5., 10., 100., 1000.}, 1., 5., 20}));
  s.figures.push_back(summarize_values("oddy", oddy, {{}, {1., 5., 10.}, 0., 20., 20}));
  return s;
}

namespace {

std::string svg_number(double x) {
  std::ostringstream out;
  out.imbue(std::locale::classic());
  out.precision(6);
  out << x;
  return out.str();
}

void svg_panel(std::ostringstream& out, const FigureSummary& f, const std::string& title,
               double x0) {
  const double px = x0 + 50, py = 40, w = 380, h = 180;
  const auto& hist = f.histogram;
  std::size_t largest = 1;
  for (const auto c : hist.counts)
    largest = std::max(largest, c);
  const double top = std::log10(double(largest) + 1);
  out << "<text x=\"" << svg_number(px) << "\" y=\"25\" font-size=\"13\">" << title << "</text>\n"
      << "<rect x=\"" << svg_number(px) << "\" y=\"" << svg_number(py) << "\" width=\""
      << svg_number(w) << "\" height=\"" << svg_number(h)
      << "\" fill=\"none\" stroke=\"black\"/>\n";
  const std::size_t bins = hist.counts.size();
  for (std::size_t b = 0; b < bins; ++b) {
    const double bh = h * std::log10(double(hist.counts[b]) + 1) / top;
    out << "<rect x=\"" << svg_number(px + w * b / bins) << "\" y=\"" << svg_number(py + h - bh)
        << "\" width=\"" << svg_number(w / bins - 1) << "\" height=\"" << svg_number(bh)
        << "\" fill=\"steelblue\"/>\n";
  }
  for (std::size_t b = 0; b <= bins; b += 4)
    out << "<text x=\"" << svg_number(px + w * b / std::max<std::size_t>(bins, 1)) << "\" y=\""
        << svg_number(py + h + 16) << "\" text-anchor=\"middle\" font-size=\"10\">"
        << svg_number(hist.lo + b * hist.bin_width()) << "</text>\n";
  out << "<text x=\"" << svg_number(px) << "\" y=\"" << svg_number(py + h + 32)
      << "\" font-size=\"10\">n = " << f.count << ", min " << svg_number(f.min) << ", p01 "
      << svg_number(f.p01) << ", mean " << svg_number(f.mean) << ", max " << svg_number(f.max)
      << "; outside the axis: " << hist.underflow << " below, " << hist.overflow
      << " above</text>\n";
}

} // namespace

void write_cube_histogram_svg(const QualitySummary& summary, const std::string& filename) {
  std::ostringstream out;
  out.imbue(std::locale::classic());
  out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"920\" height=\"270\" "
         "viewBox=\"0 0 920 270\" font-family=\"sans-serif\">\n"
      << "<rect width=\"920\" height=\"270\" fill=\"white\"/>\n";
  svg_panel(out, summary.figure("scaled_jacobian"), "Scaled Jacobian (cells, log scale)", 0.);
  svg_panel(out, summary.figure("condition"), "Condition number (cells, log scale)", 460.);
  out << "</svg>\n";
  AtomicFile file(filename); // a full disk leaves no truncated picture behind
  file.stream() << out.str();
  file.commit();
}

template CubeQuality<2> cube_quality<2>(const CubePoints<2, double>&);
template CubeQuality<3> cube_quality<3>(const CubePoints<3, double>&);
template double cube_min_jacobian<2>(const CubePoints<2, double>&);
template double cube_min_jacobian<3>(const CubePoints<3, double>&);
template double cube_min_scaled_jacobian<2>(const CubePoints<2, double>&);
template double cube_min_scaled_jacobian<3>(const CubePoints<3, double>&);
template double cube_measure<2>(const CubePoints<2, double>&);
template double cube_measure<3>(const CubePoints<3, double>&);
template QualitySummary summarize_quality(const CubeMesh<2>&, unsigned int);
template QualitySummary summarize_quality(const CubeMesh<3>&, unsigned int);

} // namespace labelmesh
