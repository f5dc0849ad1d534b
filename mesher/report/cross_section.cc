#include "mesher/report/cross_section.h"

#include "mesher/core/parallel.h"
#include "mesher/output/atomic_file.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <limits>
#include <map>
#include <sstream>
#include <vector>

namespace labelmesh {

namespace {

// A colour per label that neighbouring label values do not share (golden-angle hues).
std::string colour(Label label) {
  const double hue = std::fmod(double(label) * 137.508, 360.0);
  std::ostringstream s;
  s << "hsl(" << int(hue) << "," << (label % 3 == 0 ? 70 : 55) << "%," << (label % 2 ? 55 : 68)
    << "%)";
  return s.str();
}

} // namespace

template <int dim>
void write_cross_section_svg(const SimplexMesh<dim>& mesh, const std::string& filename, int axis,
                             unsigned int threads) {
  // In-plane axes and the polygons of the cut.
  const int u = dim == 2 ? 0 : (axis + 1) % 3, v = dim == 2 ? 1 : (axis + 2) % 3;
  Point<dim> lo = Point<dim>::Constant(std::numeric_limits<double>::max()), hi = -lo;
  for (const auto& x : mesh.vertices) {
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  const double plane = dim == 3 ? 0.5 * (lo[axis] + hi[axis]) : 0;
  using Polygon = std::pair<Label, std::vector<std::array<double, 2>>>;
  // Cut per fixed chunk of cells, the chunks' polygons joined in cell order.
  const std::size_t chunks = std::max(1u, threads) * 4;
  std::vector<std::vector<Polygon>> cut(chunks);
  parallel_for_chunks(chunks, threads, [&](std::size_t first, std::size_t last, unsigned int) {
    for (std::size_t k = first; k < last; ++k)
      for (std::size_t c = mesh.n_cells() * k / chunks; c < mesh.n_cells() * (k + 1) / chunks;
           ++c) {
        const auto& cell = mesh.cells[c];
        std::vector<std::array<double, 2>> polygon;
        if constexpr (dim == 2) {
          for (const auto i : cell)
            polygon.push_back({mesh.vertices[i][u], mesh.vertices[i][v]});
        } else {
          // Points where the plane crosses the tet's edges, ordered by angle around their centre.
          for (int a = 0; a < 4; ++a)
            for (int b = a + 1; b < 4; ++b) {
              const auto& p = mesh.vertices[cell[a]];
              const auto& q = mesh.vertices[cell[b]];
              const double sp = p[axis] - plane, sq = q[axis] - plane;
              if ((sp < 0) == (sq < 0))
                continue;
              const double t = sp / (sp - sq);
              const Point<3> x = p + t * (q - p);
              polygon.push_back({x[u], x[v]});
            }
          if (polygon.size() < 3)
            continue;
          double cu = 0, cv = 0;
          for (const auto& p : polygon) {
            cu += p[0];
            cv += p[1];
          }
          cu /= double(polygon.size());
          cv /= double(polygon.size());
          std::sort(polygon.begin(), polygon.end(), [&](const auto& a, const auto& b) {
            return std::atan2(a[1] - cv, a[0] - cu) < std::atan2(b[1] - cv, b[0] - cu);
          });
        }
        cut[k].emplace_back(mesh.materials[c], std::move(polygon));
      }
  });
  std::vector<Polygon> polygons;
  for (auto& chunk : cut)
    for (auto& polygon : chunk)
      polygons.push_back(std::move(polygon));

  const double width = 900, margin = 10;
  const double extent_u = std::max(hi[u] - lo[u], 1e-12), extent_v = std::max(hi[v] - lo[v], 1e-12);
  const double scale = (width - 2 * margin) / extent_u;
  const double height = extent_v * scale + 2 * margin + 24;
  std::ostringstream out;
  out.imbue(std::locale::classic());
  out << std::fixed << std::setprecision(2);
  out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" "
      << "width=\"" << width << "\" height=\"" << height << "\" viewBox=\"0 0 " << width << " "
      << height << "\" font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" "
      << "fill=\"white\"/>\n<text x=\"" << margin << "\" y=\"16\" font-size=\"13\">";
  if (dim == 3)
    out << "cut at "
        << "xyz"[axis] << " = " << plane << ": ";
  out << polygons.size() << (dim == 3 ? " tetrahedra cut" : " triangles")
      << ", coloured by material</text>\n<g stroke=\"#333\" stroke-width=\"0.15\">\n";
  // The polygons' text by hand: a stream's formatting of every number and colour took longer
  // than cutting the mesh. "%.2f" is what the stream's fixed precision 2 writes.
  std::string text = out.str();
  std::map<Label, std::string> fills;
  char number[64];
  for (const auto& [label, polygon] : polygons) {
    auto fill = fills.find(label);
    if (fill == fills.end())
      fill = fills.emplace(label, colour(label)).first;
    text += "<polygon fill=\"";
    text += fill->second;
    text += "\" points=\"";
    for (const auto& p : polygon) {
      // Image rows go down: flip v so the picture is not mirrored.
      const int n =
          std::snprintf(number, sizeof(number), "%.2f,%.2f ", margin + (p[0] - lo[u]) * scale,
                        24 + margin + (hi[v] - p[1]) * scale);
      text.append(number, std::size_t(std::min<int>(n, sizeof(number) - 1)));
    }
    text += "\"/>\n";
  }
  text += "</g>\n</svg>\n";
  AtomicFile file(filename);
  file.stream() << text;
  file.commit();
}

template void write_cross_section_svg<2>(const SimplexMesh<2>&, const std::string&, int,
                                         unsigned int);
template void write_cross_section_svg<3>(const SimplexMesh<3>&, const std::string&, int,
                                         unsigned int);

} // namespace labelmesh
