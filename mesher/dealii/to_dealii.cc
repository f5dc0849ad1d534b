#include "mesher/dealii/to_dealii.h"

#include "mesher/elements/hex_pinches.h"
#include "mesher/quality/hex_quality.h"

#include <deal.II/distributed/tria.h>
#include <deal.II/grid/grid_tools.h>
#include <deal.II/grid/reference_cell.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_description.h>
#include <deal.II/grid/tria_iterator.h>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <sstream>
#include <unordered_map>

namespace labelmesh {

namespace {

template <int n>
using Key = std::array<std::uint32_t, n>;

template <int n>
struct KeyHash {
  std::size_t operator()(const Key<n>& k) const {
    std::uint64_t h = 0x9e3779b97f4a7c15ull;
    for (const std::uint32_t v : k)
      h = (h ^ v) * 0xff51afd7ed558ccdull;
    return static_cast<std::size_t>(h ^ (h >> 32));
  }
};

template <int n>
std::string list(const Key<n>& k) {
  std::string s = "(";
  for (int i = 0; i < n; ++i)
    s += (i ? ", " : "") + std::to_string(k[i]);
  return s + ")";
}

// det(p1 - p0, ..., p_dim - p0) / dim!: the signed measure labelmesh's orientation is defined by.
template <int dim>
double signed_measure(const std::array<const Point<dim>*, dim + 1>& p) {
  Matrix<dim> m;
  for (int i = 0; i < dim; ++i)
    m.col(i) = *p[i + 1] - *p[0];
  return m.determinant() / (dim == 3 ? 6. : 2.);
}

std::string number(const double x) {
  std::ostringstream out;
  out.precision(6);
  out << x;
  return out.str();
}

// deal.II's messages span many lines; the CLI wants one.
std::string one_line(const std::string& what) {
  std::string s;
  for (const char c : what)
    if (c == '\n' || c == '\t' || c == ' ') {
      if (!s.empty() && s.back() != ' ')
        s += ' ';
    } else
      s += c;
  while (!s.empty() && s.back() == ' ')
    s.pop_back();
  return s;
}

} // namespace

template <int dim>
void to_dealii(const SimplexMesh<dim>& mesh, dealii::Triangulation<dim>& tria) {
  const std::size_t n_vertices = mesh.n_vertices(), n_cells = mesh.n_cells();
  if (n_cells == 0)
    throw Error("cannot hand an empty mesh to deal.II");
  if (mesh.materials.size() != n_cells)
    throw Error("mesh has " + std::to_string(n_cells) + " cells but " +
                std::to_string(mesh.materials.size()) + " materials");
  if (mesh.boundary_ids.size() != mesh.boundary_facets.size())
    throw Error("mesh has " + std::to_string(mesh.boundary_facets.size()) +
                " boundary facets but " + std::to_string(mesh.boundary_ids.size()) +
                " boundary ids");
  if (n_vertices > std::numeric_limits<unsigned int>::max())
    throw Error("mesh has too many vertices for deal.II");

  std::vector<dealii::Point<dim>> vertices(n_vertices);
  for (std::size_t v = 0; v < n_vertices; ++v)
    for (int d = 0; d < dim; ++d)
      vertices[v][d] = mesh.vertices[v][d];

  std::vector<dealii::CellData<dim>> cells(n_cells, dealii::CellData<dim>(dim + 1));
  for (std::size_t c = 0; c < n_cells; ++c) {
    const Label label = mesh.materials[c];
    if (label < 0 || static_cast<std::uint64_t>(label) >= dealii::numbers::invalid_material_id)
      throw Error("label " + std::to_string(label) + " cannot be a deal.II material_id (0 .. " +
                  std::to_string(dealii::numbers::invalid_material_id - 1) + ")");
    std::array<const Point<dim>*, dim + 1> p;
    for (int i = 0; i <= dim; ++i) {
      const std::uint32_t v = mesh.cells[c][i];
      if (v >= n_vertices)
        throw Error("cell " + std::to_string(c) + " has vertex index " + std::to_string(v) +
                    " but the mesh has " + std::to_string(n_vertices) + " vertices");
      cells[c].vertices[i] = v;
      p[i] = &mesh.vertices[v];
    }
    // deal.II does not check simplex orientation (and silently computes garbage on inverted
    // cells in Release), so check before building; the reference simplex (0, e1, .., e_dim) is
    // positive, so labelmesh's positive cells are in deal.II's vertex order as they are.
    const double measure = signed_measure<dim>(p);
    if (!(measure > 0.))
      throw Error("cell " + std::to_string(c) + " (material " + std::to_string(label) + ") has " +
                  (dim == 3 ? "volume " : "area ") + number(measure) + " <= 0: inverted or flat");
    cells[c].material_id = static_cast<dealii::types::material_id>(label);
  }

  // Sorted vertex indices -> facet index: the boundary faces are matched regardless of their
  // vertex order in either mesh.
  std::unordered_map<Key<dim>, std::size_t, KeyHash<dim>> facet_of;
  facet_of.reserve(mesh.boundary_facets.size());
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f) {
    Key<dim> key = mesh.boundary_facets[f];
    for (const std::uint32_t v : key)
      if (v >= n_vertices)
        throw Error("boundary facet " + std::to_string(f) + " has vertex index " +
                    std::to_string(v) + " but the mesh has " + std::to_string(n_vertices) +
                    " vertices");
    if (mesh.boundary_ids[f] == dealii::numbers::internal_face_boundary_id)
      throw Error("boundary id " + std::to_string(mesh.boundary_ids[f]) +
                  " is reserved by deal.II for interior faces");
    std::sort(key.begin(), key.end());
    if (!facet_of.emplace(key, f).second)
      throw Error("boundary facet " + list<dim>(mesh.boundary_facets[f]) + " is listed twice");
  }

