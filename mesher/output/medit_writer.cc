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

} // namespace

template <int dim>
void write_medit(const SimplexMesh<dim>& mesh, const std::string& filename) {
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
    if (dim == 2) {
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

template void write_medit<2>(const SimplexMesh<2>&, const std::string&);
template void write_medit<3>(const SimplexMesh<3>&, const std::string&);

} // namespace labelmesh
