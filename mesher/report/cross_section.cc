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
  // In-plane axes, the plane and the picture's scale.
  const int u = dim == 2 ? 0 : (axis + 1) % 3, v = dim == 2 ? 1 : (axis + 2) % 3;
  Point<dim> lo = Point<dim>::Constant(std::numeric_limits<double>::max()), hi = -lo;
  for (const auto& x : mesh.vertices) {
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  const double plane = dim == 3 ? 0.5 * (lo[axis] + hi[axis]) : 0;
  const double width = 900, margin = 10;
  const double extent_u = std::max(hi[u] - lo[u], 1e-12), extent_v = std::max(hi[v] - lo[v], 1e-12);
  const double scale = (width - 2 * margin) / extent_u;
  const double height = extent_v * scale + 2 * margin + 24;

  // The cells the plane cuts (all of them in 2D), in order: they lie in a thin band of the cell
  // list, so they are found first and then shared out evenly.
  const std::size_t chunks = std::max(1u, threads) * 4;
  std::vector<std::vector<std::uint32_t>> found(chunks);
  parallel_for_chunks(chunks, threads, [&](std::size_t first, std::size_t last, unsigned int) {
    for (std::size_t k = first; k < last; ++k)
      for (std::size_t c = mesh.n_cells() * k / chunks; c < mesh.n_cells() * (k + 1) / chunks;
           ++c) {
        int below = 0;
        if constexpr (dim == 3)
          for (const auto i : mesh.cells[c])
            below += mesh.vertices[i][axis] - plane < 0;
        if (dim == 2 || (below > 0 && below < 4))
          found[k].push_back(static_cast<std::uint32_t>(c));
      }
  });
  std::vector<std::uint32_t> cut;
  for (const auto& f : found)
    cut.insert(cut.end(), f.begin(), f.end());

  // Their polygons, written per fixed chunk on the threads and joined in cell order. By hand: a
  // stream's formatting of every number and colour took longer than cutting the mesh; "%.2f" is
  // what a stream's fixed precision 2 writes.
  std::vector<std::string> text(chunks);
  parallel_for_chunks(chunks, threads, [&](std::size_t first, std::size_t last, unsigned int) {
    std::map<Label, std::string> fills;
    std::vector<std::array<double, 2>> polygon;
    char number[64];
    for (std::size_t k = first; k < last; ++k)
      for (std::size_t j = cut.size() * k / chunks; j < cut.size() * (k + 1) / chunks; ++j) {
        const std::size_t c = cut[j];
        const auto& cell = mesh.cells[c];
        polygon.clear();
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
        auto fill = fills.find(mesh.materials[c]);
        if (fill == fills.end())
          fill = fills.emplace(mesh.materials[c], colour(mesh.materials[c])).first;
        std::string& out = text[k];
        out += "<polygon fill=\"";
        out += fill->second;
        out += "\" points=\"";
        for (const auto& p : polygon) {
          // Image rows go down: flip v so the picture is not mirrored.
          const int n =
              std::snprintf(number, sizeof(number), "%.2f,%.2f ", margin + (p[0] - lo[u]) * scale,
                            24 + margin + (hi[v] - p[1]) * scale);
          out.append(number, std::size_t(std::min<int>(n, sizeof(number) - 1)));
        }
        out += "\"/>\n";
      }
  });
  const std::size_t total = cut.size();

  std::ostringstream head;
  head.imbue(std::locale::classic());
  head << std::fixed << std::setprecision(2);
  head << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" "
       << "width=\"" << width << "\" height=\"" << height << "\" viewBox=\"0 0 " << width << " "
       << height << "\" font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" "
       << "fill=\"white\"/>\n<text x=\"" << margin << "\" y=\"16\" font-size=\"13\">";
  if (dim == 3)
    head << "cut at "
         << "xyz"[axis] << " = " << plane << ": ";
  head << total << (dim == 3 ? " tetrahedra cut" : " triangles")
       << ", coloured by material</text>\n<g stroke=\"#333\" stroke-width=\"0.15\">\n";
  AtomicFile file(filename);
  file.stream() << head.str();
  for (const auto& t : text)
    file.stream() << t;
  file.stream() << "</g>\n</svg>\n";
  file.commit();
}

template void write_cross_section_svg<2>(const SimplexMesh<2>&, const std::string&, int,
                                         unsigned int);
template void write_cross_section_svg<3>(const SimplexMesh<3>&, const std::string&, int,
                                         unsigned int);

} // namespace labelmesh