  tria.clear();
  try {
    tria.create_triangulation(vertices, cells, dealii::SubCellData());
  } catch (const std::exception& e) {
    throw Error("deal.II cannot build a triangulation from the mesh: " + one_line(e.what()));
  }
  // Release memory before the face pass; 20M tets make these large.
  std::vector<dealii::CellData<dim>>().swap(cells);
  std::vector<dealii::Point<dim>>().swap(vertices);

  std::size_t n_matched = 0;
  for (const auto& cell : tria.active_cell_iterators()) {
    // Same arithmetic as above in exact terms, but deal.II's own view is what solvers will use.
    if (!(cell->measure() > 0.))
      throw Error("deal.II cell " + std::to_string(cell->index()) + " (material " +
                  std::to_string(cell->material_id()) + ") has measure " + number(cell->measure()) +
                  " <= 0");
    for (const unsigned int f : cell->face_indices()) {
      const auto face = cell->face(f);
      if (!face->at_boundary())
        continue;
      Key<dim> key;
      for (int i = 0; i < dim; ++i)
        key[i] = face->vertex_index(i);
      std::sort(key.begin(), key.end());
      const auto it = facet_of.find(key);
      if (it == facet_of.end())
        throw Error("boundary face " + list<dim>(key) + " of cell " +
                    std::to_string(cell->index()) + " (material " +
                    std::to_string(cell->material_id()) +
                    ") is not in the mesh's boundary facets: the mesh is not closed");
      face->set_boundary_id(mesh.boundary_ids[it->second]);
      ++n_matched;
    }
  }
  if (n_matched != mesh.boundary_facets.size()) {
    // Some listed facet is no boundary face; name the first for the error.
    std::vector<bool> matched(mesh.boundary_facets.size(), false);
    for (const auto& cell : tria.active_cell_iterators())
      for (const unsigned int f : cell->face_indices())
        if (cell->face(f)->at_boundary()) {
          Key<dim> key;
          for (int i = 0; i < dim; ++i)
            key[i] = cell->face(f)->vertex_index(i);
          std::sort(key.begin(), key.end());
          matched[facet_of.at(key)] = true;
        }
    const std::size_t f = std::find(matched.begin(), matched.end(), false) - matched.begin();
    throw Error("boundary facet " + list<dim>(mesh.boundary_facets[f]) +
                " is not a boundary face of the cells (" +
                std::to_string(mesh.boundary_facets.size() - n_matched) + " such facets)");
  }
}

