#include "mesher/dealii/mesh_per_rank.h"

#include "mesher/elements/simplex_measure.h"

#include <deal.II/base/mpi.h>
#include <deal.II/grid/cell_id.h>
#include <deal.II/grid/reference_cell.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_description.h>
#include <deal.II/grid/tria_iterator.h>

#include <algorithm>
#include <limits>
#include <map>

namespace labelmesh {

namespace {

// Every rank calls this at the same point with its own error (empty: none); if any rank has
// one, every rank throws the lowest rank's, so that no rank waits in a later collective.
void agree_on_errors(const MPI_Comm comm, const std::string& error) {
  const std::vector<std::string> errors = dealii::Utilities::MPI::all_gather(comm, error);
  for (unsigned int r = 0; r < errors.size(); ++r)
    if (!errors[r].empty())
      throw Error(errors.size() > 1 && errors[r] == error
                      ? errors[r]
                      : "rank " + std::to_string(r) + ": " + errors[r]);
}

template <typename Body>
void on_every_rank(const MPI_Comm comm, const Body& body) {
  std::string error;
  try {
    body();
  } catch (const std::exception& e) {
    error = e.what();
    if (error.empty())
      error = "unknown error";
  }
  agree_on_errors(comm, error);
}

// This rank's part of the description: its owned cells, the ghost cells that share a vertex
// with them, and the vertices of both, in the whole mesh's order.
template <int dim>
dealii::TriangulationDescription::Description<dim, dim>
describe(const SimplexSlabMesh<dim>& slab, const MPI_Comm comm, const unsigned int rank,
         const std::vector<std::size_t>& first_cell_of_rank, PerRankMeshReport& report) {
  const SimplexMesh<dim>& mesh = slab.mesh;
  const IndexRange owned = slab.cells_owned;
  std::vector<char> near_owned(mesh.n_vertices(), 0);
  for (std::size_t c = owned.begin; c < owned.end; ++c)
    for (const auto v : mesh.cells[c])
      near_owned[v] = 1;
  std::vector<char> included(mesh.n_cells(), 0);
  std::vector<unsigned int> local(mesh.n_vertices(), dealii::numbers::invalid_unsigned_int);
  for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
    bool relevant = c >= owned.begin && c < owned.end;
    for (const auto v : mesh.cells[c])
      relevant = relevant || near_owned[v];
    if (!relevant)
      continue;
    included[c] = 1;
    for (const auto v : mesh.cells[c])
      local[v] = 0;
  }

  dealii::TriangulationDescription::Description<dim, dim> description;
  description.comm = comm;
  description.settings = dealii::TriangulationDescription::Settings::default_setting;
  description.smoothing = dealii::Triangulation<dim>::none;
  unsigned int n_local = 0;
  for (std::size_t v = 0; v < mesh.n_vertices(); ++v)
    if (local[v] == 0) {
      local[v] = n_local++;
      dealii::Point<dim> x;
      for (int d = 0; d < dim; ++d)
        x[d] = mesh.vertices[v][d];
      description.coarse_cell_vertices.push_back(x);
    }

  // Boundary facets by their sorted vertices; boundary ids go to the faces they cover.
  std::map<std::array<std::uint32_t, dim>, BoundaryId> boundary;
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f) {
    auto key = mesh.boundary_facets[f];
    std::sort(key.begin(), key.end());
    boundary.emplace(key, mesh.boundary_ids[f]);
  }
  const dealii::ReferenceCell simplex = dealii::ReferenceCells::get_simplex<dim>();

  description.cell_infos.resize(1);
  for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
    if (!included[c])
      continue;
    const Label label = mesh.materials[c];
    if (label < 0 || std::uint64_t(label) >= dealii::numbers::invalid_material_id)
      throw Error("label " + std::to_string(label) + " cannot be a deal.II material_id");
    std::array<Point<dim>, dim + 1> x;
    for (int k = 0; k <= dim; ++k)
      x[k] = mesh.vertices[mesh.cells[c][k]];
    if (!(simplex_measure<dim>(x) > 0))
      throw Error("a cell of this rank's slab is inverted or flat");

    dealii::CellData<dim> cell(dim + 1);
    for (int k = 0; k <= dim; ++k)
      cell.vertices[k] = local[mesh.cells[c][k]];
    cell.material_id = dealii::types::material_id(label);
    cell.manifold_id = dealii::numbers::flat_manifold_id;
    description.coarse_cells.push_back(cell);

    // The whole mesh's cell number: lower ghosts are the previous rank's last cells, upper
    // ghosts the next rank's first ones.
    std::size_t id;
    unsigned int owner = rank;
    if (c < owned.begin) {
      id = first_cell_of_rank[rank] - owned.begin + c;
      owner = rank - 1;
    } else if (c < owned.end)
      id = first_cell_of_rank[rank] + (c - owned.begin);
    else {
      id = first_cell_of_rank[rank + 1] + (c - owned.end);
      owner = rank + 1;
    }
    (owner == rank ? report.owned_cells : report.ghost_cells) += 1;
    description.coarse_cell_index_to_coarse_cell_id.push_back(dealii::types::coarse_cell_id(id));

