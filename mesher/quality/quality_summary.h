// Mesh-wide statistics of the element quality figures, as JSON for the report and as an SVG
// histogram for a quick look.
#pragma once

#include "mesher/elements/simplex_mesh.h"

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace labelmesh {

// Counts of values in [lo + i*width, lo + (i+1)*width); values below lo / at or above hi (and
// NaN) go to underflow / overflow, except that hi itself falls into the last bin.
struct Histogram {
  double lo = 0., hi = 1.;
  std::vector<std::size_t> counts;
  std::size_t underflow = 0, overflow = 0;

  double bin_width() const { return counts.empty() ? 0. : (hi - lo) / counts.size(); }
};

struct FigureSummary {
  std::string name;
  std::size_t count = 0;
  double min = 0., max = 0., mean = 0.;
  double p01 = 0., p99 = 0.; // 1st and 99th percentile, linear between order statistics
  std::vector<std::pair<double, std::size_t>> below; // (t, #values < t)
  std::vector<std::pair<double, std::size_t>> above; // (t, #values > t)
  Histogram histogram;
};

struct QualitySummary {
  int dim = 0;
  std::size_t n_cells = 0;
  std::size_t n_inverted = 0; // volume (area) <= 0: inverted or flat
  // dim 3: volume, liu_joe, edge_ratio, min_dihedral, max_dihedral, scaled_jacobian;
  // dim 2: area, mean_ratio, edge_ratio, min_angle, max_angle.
  std::vector<FigureSummary> figures;

  // Throws Error for a name that is not in figures.
  const FigureSummary& figure(const std::string& name) const;
};

// The same figures on any number of threads.
template <int dim>
QualitySummary summarize_quality(const SimplexMesh<dim>& mesh, unsigned int threads = 1);

// How one figure is summarized: thresholds and histogram bins. A histogram with lo == hi takes
// its range from the data (min, max).
struct FigureSpec {
  std::vector<double> below, above;
  double lo = 0., hi = 0.;
  unsigned int n_bins = 20;
};

// The statistics of one list of values; what summarize_quality does per figure.
FigureSummary summarize_values(const std::string& name, const std::vector<double>& values,
                               const FigureSpec& spec);

// Hand-written JSON (one object); non-finite numbers are written as null.
std::string to_json(const QualitySummary& summary);

// A self-contained SVG with the histograms of the mean ratio (liu_joe / mean_ratio), of the
// smallest angle (min_dihedral / min_angle) and of the element sizes (edge_length), counts on a
// log scale. Throws Error if the file
// cannot be written.
void write_histogram_svg(const QualitySummary& summary, const std::string& filename);

} // namespace labelmesh
