#include "mesher/output/msh_writer.h"

#include "mesher/output/atomic_file.h"
#include "mesher/output/check_mesh.h"
#include "mesher/output/text_buffer.h"

#include <algorithm>
#include <limits>
#include <map>

namespace labelmesh {

namespace {

// The elements of one gmsh entity: a group of cells or facets that share one id.
template <int dim>
struct Entity {
  std::int64_t id = 0;                // label value or boundary id
  std::vector<std::uint32_t> members; // cell or facet indices
  Point<dim> lower, upper;            // bounding box of the members' vertices
};

// Groups items 0..n-1 by id (sorted ascending), keeping their order within a group.
template <int dim, typename Id, typename Facets>
std::vector<Entity<dim>> group_by_id(const std::vector<Id>& ids, const Facets& items,
                                     const std::vector<Point<dim>>& vertices) {
  std::map<std::int64_t, std::size_t> index_of;
  for (const Id id : ids)
    index_of.emplace(static_cast<std::int64_t>(id), 0);
  std::vector<Entity<dim>> entities;
  for (auto& [id, index] : index_of) {
    index = entities.size();
    entities.emplace_back();
    entities.back().id = id;
    entities.back().lower.setConstant(std::numeric_limits<double>::infinity());
    entities.back().upper.setConstant(-std::numeric_limits<double>::infinity());
  }
  // Few distinct ids: a lookup table over the sorted ids beats a map lookup per cell.
  std::vector<std::int64_t> sorted_ids;
  for (const auto& e : entities)
    sorted_ids.push_back(e.id);
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const auto it =
        std::lower_bound(sorted_ids.begin(), sorted_ids.end(), static_cast<std::int64_t>(ids[i]));
    Entity<dim>& e = entities[it - sorted_ids.begin()];
    e.members.push_back(static_cast<std::uint32_t>(i));
    for (const std::uint32_t v : items[i]) {
      e.lower = e.lower.cwiseMin(vertices[v]);
      e.upper = e.upper.cwiseMax(vertices[v]);
    }
  }
  return entities;
}

template <int dim>
void write_box(internal::TextBuffer& out, const Point<dim>& lower, const Point<dim>& upper) {
  for (const Point<dim>* p : {&lower, &upper})
    for (int d = 0; d < 3; ++d)
      out << ' ' << (d < dim ? (*p)[d] : 0.0);
}

// gmsh: "numPhysicalTags [physicalTag]"; id 0 has none (see the header).
void write_physical_tag(internal::TextBuffer& out, std::int64_t id) {
  if (id > 0)
    out << " 1 " << id;
  else
    out << " 0";
}

template <int dim, typename Mesh>
void write_msh_cells(const Mesh& mesh, const std::string& filename) {
  using Kind = internal::OutputCell<Mesh>;
  internal::check_mesh_for_output(mesh, filename);
  for (const Label label : mesh.materials)
    if (label < 0)
      throw Error("cannot write " + filename + ": material label " + std::to_string(label) +
                  " is negative, and gmsh physical tags must be positive");

  // 3-node triangle, 4-node tetrahedron; 4-node quadrangle, 8-node hexahedron
  constexpr int cell_type = Kind::cube ? (dim == 2 ? 3 : 5) : (dim == 2 ? 2 : 4);
  // 2-node line, 3-node triangle; 2-node line, 4-node quadrangle
  constexpr int facet_type = Kind::cube ? (dim == 2 ? 1 : 3) : (dim == 2 ? 1 : 2);
  const auto materials = group_by_id<dim>(mesh.materials, mesh.cells, mesh.vertices);
  const auto boundaries = group_by_id<dim>(mesh.boundary_ids, mesh.boundary_facets, mesh.vertices);

  AtomicFile file(filename);
  {
    internal::TextBuffer out(file.stream());
    out << "$MeshFormat\n4.1 0 " << static_cast<int>(sizeof(std::size_t)) << "\n$EndMeshFormat\n";

    std::size_t n_names = 0;
    for (const auto* group : {&materials, &boundaries})
      for (const auto& e : *group)
        n_names += e.id > 0;
    if (n_names > 0) {
      out << "$PhysicalNames\n" << n_names << '\n';
      for (const auto& e : materials)
        if (e.id > 0)
          out << dim << ' ' << e.id << " \"material_" << e.id << "\"\n";
      for (const auto& e : boundaries)
        if (e.id > 0)
          out << dim - 1 << ' ' << e.id << " \"boundary_" << e.id << "\"\n";
      out << "$EndPhysicalNames\n";
    }

    // Entity tags are 1-based per dimension; the bounding entity lists are left empty.
    out << "$Entities\n0 ";
    if (dim == 2)
      out << boundaries.size() << ' ' << materials.size() << " 0\n";
    else
      out << "0 " << boundaries.size() << ' ' << materials.size() << '\n';
    for (const auto* group : {&boundaries, &materials})
      for (std::size_t i = 0; i < group->size(); ++i) {
        const auto& e = (*group)[i];
        out << i + 1;
        write_box<dim>(out, e.lower, e.upper);
        write_physical_tag(out, e.id);
        out << " 0\n";
      }
    out << "$EndEntities\n";

    // All nodes in one block, classified on the first material entity; neither gmsh nor deal.II
    // needs a finer classification to read the mesh.
    const std::size_t n_vertices = mesh.n_vertices();
    out << "$Nodes\n";
    if (n_vertices == 0 || materials.empty()) {
      out << "0 0 0 0\n";
    } else {
      out << "1 " << n_vertices << " 1 " << n_vertices << '\n';
      out << dim << " 1 0 " << n_vertices << '\n';
      for (std::size_t v = 1; v <= n_vertices; ++v)
        out << v << '\n';
      for (const auto& p : mesh.vertices) {
        out << p[0] << ' ' << p[1] << ' ' << (dim == 3 ? p[dim - 1] : 0.0) << '\n';
      }
    }
    out << "$EndNodes\n";

    // Element tags: cell c is c + 1, boundary facet f is n_cells + f + 1.
    const std::size_t n_cells = mesh.n_cells();
    const std::size_t n_elements = n_cells + mesh.boundary_facets.size();
    out << "$Elements\n"
        << materials.size() + boundaries.size() << ' ' << n_elements << ' '
        << (n_elements > 0 ? 1 : 0) << ' ' << n_elements << '\n';
    for (std::size_t i = 0; i < materials.size(); ++i) {
      out << dim << ' ' << i + 1 << ' ' << cell_type << ' ' << materials[i].members.size() << '\n';
      for (const std::uint32_t c : materials[i].members) {
        out << std::size_t(c) + 1;
        for (const int k : Kind::order())
          out << ' ' << std::size_t(mesh.cells[c][k]) + 1;
        out << '\n';
      }
    }
    for (std::size_t i = 0; i < boundaries.size(); ++i) {
      out << dim - 1 << ' ' << i + 1 << ' ' << facet_type << ' ' << boundaries[i].members.size()
          << '\n';
      for (const std::uint32_t f : boundaries[i].members) {
        out << n_cells + f + 1;
        for (const std::uint32_t v : mesh.boundary_facets[f])
          out << ' ' << std::size_t(v) + 1;
        out << '\n';
      }
    }
    out << "$EndElements\n";
  }
  file.commit();
}

} // namespace

template <int dim>
void write_msh(const SimplexMesh<dim>& mesh, const std::string& filename) {
  write_msh_cells<dim>(mesh, filename);
}

template <int dim>
void write_msh(const CubeMesh<dim>& mesh, const std::string& filename) {
  write_msh_cells<dim>(mesh, filename);
}

template void write_msh<2>(const CubeMesh<2>&, const std::string&);
template void write_msh<3>(const CubeMesh<3>&, const std::string&);
template void write_msh<2>(const SimplexMesh<2>&, const std::string&);
template void write_msh<3>(const SimplexMesh<3>&, const std::string&);

} // namespace labelmesh
