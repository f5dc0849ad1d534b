#include "fem/mesh.h"

#include "mesher/dealii/huge_page_heap_on_ranks.h"
#include "mesher/dealii/mesh_per_rank.h"
#include "mesher/dealii/to_dealii.h"
#include "mesher/parameters/declare_parameters.h"
#include "mesher/pipeline/make_tet_mesh.h"
#include "mesher/volume/crop_volume.h"
#include "mesher/volume/read_label_volume.h"

#include <deal.II/base/mpi.h>
#include <deal.II/distributed/fully_distributed_tria.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/grid/grid_tools.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_description.h>
#include <deal.II/grid/tria_iterator.h>

#include <filesystem>
#include <iostream>
#include <optional>
#include <thread>
#include <unordered_map>

namespace labelmesh::fem {

void MeshSettings::add_parameters(ParameterTable& table) {
  table.enter_subsection("Input");
  table.add_parsed("Image", input,
                   "Label map to mesh (NIfTI, NRRD, MetaImage, MRC, TIFF, VTK, GIPL, MINC, MGH)",
                   "input", [this](const std::string& text) {
                     input = text;
                     return std::string();
                   });
  table.add_parsed("Crop", "",
                   "Voxel index box i0,j0,k0,i1,j1,k1 (half open) to mesh (empty: the image)",
                   "crop", [this](const std::string& text) -> std::string {
                     std::vector<std::size_t> box;
                     for (const auto& piece : dealii::Utilities::split_string_list(text, ',')) {
                       if (piece.empty())
                         continue;
                       std::size_t used = 0;
                       long v = -1;
                       try {
                         v = std::stol(piece, &used);
                       } catch (const std::exception&) {
                         used = 0;
                       }
                       if (used != piece.size() || v < 0)
                         return "crop index '" + piece + "' is not a non-negative integer";
                       box.push_back(std::size_t(v));
                     }
                     if (!box.empty() && box.size() != 6)
                       return "Crop needs 6 indices i0,j0,k0,i1,j1,k1";
                     crop = box;
                     return "";
                   });
  table.leave_subsection();
  table.enter_subsection("Mesh");
  declare_parameters(table, meshing);
  table.leave_subsection();
  table.enter_subsection("Improvement");
  table.add("Improve", improve,
            "Run labelmesh's tetrahedral improvement stage after meshing (as labelmesh mesh does)",
            "improve");
  declare_parameters(table, improvement);
  table.leave_subsection();
}

void MeshSettings::resolve_input(const std::string& search_root) {
  if (!input.empty() && !std::filesystem::path(input).is_absolute() &&
      !std::filesystem::exists(input) && !search_root.empty())
    input = (std::filesystem::path(search_root) / input).string();
}

namespace {

LabelVolume<3> read_cropped(const MeshSettings& settings) {
  LabelVolume<3> volume = read_label_volume<3>(settings.input);
  if (!settings.crop.empty())
    volume = crop_volume<3>(volume, {{settings.crop[0], settings.crop[1], settings.crop[2]}},
                            {{settings.crop[3], settings.crop[4], settings.crop[5]}});
  return volume;
}

} // namespace

TetMesh mesh_label_map(const MeshSettings& settings, const bool verbose) {
  const LabelVolume<3> volume = read_cropped(settings);
  TetMeshParameters parameters;
  parameters.meshing = settings.meshing;
  parameters.improve = settings.improve;
  parameters.improvement = settings.improvement;
  auto [mesh, report] = make_tet_mesh(volume, parameters);
  if (verbose)
    std::cout << "  labelmesh: " << volume.size[0] << " x " << volume.size[1] << " x "
              << volume.size[2] << " voxels -> " << mesh.n_cells() << " tetrahedra, "
              << mesh.n_vertices() << " vertices, leaf size " << report.build.leaf_size
              << (settings.improve ? ", improved" : "") << std::endl;
  return std::move(mesh);
}

template <int dim>
std::unique_ptr<dealii::Triangulation<dim>>
make_triangulation(const MPI_Comm comm,
                   const std::function<void(dealii::Triangulation<dim>&)>& generate) {
  const unsigned int n_ranks = dealii::Utilities::MPI::n_mpi_processes(comm);
  if (n_ranks == 1) {
    auto tria = std::make_unique<dealii::Triangulation<dim>>();
    generate(*tria);
    return tria;
  }
  // One group of all ranks: only the group's root (rank 0) builds the serial mesh. An Error
  // thrown there (bad input) must reach every rank, or the others would wait forever.
  std::string error;
  const auto description =
      dealii::TriangulationDescription::Utilities::create_description_from_triangulation_in_groups<
          dim, dim>(
          [&](dealii::Triangulation<dim>& serial) {
            try {
              generate(serial);
              if (serial.n_active_cells() == 0)
                error = "the mesh has no cells";
            } catch (const std::exception& e) {
              error = e.what();
            }
            // deal.II cannot describe an empty triangulation: hand it one cube, and raise the
            // error on every rank below.
            if (!error.empty()) {
              serial.clear();
              dealii::GridGenerator::hyper_cube(serial);
            }
          },
          [&](dealii::Triangulation<dim>& serial, const MPI_Comm, const unsigned int) {
            if (error.empty())
              dealii::GridTools::partition_triangulation(n_ranks, serial);
          },
          comm, int(n_ranks));
  error = dealii::Utilities::MPI::broadcast(comm, error, 0);
  if (!error.empty())
    throw Error(error);
  auto tria = std::make_unique<dealii::parallel::fullydistributed::Triangulation<dim>>(comm);
  tria->create_triangulation(description);
  return tria;
}

std::unique_ptr<dealii::Triangulation<3>>
label_map_triangulation(const MPI_Comm comm, const MeshSettings& settings, const bool verbose) {
  const unsigned int n_ranks = dealii::Utilities::MPI::n_mpi_processes(comm);
  // Meshing, deal.II and the solver take fewer page faults on huge pages.
  reserve_huge_page_heap_on_ranks(comm);
  if ((n_ranks == 1 && settings.improvement.slabs == 0) || settings.meshing.adaptivity.enabled)
    return make_triangulation<3>(comm, [&](dealii::Triangulation<3>& tria) {
      to_dealii(mesh_label_map(settings, verbose), tria);
    });
  auto tria = std::make_unique<dealii::parallel::fullydistributed::Triangulation<3>>(comm);
  std::optional<LabelVolume<3>> volume;
  std::string error;
  try {
    volume = read_cropped(settings);
  } catch (const std::exception& e) {
    error = e.what();
  }
  // The same file on every rank gives the same error on every rank; mesh_per_rank agrees on
  // its own errors.
  if (dealii::Utilities::MPI::max(int(!error.empty()), comm))
    throw Error(error.empty() ? "another rank could not read " + settings.input : error);
  PerRankImprovement improvement;
  improvement.improve = settings.improve;
  improvement.parameters = settings.improvement;
  improvement.parameters.threads = settings.meshing.threads;
  const auto size = volume->size;
  const PerRankMeshReport report =
      mesh_per_rank(std::move(*volume), settings.meshing, *tria, nullptr, improvement);
  if (verbose) {
    const std::size_t most = dealii::Utilities::MPI::max(report.owned_cells, comm);
    const double worst = dealii::Utilities::MPI::min(report.min_dihedral, comm);
    const double below_25 = double(dealii::Utilities::MPI::sum(report.cells_below_25, comm));
    if (dealii::Utilities::MPI::this_mpi_process(comm) == 0) {
      std::cout << "  labelmesh: " << size[0] << " x " << size[1] << " x " << size[2]
                << " voxels -> " << report.global_cells << " tetrahedra meshed per rank (at most "
                << most << " on one rank), leaf size " << report.build.leaf_size;
      if (settings.improve)
        std::cout << ", improved in "
                  << (settings.improvement.slabs ? settings.improvement.slabs : n_ranks)
                  << " slabs (smallest dihedral angle " << worst << " degrees, "
                  << 100 * below_25 / double(report.global_cells) << "% below 25)";
      std::cout << std::endl;
    }
  }
  return tria;
}

template <int dim>
void voxel_hex_mesh(const LabelVolume<dim>& volume, const std::set<Label>& labels,
                    dealii::Triangulation<dim>& tria) {
  constexpr unsigned int n_corners = 1u << dim;
  std::array<std::size_t, dim> corner_size;
  for (int d = 0; d < dim; ++d)
    corner_size[d] = volume.size[d] + 1;
  const auto corner_index = [&](const std::array<std::size_t, dim>& c) {
    std::size_t index = 0;
    for (int d = dim - 1; d >= 0; --d)
      index = index * corner_size[d] + c[d];
    return index;
  };
  // A mirroring direction matrix would invert the lexicographic cells: swap along x then.
  const bool mirrored = volume.direction.determinant() < 0;

  std::unordered_map<std::size_t, unsigned int> vertex_of_corner;
  std::vector<dealii::Point<dim>> vertices;
  std::vector<dealii::CellData<dim>> cells;
  std::vector<std::size_t> cell_voxel;
  for (std::size_t p = 0; p < volume.n_points(); ++p) {
    if (labels.count(volume.labels[p]) == 0)
      continue;
    std::array<std::size_t, dim> i;
    std::size_t rest = p;
    for (int d = 0; d < dim; ++d) {
      i[d] = rest % volume.size[d];
      rest /= volume.size[d];
    }
    dealii::CellData<dim> cell(n_corners);
    for (unsigned int v = 0; v < n_corners; ++v) {
      std::array<std::size_t, dim> c;
      for (int d = 0; d < dim; ++d)
        c[d] = i[d] + ((v >> d) & 1u);
      if (mirrored)
        c[0] = i[0] + 1 - ((v >> 0) & 1u);
      const std::size_t key = corner_index(c);
      auto [it, inserted] = vertex_of_corner.emplace(key, unsigned(vertices.size()));
      if (inserted) {
        Point<dim> index_coordinates;
        for (int d = 0; d < dim; ++d)
          index_coordinates[d] = double(c[d]) - 0.5;
        const Point<dim> x = volume.to_world(index_coordinates);
        dealii::Point<dim> q;
        for (int d = 0; d < dim; ++d)
          q[d] = x[d];
        vertices.push_back(q);
      }
      cell.vertices[v] = it->second;
    }
    cell.material_id = dealii::types::material_id(volume.labels[p]);
    cells.push_back(cell);
    cell_voxel.push_back(p);
  }
  if (cells.empty())
    throw Error("voxel_hex_mesh: no voxel carries one of the requested labels");
  tria.clear();
  tria.create_triangulation(vertices, cells, dealii::SubCellData());

  // Boundary ids from the voxel neighbour across each face (face 2d + s is the -/+ side of axis
  // d in the reference cell, which is index axis d, mirrored for x if the direction mirrors).
  for (const auto& cell : tria.active_cell_iterators()) {
    const std::size_t p = cell_voxel[cell->index()];
    std::array<std::ptrdiff_t, dim> i;
    std::size_t rest = p;
    for (int d = 0; d < dim; ++d) {
      i[d] = std::ptrdiff_t(rest % volume.size[d]);
      rest /= volume.size[d];
    }
    for (const unsigned int f : cell->face_indices()) {
      if (!cell->face(f)->at_boundary())
        continue;
      const int d = int(f / 2);
      int side = int(f % 2);
      if (mirrored && d == 0)
        side = 1 - side;
      auto n = i;
      n[d] += side ? 1 : -1;
      if (n[d] < 0 || n[d] >= std::ptrdiff_t(volume.size[d]))
        cell->face(f)->set_boundary_id(dealii::types::boundary_id(2 * d + side));
      else
        cell->face(f)->set_boundary_id(label_surface_boundary_id);
    }
  }
}

template <int dim>
std::set<dealii::types::material_id> material_ids(const dealii::Triangulation<dim>& tria) {
  std::set<dealii::types::material_id> ids;
  for (const auto& cell : tria.active_cell_iterators())
    if (cell->is_locally_owned())
      ids.insert(cell->material_id());
  return dealii::Utilities::MPI::compute_set_union(ids, tria.get_communicator());
}

template <int dim>
std::size_t n_global_cells(const dealii::Triangulation<dim>& tria) {
  std::size_t n = 0;
  for (const auto& cell : tria.active_cell_iterators())
    if (cell->is_locally_owned())
      ++n;
  return dealii::Utilities::MPI::sum(n, tria.get_communicator());
}

template std::unique_ptr<dealii::Triangulation<2>>
make_triangulation<2>(const MPI_Comm, const std::function<void(dealii::Triangulation<2>&)>&);
template std::unique_ptr<dealii::Triangulation<3>>
make_triangulation<3>(const MPI_Comm, const std::function<void(dealii::Triangulation<3>&)>&);
template void voxel_hex_mesh<2>(const LabelVolume<2>&, const std::set<Label>&,
                                dealii::Triangulation<2>&);
template void voxel_hex_mesh<3>(const LabelVolume<3>&, const std::set<Label>&,
                                dealii::Triangulation<3>&);
template std::set<dealii::types::material_id> material_ids<2>(const dealii::Triangulation<2>&);
template std::set<dealii::types::material_id> material_ids<3>(const dealii::Triangulation<3>&);
template std::size_t n_global_cells<2>(const dealii::Triangulation<2>&);
template std::size_t n_global_cells<3>(const dealii::Triangulation<3>&);

} // namespace labelmesh::fem
