#include "mesher/output/medit_writer.h"

#include "mesher/output/atomic_file.h"
#include "mesher/output/check_mesh.h"
#include "mesher/output/text_buffer.h"

namespace labelmesh {

namespace {

template <typename Simplices, typename Refs>
void write_section(internal::TextBuffer& out, const char* keyword, const Simplices& simplices,
                   const Refs& refs) {
  if (simplices.empty())
    return;
  out << '\n' << keyword << '\n' << simplices.size() << '\n';
  for (std::size_t i = 0; i < simplices.size(); ++i) {
    for (const std::uint32_t v : simplices[i])
      out << std::size_t(v) + 1 << ' ';
    out << refs[i] << '\n';
  }
}

// Quads and hexes: local vertex order[i] written i-th.
template <typename Cells, typename Refs, std::size_t n>
void write_section(internal::TextBuffer& out, const char* keyword, const Cells& cells,
                   const Refs& refs, const std::array<int, n>& order) {
  if (cells.empty())
    return;
  out << '\n' << keyword << '\n' << cells.size() << '\n';
  for (std::size_t i = 0; i < cells.size(); ++i) {
    for (const int k : order)
      out << std::size_t(cells[i][k]) + 1 << ' ';
    out << refs[i] << '\n';
  }
}

template <int dim, typename Mesh>
void write_medit_cells(const Mesh& mesh, const std::string& filename) {
  using Kind = internal::OutputCell<Mesh>;
  internal::check_mesh_for_output(mesh, filename);
  AtomicFile file(filename);
  {
    internal::TextBuffer out(file.stream());
    out << "MeshVersionFormatted 2\n\nDimension " << dim << "\n\nVertices\n"
        << mesh.n_vertices() << '\n';
    for (const auto& p : mesh.vertices) {
      for (int d = 0; d < dim; ++d)
        out << p[d] << ' ';
      out << "0\n";
    }
    if constexpr (Kind::cube) {
      if (dim == 2) {
        write_section(out, "Quadrilaterals", mesh.cells, mesh.materials, Kind::order());
        write_section(out, "Edges", mesh.boundary_facets, mesh.boundary_ids);
      } else {
        write_section(out, "Hexahedra", mesh.cells, mesh.materials, Kind::order());
        write_section(out, "Quadrilaterals", mesh.boundary_facets, mesh.boundary_ids);
      }
    } else if (dim == 2) {
      write_section(out, "Triangles", mesh.cells, mesh.materials);
      write_section(out, "Edges", mesh.boundary_facets, mesh.boundary_ids);
    } else {
      write_section(out, "Tetrahedra", mesh.cells, mesh.materials);
      write_section(out, "Triangles", mesh.boundary_facets, mesh.boundary_ids);
    }
    out << "\nEnd\n";
  }
  file.commit();
}

} // namespace

template <int dim>
void write_medit(const SimplexMesh<dim>& mesh, const std::string& filename) {
  write_medit_cells<dim>(mesh, filename);
}

template <int dim>
void write_medit(const CubeMesh<dim>& mesh, const std::string& filename) {
  write_medit_cells<dim>(mesh, filename);
}

template void write_medit<2>(const CubeMesh<2>&, const std::string&);
template void write_medit<3>(const CubeMesh<3>&, const std::string&);
template void write_medit<2>(const SimplexMesh<2>&, const std::string&);
template void write_medit<3>(const SimplexMesh<3>&, const std::string&);

} // namespace labelmesh