    dealii::TriangulationDescription::CellData<dim> info;
    info.id = dealii::CellId(dealii::types::coarse_cell_id(id), {}).template to_binary<dim>();
    info.subdomain_id = owner;
    info.level_subdomain_id = dealii::numbers::invalid_subdomain_id;
    info.manifold_id = dealii::numbers::flat_manifold_id;
    std::fill(info.manifold_line_ids.begin(), info.manifold_line_ids.end(),
              dealii::numbers::flat_manifold_id);
    std::fill(info.manifold_quad_ids.begin(), info.manifold_quad_ids.end(),
              dealii::numbers::flat_manifold_id);
    for (const unsigned int f : simplex.face_indices()) {
      std::array<std::uint32_t, dim> key;
      for (int k = 0; k < dim; ++k)
        key[k] = mesh.cells[c][simplex.face_to_cell_vertices(f, k, 1)];
      std::sort(key.begin(), key.end());
      const auto it = boundary.find(key);
      if (it != boundary.end())
        info.boundary_ids.emplace_back(f, dealii::types::boundary_id(it->second));
    }
    description.cell_infos[0].push_back(info);
  }
  return description;
}

} // namespace

template <int dim>
PerRankMeshReport mesh_per_rank(const LabelVolume<dim>& volume, const MeshingParameters& parameters,
                                dealii::parallel::fullydistributed::Triangulation<dim>& tria,
                                PhaseLog* log) {
  const MPI_Comm comm = tria.get_communicator();
  const unsigned int rank = dealii::Utilities::MPI::this_mpi_process(comm);
  const unsigned int n_ranks = dealii::Utilities::MPI::n_mpi_processes(comm);
  PerRankMeshReport report;

  // 1. This rank's slab, meshed again with a wider margin until every rank's repair ended
  //    within it (lattice_slab.h): then the cells are the whole mesh's.
  SimplexSlabMesh<dim> slab;
  // Enough for the two repair rounds label maps usually take (Brodmann at 1 and 2 mm: 2 and 1).
  std::size_t margin = 6;
  for (;;) {
    ++report.attempts;
    on_every_rank(comm, [&] {
      if (tria.n_active_cells() != 0)
        throw Error("mesh_per_rank needs an empty triangulation");
      report.slab = partition_into_slabs(volume, parameters, n_ranks, 1, margin)[rank];
      report.slab.ghost_layers = 1; // a unit's elements share vertices with the next layer's only
      report.build = {};
      slab = {};
      slab = mesh_simplex_slab(volume, parameters, report.slab, log, &report.build);
    });
    report.repair_rounds = dealii::Utilities::MPI::max(slab.repair_rounds, comm);
    if (margin_suffices(report.slab, report.repair_rounds))
      break;
    margin = report.repair_rounds + 3 + report.slab.ghost_layers;
    if (log)
      log->note("repair rounds reach beyond the slabs' margins: meshing again with " +
                std::to_string(margin) + " layers");
  }

  // 2. Coarse cell ids: the ranks' owned cells in slab order, as in the whole mesh.
  const std::vector<std::size_t> counts =
      dealii::Utilities::MPI::all_gather(comm, slab.cells_owned.size());
  std::vector<std::size_t> first_cell_of_rank(n_ranks + 1, 0);
  for (unsigned int r = 0; r < n_ranks; ++r)
    first_cell_of_rank[r + 1] = first_cell_of_rank[r] + counts[r];
  report.global_cells = first_cell_of_rank[n_ranks];

  // 3. The description, and the triangulation.
  dealii::TriangulationDescription::Description<dim, dim> description;
  on_every_rank(comm, [&] {
    if (report.global_cells == 0)
      throw Error("the mesh has no cells");
    if (report.global_cells >= std::numeric_limits<dealii::types::coarse_cell_id>::max())
      throw Error("the mesh has more cells than deal.II's coarse cell ids count");
    if (slab.cells_owned.size() == 0)
      throw Error("its slab (grid-point layers " + std::to_string(report.slab.begin) + " to " +
                  std::to_string(report.slab.end) + ") has no elements; use fewer ranks");
    description = describe(slab, comm, rank, first_cell_of_rank, report);
  });
  const std::size_t owned_boundary = slab.boundary_owned.size();
  slab = {}; // the description has all that is needed
  tria.create_triangulation(description);

  // 4. deal.II's view: positive cells, and boundary faces exactly where the mesh has facets.
  on_every_rank(comm, [&] {
    std::size_t at_boundary = 0;
    for (const auto& cell : tria.active_cell_iterators()) {
      if (!cell->is_locally_owned())
        continue;
      if (!(cell->measure() > 0))
        throw Error("deal.II cell " + cell->id().to_string() + " has measure <= 0");
      for (const unsigned int f : cell->face_indices())
        at_boundary += cell->face(f)->at_boundary();
    }
    if (at_boundary != owned_boundary)
      throw Error("the slab's cells have " + std::to_string(at_boundary) +
                  " boundary faces but the mesh lists " + std::to_string(owned_boundary) +
                  " boundary facets: the mesh is not closed");
  });
  return report;
}

template PerRankMeshReport mesh_per_rank<2>(const LabelVolume<2>&, const MeshingParameters&,
                                            dealii::parallel::fullydistributed::Triangulation<2>&,
                                            PhaseLog*);
template PerRankMeshReport mesh_per_rank<3>(const LabelVolume<3>&, const MeshingParameters&,
                                            dealii::parallel::fullydistributed::Triangulation<3>&,
                                            PhaseLog*);

} // namespace labelmesh
