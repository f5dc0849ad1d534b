#include "mesher/output/abaqus_writer.h"

#include "mesher/output/abaqus_faces.h"
#include "mesher/output/atomic_file.h"
#include "mesher/output/check_mesh.h"
#include "mesher/output/text_buffer.h"

#include <algorithm>
#include <map>
#include <unordered_map>

namespace labelmesh {

namespace {

std::string set_name(const char* prefix, std::int64_t id) {
  return prefix + (id < 0 ? "M" + std::to_string(-id) : std::to_string(id));
}

template <int n>
std::array<std::uint32_t, n> sorted(std::array<std::uint32_t, n> a) {
  std::sort(a.begin(), a.end());
  return a;
}

template <int n>
struct FacetHash {
  std::size_t operator()(const std::array<std::uint32_t, n>& a) const {
    std::uint64_t h = 0x9e3779b97f4a7c15ull;
    for (const std::uint32_t v : a)
      h = (h ^ v) * 0xff51afd7ed558ccdull;
    return static_cast<std::size_t>(h ^ (h >> 29));
  }
};

template <typename Mesh, int dim>
constexpr auto abaqus_faces_of() {
  if constexpr (internal::OutputCell<Mesh>::cube)
    return internal::abaqus_cube_faces<dim>();
  else
    return internal::abaqus_faces<dim>();
}

// For every boundary facet the (element, face) pair that owns it.
template <int dim, typename Mesh>
std::vector<std::pair<std::uint32_t, int>> boundary_faces(const Mesh& mesh,
                                                          const std::string& filename) {
  using Kind = internal::OutputCell<Mesh>;
  constexpr int nf = Kind::n_facet_vertices;
  constexpr auto faces = abaqus_faces_of<Mesh, dim>();
  constexpr auto order = Kind::order();
  using Facet = std::array<std::uint32_t, nf>;
  std::unordered_map<Facet, std::uint32_t, FacetHash<nf>> facet_index;
  facet_index.reserve(mesh.boundary_facets.size());
  std::vector<bool> on_boundary(mesh.n_vertices(), false);
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f) {
    facet_index.emplace(sorted<nf>(mesh.boundary_facets[f]), static_cast<std::uint32_t>(f));
    for (const std::uint32_t v : mesh.boundary_facets[f])
      on_boundary[v] = true;
  }

  constexpr std::uint32_t none = ~std::uint32_t(0);
  std::vector<std::pair<std::uint32_t, int>> owner(mesh.boundary_facets.size(), {none, 0});
  for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
    const auto& cell = mesh.cells[c];
    for (int k = 0; k < static_cast<int>(faces.size()); ++k) {
      Facet facet;
      bool candidate = true;
      for (int i = 0; i < nf; ++i) {
        facet[i] = cell[order[faces[k][i]]];
        candidate = candidate && on_boundary[facet[i]];
      }
      if (!candidate)
        continue;
      const auto it = facet_index.find(sorted<nf>(facet));
      if (it != facet_index.end())
        owner[it->second] = {static_cast<std::uint32_t>(c), k + 1};
    }
  }
  for (std::size_t f = 0; f < owner.size(); ++f)
    if (owner[f].first == none)
      throw Error("cannot write " + filename + ": boundary facet " + std::to_string(f) +
                  " is not a face of any cell");
  return owner;
}

template <int dim, typename Mesh>
void write_abaqus_cells(const Mesh& mesh, const std::string& filename) {
  using Kind = internal::OutputCell<Mesh>;
  internal::check_mesh_for_output(mesh, filename);
  const auto owners = boundary_faces<dim>(mesh, filename);

  // Cells by material, in cell order within a material (one counting pass, not one per label).
  std::map<Label, std::vector<std::uint32_t>> cells_of;
  {
    Label last_label = 0;
    std::vector<std::uint32_t>* last = nullptr;
    for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
      if (last == nullptr || mesh.materials[c] != last_label) {
        last_label = mesh.materials[c];
        last = &cells_of[last_label];
      }
      last->push_back(static_cast<std::uint32_t>(c));
    }
  }
  std::map<BoundaryId, std::vector<std::uint32_t>> facets_of;
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f)
    facets_of[mesh.boundary_ids[f]].push_back(static_cast<std::uint32_t>(f));

  AtomicFile file(filename);
  {
    internal::TextBuffer out(file.stream());
    out << "*HEADING\nlabelmesh "
        << (Kind::cube ? (dim == 2 ? "quadrilateral" : "hexahedron")
                       : (dim == 2 ? "triangle" : "tetrahedron"))
        << " mesh\n";
    out << "*NODE\n";
    for (std::size_t v = 0; v < mesh.n_vertices(); ++v) {
      out << v + 1;
      for (int d = 0; d < dim; ++d)
        out << ", " << mesh.vertices[v][d];
      out << '\n';
    }
    for (const auto& [label, cells] : cells_of) {
      out << "*ELEMENT, TYPE="
          << (Kind::cube ? (dim == 2 ? "CPS4" : "C3D8") : (dim == 2 ? "CPS3" : "C3D4"))
          << ", ELSET=" << set_name("MAT_", label) << '\n';
      for (const std::uint32_t c : cells) {
        out << std::size_t(c) + 1;
        for (const int k : Kind::order())
          out << ", " << std::size_t(mesh.cells[c][k]) + 1;
        out << '\n';
      }
    }
    if (!cells_of.empty()) {
      // Data lines hold at most 16 entries.
      out << "*ELSET, ELSET=ALL_CELLS\n";
      std::size_t i = 0;
      for (const auto& entry : cells_of) {
        out << (i % 16 == 0 ? "" : ", ") << set_name("MAT_", entry.first);
        if (++i % 16 == 0)
          out << '\n';
      }
      if (i % 16 != 0)
        out << '\n';
    }
    for (const auto& [id, facets] : facets_of) {
      out << "*SURFACE, TYPE=ELEMENT, NAME=" << set_name("BOUNDARY_", id) << '\n';
      for (const std::uint32_t f : facets)
        out << std::size_t(owners[f].first) + 1 << ", S" << owners[f].second << '\n';
    }
  }
  file.commit();
}

} // namespace

template <int dim>
void write_abaqus(const SimplexMesh<dim>& mesh, const std::string& filename) {
  write_abaqus_cells<dim>(mesh, filename);
}

template <int dim>
void write_abaqus(const CubeMesh<dim>& mesh, const std::string& filename) {
  write_abaqus_cells<dim>(mesh, filename);
}

template void write_abaqus<2>(const CubeMesh<2>&, const std::string&);
template void write_abaqus<3>(const CubeMesh<3>&, const std::string&);
template void write_abaqus<2>(const SimplexMesh<2>&, const std::string&);
template void write_abaqus<3>(const SimplexMesh<3>&, const std::string&);

} // namespace labelmesh
