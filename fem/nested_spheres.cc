#include "fem/nested_spheres.h"

#include "fem/mesh.h"
#include "fem/poisson.h"
#include "mesher/dealii/to_dealii.h"
#include "mesher/pipeline/make_hex_mesh.h"
#include "mesher/pipeline/make_tet_mesh.h"
#include "mesher/volume/phantoms.h"

#include <deal.II/base/function.h>
#include <deal.II/base/timer.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_iterator.h>

#include <thread>

namespace labelmesh::fem {

using dealii::types::material_id;

double NestedSpheres::value(const double r, const material_id m) const {
  const double a = r_core, R = r_shell;
  if (m == 1)
    return (a * a - r * r) / (6 * k_core) + (R * R - a * a) / (6 * k_shell);
  return (R * R - r * r) / (6 * k_shell);
}

PiecewiseSolution<3> NestedSpheres::exact() const {
  PiecewiseSolution<3> s;
  s.n_components = 1;
  const NestedSpheres p = *this;
  s.value = [p](const dealii::Point<3>& x, const material_id m, unsigned int) {
    return p.value(x.norm(), m);
  };
  s.gradient = [p](const dealii::Point<3>& x, const material_id m, unsigned int) {
    return dealii::Tensor<1, 3>(-x / (3 * (m == 1 ? p.k_core : p.k_shell)));
  };
  return s;
}

std::string to_string(const ImageForm form) {
  return form == ImageForm::soft ? "soft" : "binary";
}

std::string to_string(const MeshKind kind) {
  switch (kind) {
  case MeshKind::labelmesh:
    return "labelmesh";
  case MeshKind::labelmesh_hex:
    return "labelmesh-hex";
  default:
    return "staircase";
  }
}

std::unique_ptr<dealii::Triangulation<3>>
nested_spheres_triangulation(const unsigned int n, const ImageForm form, const MeshKind kind,
                             const MPI_Comm comm, const NestedSpheres& geometry,
                             const bool improve) {
  return make_triangulation<3>(comm, [&](dealii::Triangulation<3>& tria) {
    const LabelVolume<3> volume =
        phantoms::nested_spheres<3>(n, geometry.r_core, geometry.r_shell, form == ImageForm::soft);
    if (kind == MeshKind::labelmesh) {
      TetMeshParameters parameters; // the defaults: labels 1 and 2, fractions used as given
      parameters.meshing.threads = std::max(1u, std::thread::hardware_concurrency());
      parameters.improve = improve;
      parameters.improvement.length_scale = 1.0 / n;
      to_dealii(make_tet_mesh(volume, parameters).mesh, tria);
    } else if (kind == MeshKind::labelmesh_hex) {
      HexMeshParameters parameters;
      parameters.meshing.threads = std::max(1u, std::thread::hardware_concurrency());
      to_dealii(make_hex_mesh(volume, parameters).mesh, tria);
    } else
      voxel_hex_mesh<3>(volume, {1, 2}, tria);
  });
}

namespace {

// k per material, f = 1, and the shell branch at every boundary id of tria.
PoissonSettings<3> nested_spheres_settings(const dealii::Triangulation<3>& tria,
                                           const NestedSpheres& problem) {
  PoissonSettings<3> settings;
  settings.conductivity =
      MaterialTable("Conductivity", {{1, problem.k_core}, {2, problem.k_shell}});
  settings.source = std::make_shared<dealii::Functions::ConstantFunction<3>>(1.0);
  // Every boundary face (the surface against the unmeshed background, id 6; box faces if the
  // spheres reached them) gets the shell branch at the DoF's radius.
  const auto outer = std::make_shared<dealii::ScalarFunctionFromFunctionObject<3>>(
      [problem](const dealii::Point<3>& x) { return problem.value(x.norm(), 2); });
  std::set<dealii::types::boundary_id> ids;
  for (const auto& cell : tria.active_cell_iterators())
    if (cell->is_locally_owned())
      for (const auto& face : cell->face_iterators())
        if (face->at_boundary())
          ids.insert(face->boundary_id());
  ids = dealii::Utilities::MPI::compute_set_union(ids, tria.get_communicator());
  for (const auto id : ids)
    settings.dirichlet[id] = outer;
  return settings;
}

} // namespace

CycleOutput solve_nested_spheres_cycle(const dealii::Triangulation<3>& tria,
                                       const NestedSpheres& problem, const bool kelly) {
  Poisson<3> poisson(tria, nested_spheres_settings(tria, problem));
  CycleOutput out;
  out.n_dofs = poisson.n_dofs();
  out.solve_seconds = poisson.run().seconds;
  dealii::Timer timer;
  out.indicators = kelly ? poisson.kelly_indicators() : poisson.flux_jump_indicators();
  out.estimate = std::sqrt(
      dealii::Utilities::MPI::sum(double(out.indicators.norm_sqr()), poisson.communicator()));
  out.estimate_seconds = timer.wall_time();
  const ErrorNorms e = poisson.error(problem.exact());
  out.l2_error = e.l2;
  out.h1_error = e.h1_seminorm;
  return out;
}

SphereResult solve_nested_spheres(const dealii::Triangulation<3>& tria,
                                  const NestedSpheres& problem, const unsigned int degree,
                                  const SolverSettings& solver, const std::string& output) {
  dealii::Timer timer;
  PoissonSettings<3> settings = nested_spheres_settings(tria, problem);
  settings.degree = degree;
  settings.solver = solver;

  Poisson<3> poisson(tria, settings);
  SphereResult result;
  result.solve = poisson.run();
  const ErrorNorms e = poisson.error(problem.exact());
  result.n_cells = n_global_cells(tria);
  result.n_dofs = poisson.n_dofs();
  result.l2 = e.l2;
  result.h1 = e.h1_seminorm;

  // Vertices that touch a core cell and a shell cell: the interface layer. Ghost cells cover the
  // vertex neighbours of owned cells, so this is complete for owned cells on every rank.
  std::vector<unsigned char> touches(tria.n_vertices(), 0);
  for (const auto& cell : tria.active_cell_iterators())
    if (!cell->is_artificial())
      for (const unsigned int v : cell->vertex_indices())
        touches[cell->vertex_index(v)] |= cell->material_id() == 1 ? 1 : 2;
  std::vector<unsigned char> on_boundary(tria.n_vertices(), 0);
  for (const auto& cell : tria.active_cell_iterators())
    if (!cell->is_artificial())
      for (const auto& face : cell->face_iterators())
        if (face->at_boundary())
          for (const unsigned int v : face->vertex_indices())
            on_boundary[face->vertex_index(v)] = 1;
  double l2_interface = 0, h1_interface = 0, l2_boundary = 0, h1_boundary = 0;
  for (const auto& cell : tria.active_cell_iterators())
    if (cell->is_locally_owned()) {
      bool interface = false, boundary = false;
      for (const unsigned int v : cell->vertex_indices()) {
        interface |= touches[cell->vertex_index(v)] == 3;
        boundary |= on_boundary[cell->vertex_index(v)] != 0;
      }
      const auto i = cell->active_cell_index();
      if (interface) {
        l2_interface += e.l2_squared_per_cell[i];
        h1_interface += e.h1_squared_per_cell[i];
      }
      if (boundary) {
        l2_boundary += e.l2_squared_per_cell[i];
        h1_boundary += e.h1_squared_per_cell[i];
      }
    }
  const MPI_Comm comm = tria.get_communicator();
  result.l2_share_interface = dealii::Utilities::MPI::sum(l2_interface, comm) / (e.l2 * e.l2);
  result.h1_share_interface =
      dealii::Utilities::MPI::sum(h1_interface, comm) / (e.h1_seminorm * e.h1_seminorm);
  result.l2_share_boundary = dealii::Utilities::MPI::sum(l2_boundary, comm) / (e.l2 * e.l2);
  result.h1_share_boundary =
      dealii::Utilities::MPI::sum(h1_boundary, comm) / (e.h1_seminorm * e.h1_seminorm);
  result.seconds = timer.wall_time();
  if (!output.empty()) {
    dealii::Vector<float> l2(e.l2_squared_per_cell), h1(e.h1_squared_per_cell);
    for (auto& x : l2)
      x = std::sqrt(x);
    for (auto& x : h1)
      x = std::sqrt(x);
    poisson.write_vtu(output,
                      {{"l2_error", l2}, {"h1_error", h1}, {"kelly", poisson.kelly_indicators()}});
  }
  return result;
}

} // namespace labelmesh::fem