template <int dim>
SimplexMesh<dim> from_dealii(const dealii::Triangulation<dim>& tria) {
  SimplexMesh<dim> mesh;
  const auto& vertices = tria.get_vertices();

  // Only vertices of active cells, renumbered in index order: the identity after to_dealii.
  constexpr std::uint32_t unused = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> new_index(vertices.size(), unused);
  for (const auto& cell : tria.active_cell_iterators()) {
    if (cell->reference_cell() != dealii::ReferenceCells::get_simplex<dim>())
      throw Error("deal.II cell " + std::to_string(cell->index()) + " is not a " +
                  (dim == 3 ? "tetrahedron" : "triangle"));
    for (const unsigned int v : cell->vertex_indices())
      new_index[cell->vertex_index(v)] = 0;
  }
  for (std::size_t v = 0; v < vertices.size(); ++v)
    if (new_index[v] != unused) {
      new_index[v] = static_cast<std::uint32_t>(mesh.vertices.size());
      Point<dim> p;
      for (int d = 0; d < dim; ++d)
        p[d] = vertices[v][d];
      mesh.vertices.push_back(p);
    }

  mesh.cells.reserve(tria.n_active_cells());
  mesh.materials.reserve(tria.n_active_cells());
  for (const auto& cell : tria.active_cell_iterators()) {
    std::array<std::uint32_t, dim + 1> c;
    for (int i = 0; i <= dim; ++i)
      c[i] = new_index[cell->vertex_index(i)];
    if (cell->material_id() > static_cast<unsigned int>(std::numeric_limits<Label>::max()))
      throw Error("deal.II material_id " + std::to_string(cell->material_id()) +
                  " is no labelmesh label");
    mesh.cells.push_back(c);
    mesh.materials.push_back(static_cast<Label>(cell->material_id()));

    for (const unsigned int f : cell->face_indices()) {
      const auto face = cell->face(f);
      if (!face->at_boundary())
        continue;
      std::array<std::uint32_t, dim> facet;
      for (int i = 0; i < dim; ++i)
        facet[i] = new_index[face->vertex_index(i)];
      // Outward means (opposite vertex, facet...) is positively oriented; flip if not.
      const std::uint32_t* opposite = std::find_if(c.begin(), c.end(), [&](std::uint32_t v) {
        return std::find(facet.begin(), facet.end(), v) == facet.end();
      });
      std::array<const Point<dim>*, dim + 1> p;
      p[0] = &mesh.vertices[*opposite];
      for (int i = 0; i < dim; ++i)
        p[i + 1] = &mesh.vertices[facet[i]];
      if (signed_measure<dim>(p) < 0.)
        std::swap(facet[0], facet[1]);
      mesh.boundary_facets.push_back(facet);
      mesh.boundary_ids.push_back(face->boundary_id());
    }
  }
  return mesh;
}

template <int dim>
void to_dealii(const CubeMesh<dim>& input, dealii::Triangulation<dim>& tria) {
  constexpr int nv = CubeMesh<dim>::vertices_per_cell, nf = CubeMesh<dim>::vertices_per_facet;
  // p4est's 2:1 balance aborts on coarse meshes whose cells touch only at a vertex: split those.
  CubeMesh<dim> split;
  const bool distributed =
      dynamic_cast<dealii::parallel::distributed::Triangulation<dim>*>(&tria) != nullptr;
  if (distributed) {
    split = input;
    split_pinched_vertices(split);
  }
  const CubeMesh<dim>& mesh = distributed ? split : input;
  const std::size_t n_vertices = mesh.n_vertices(), n_cells = mesh.n_cells();
  if (n_cells == 0)
    throw Error("cannot hand an empty mesh to deal.II");
  if (mesh.materials.size() != n_cells)
    throw Error("mesh has " + std::to_string(n_cells) + " cells but " +
                std::to_string(mesh.materials.size()) + " materials");
  if (mesh.boundary_ids.size() != mesh.boundary_facets.size())
    throw Error("mesh has " + std::to_string(mesh.boundary_facets.size()) +
                " boundary facets but " + std::to_string(mesh.boundary_ids.size()) +
                " boundary ids");
  if (n_vertices > std::numeric_limits<unsigned int>::max())
    throw Error("mesh has too many vertices for deal.II");

  std::vector<dealii::Point<dim>> vertices(n_vertices);
  for (std::size_t v = 0; v < n_vertices; ++v)
    for (int d = 0; d < dim; ++d)
      vertices[v][d] = mesh.vertices[v][d];

  std::vector<dealii::CellData<dim>> cells(n_cells, dealii::CellData<dim>(nv));
  for (std::size_t c = 0; c < n_cells; ++c) {
    const Label label = mesh.materials[c];
    if (label < 0 || static_cast<std::uint64_t>(label) >= dealii::numbers::invalid_material_id)
      throw Error("label " + std::to_string(label) + " cannot be a deal.II material_id (0 .. " +
                  std::to_string(dealii::numbers::invalid_material_id - 1) + ")");
    for (int i = 0; i < nv; ++i) {
      const std::uint32_t v = mesh.cells[c][i];
      if (v >= n_vertices)
        throw Error("cell " + std::to_string(c) + " has vertex index " + std::to_string(v) +
                    " but the mesh has " + std::to_string(n_vertices) + " vertices");
      cells[c].vertices[i] = v;
    }
    // The corner Jacobians deal.II's distorted-cell check computes, and those at the edge
    // midpoints, face centres and the centre: the children of one refinement are valid too.
    const double jacobian = cube_min_subcell_jacobian<dim, double>(cell_points(mesh, c));
    if (!(jacobian > 0.))
      throw Error("cell " + std::to_string(c) + " (material " + std::to_string(label) +
                  ") has a Jacobian " + number(jacobian) +
                  " <= 0 at a corner, edge midpoint, face centre or its centre: inverted, flat, "
                  "or folded (its children after one refinement would invert)");
    cells[c].material_id = static_cast<dealii::types::material_id>(label);
  }
  dealii::GridTools::consistently_order_cells(cells);

  std::unordered_map<Key<nf>, std::size_t, KeyHash<nf>> facet_of;
  facet_of.reserve(mesh.boundary_facets.size());
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f) {
    Key<nf> key = mesh.boundary_facets[f];
    for (const std::uint32_t v : key)
      if (v >= n_vertices)
        throw Error("boundary facet " + std::to_string(f) + " has vertex index " +
                    std::to_string(v) + " but the mesh has " + std::to_string(n_vertices) +
                    " vertices");
    if (mesh.boundary_ids[f] == dealii::numbers::internal_face_boundary_id)
      throw Error("boundary id " + std::to_string(mesh.boundary_ids[f]) +
                  " is reserved by deal.II for interior faces");
    std::sort(key.begin(), key.end());
    if (!facet_of.emplace(key, f).second)
      throw Error("boundary facet " + list<nf>(mesh.boundary_facets[f]) + " is listed twice");
  }

  tria.clear();
  try {
    tria.create_triangulation(vertices, cells, dealii::SubCellData());
  } catch (const std::exception& e) {
    throw Error("deal.II cannot build a triangulation from the mesh: " + one_line(e.what()));
  }
  std::vector<dealii::CellData<dim>>().swap(cells);
  std::vector<dealii::Point<dim>>().swap(vertices);

  // Level 0 holds every coarse cell, also on a distributed triangulation (where some are
  // artificial), so every rank sets every boundary id.
  std::size_t n_matched = 0;
  for (const auto& cell : tria.cell_iterators_on_level(0))
    for (const unsigned int f : cell->face_indices()) {
      const auto face = cell->face(f);
      if (!face->at_boundary())
        continue;
      Key<nf> key;
      for (int i = 0; i < nf; ++i)
        key[i] = face->vertex_index(i);
      std::sort(key.begin(), key.end());
      const auto it = facet_of.find(key);
      if (it == facet_of.end())
        throw Error("boundary face " + list<nf>(key) + " of cell " + std::to_string(cell->index()) +
                    " (material " + std::to_string(cell->material_id()) +
                    ") is not in the mesh's boundary facets: the mesh is not closed");
      face->set_boundary_id(mesh.boundary_ids[it->second]);
      ++n_matched;
    }
  if (n_matched != mesh.boundary_facets.size())
    throw Error(std::to_string(mesh.boundary_facets.size() -
                               std::min(n_matched, mesh.boundary_facets.size())) +
                " listed boundary facets are not boundary faces of the cells");
}

template <int dim>
CubeMesh<dim> cube_mesh_from_dealii(const dealii::Triangulation<dim>& tria) {
  constexpr int nv = CubeMesh<dim>::vertices_per_cell, nf = CubeMesh<dim>::vertices_per_facet;
  CubeMesh<dim> mesh;
  const auto& vertices = tria.get_vertices();
  constexpr std::uint32_t unused = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> new_index(vertices.size(), unused);
  for (const auto& cell : tria.active_cell_iterators()) {
    if (cell->reference_cell() != dealii::ReferenceCells::get_hypercube<dim>())
      throw Error("deal.II cell " + std::to_string(cell->index()) + " is not a " +
                  (dim == 3 ? "hexahedron" : "quadrilateral"));
    for (const unsigned int v : cell->vertex_indices())
      new_index[cell->vertex_index(v)] = 0;
  }
  for (std::size_t v = 0; v < vertices.size(); ++v)
    if (new_index[v] != unused) {
      new_index[v] = static_cast<std::uint32_t>(mesh.vertices.size());
      Point<dim> p;
      for (int d = 0; d < dim; ++d)
        p[d] = vertices[v][d];
      mesh.vertices.push_back(p);
    }
  for (const auto& cell : tria.active_cell_iterators()) {
    typename CubeMesh<dim>::Cell c;
    for (int i = 0; i < nv; ++i)
      c[i] = new_index[cell->vertex_index(i)];
    if (cell->material_id() > static_cast<unsigned int>(std::numeric_limits<Label>::max()))
      throw Error("deal.II material_id " + std::to_string(cell->material_id()) +
                  " is no labelmesh label");
    mesh.cells.push_back(c);
    mesh.materials.push_back(static_cast<Label>(cell->material_id()));
    for (const unsigned int f : cell->face_indices()) {
      const auto face = cell->face(f);
      if (!face->at_boundary())
        continue;
      // Face f of a deal.II hypercube is face f of cube_faces(), whose cyclic order is outward.
      typename CubeMesh<dim>::Facet facet;
      for (int i = 0; i < nf; ++i)
        facet[i] = c[cube_faces<dim>()[f][i]];
      mesh.boundary_facets.push_back(facet);
      mesh.boundary_ids.push_back(face->boundary_id());
    }
  }
  return mesh;
}

template void to_dealii(const CubeMesh<2>&, dealii::Triangulation<2>&);
template void to_dealii(const CubeMesh<3>&, dealii::Triangulation<3>&);
template CubeMesh<2> cube_mesh_from_dealii(const dealii::Triangulation<2>&);
template CubeMesh<3> cube_mesh_from_dealii(const dealii::Triangulation<3>&);
template void to_dealii(const SimplexMesh<2>&, dealii::Triangulation<2>&);
template void to_dealii(const SimplexMesh<3>&, dealii::Triangulation<3>&);
template SimplexMesh<2> from_dealii(const dealii::Triangulation<2>&);
template SimplexMesh<3> from_dealii(const dealii::Triangulation<3>&);

} // namespace labelmesh
