#include "fem/remeshing_loop.h"

#include "fem/mesh.h"
#include "mesher/dealii/to_dealii.h"
#include "mesher/quality/tet_quality.h"
#include "mesher/volume/label_volume.h"

#include <deal.II/base/mpi.h>
#include <deal.II/base/timer.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_iterator.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <numeric>
#include <sstream>

namespace labelmesh::fem {

void RemeshingLoopSettings::declare_parameters(dealii::ParameterHandler& prm) {
  const RemeshingLoopSettings d;
  prm.enter_subsection("Adaptive loop");
  prm.declare_entry("Cycles", std::to_string(d.cycles), dealii::Patterns::Integer(1),
                    "Meshes at most, cycle 0 included");
  prm.declare_entry("Tolerance", "0", dealii::Patterns::Double(0),
                    "Stop once the error estimate is at most this (0: never)");
  prm.declare_entry("Maximum DoFs", std::to_string(d.max_dofs), dealii::Patterns::Integer(1),
                    "Stop once a cycle has at least this many degrees of freedom");
  prm.declare_entry("Marking", "fixed fraction",
                    dealii::Patterns::Selection("fixed fraction|fixed number"),
                    "fixed fraction: the leaves of largest error holding Refine fraction of the "
                    "squared estimate; fixed number: that fraction of the leaves");
  prm.declare_entry(
      "Refine fraction", "0.5", dealii::Patterns::Double(0, 1),
      "Share of the squared estimate (fixed fraction) or of the leaves (fixed number)");
  prm.declare_entry("Coarsen fraction", "0", dealii::Patterns::Double(0, 1),
                    "The same for merging families of leaves of small error (0: never); never "
                    "coarser than cycle 0's leaves");
  prm.declare_entry("Finest size", "0", dealii::Patterns::Double(0),
                    "Finest leaves the solution may ask for, world units (0: a 64th of a voxel)");
  prm.declare_entry("Output", "", dealii::Patterns::Anything(),
                    "Per cycle OUTPUT-CYCLE.vtu (.pvtu on several ranks); empty: none");
  prm.declare_entry("Convergence table", "", dealii::Patterns::Anything(),
                    "The convergence table as text; empty: none");
  prm.leave_subsection();
}

void RemeshingLoopSettings::parse_parameters(dealii::ParameterHandler& prm) {
  prm.enter_subsection("Adaptive loop");
  cycles = unsigned(prm.get_integer("Cycles"));
  tolerance = prm.get_double("Tolerance");
  max_dofs = static_cast<unsigned long>(prm.get_integer("Maximum DoFs"));
  marking = prm.get("Marking") == "fixed number" ? LeafMarking::fixed_number
                                                 : LeafMarking::fixed_fraction;
  refine_fraction = prm.get_double("Refine fraction");
  coarsen_fraction = prm.get_double("Coarsen fraction");
  finest_size = prm.get_double("Finest size");
  output = prm.get("Output");
  table_file = prm.get("Convergence table");
  prm.leave_subsection();
}

namespace {

// The mesh checks of a cycle's record, from the pipeline's report and the mesh.
template <int dim>
void record_mesh(const LabelVolume<dim>& volume, const TetMeshResult<dim>& result,
                 CycleRecord& record) {
  const auto& report = result.report;
  record.n_cells = result.mesh.n_cells();
  record.conforming = !report.conformity || report.conformity->ok();
  if constexpr (dim == 3) {
    record.min_dihedral = report.quality.figure("min_dihedral").min;
    record.min_liu_joe = report.quality.figure("liu_joe").min;
    const auto& x = result.mesh.vertices;
    for (const auto& t : result.mesh.cells) {
      const TetQuality q = tet_quality(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
      record.cells_below_floors += q.min_dihedral < 10 || q.liu_joe < 0.1;
    }
  } else {
    record.min_dihedral = report.quality.figure("min_angle").min;
    record.min_liu_joe = report.quality.figure("mean_ratio").min;
  }
  double voxel = std::abs(volume.direction.determinant());
  for (int d = 0; d < dim; ++d)
    voxel *= volume.spacing[d];
  // The image's volume of each label: voxel counts, or for soft segmentations the sums of the
  // fractions.
  std::map<Label, double> image_volume;
  if (volume.has_fractions())
    for (std::size_t m = 0; m < volume.fraction_labels.size(); ++m) {
      double sum = 0;
      for (const float f : volume.fractions[m])
        sum += f;
      image_volume[volume.fraction_labels[m]] = sum * voxel;
    }
  else
    for (const auto& [label, count] : count_voxels(volume))
      image_volume[label] = double(count) * voxel;
  for (const auto& [label, material] : report.statistics.materials) {
    const auto it = image_volume.find(label);
    if (it != image_volume.end() && it->second > 0)
      record.max_volume_deviation =
          std::max(record.max_volume_deviation, std::abs(material.volume / it->second - 1));
  }
  int finest = 1 << 20;
  for (std::size_t level = 0; level < report.build.leaves_per_level.size(); ++level)
    if (report.build.leaves_per_level[level] > 0) {
      finest = std::min(finest, report.build.finest_level + int(level));
      record.n_leaves += report.build.leaves_per_level[level];
    }
  record.finest_level = report.build.leaves_per_level.empty() ? 0 : finest;
}

// The mesh fields of a record, from rank 0 to every rank.
void broadcast_mesh_fields(CycleRecord& record, MPI_Comm comm) {
  std::vector<double> fields{double(record.n_cells),      double(record.n_leaves),
                             double(record.finest_level), record.mesh_seconds,
                             record.min_dihedral,         record.min_liu_joe,
                             record.max_volume_deviation, double(record.cells_below_floors),
                             double(record.conforming)};
  fields = dealii::Utilities::MPI::broadcast(comm, fields, 0);
  record.n_cells = std::size_t(fields[0]);
  record.n_leaves = std::size_t(fields[1]);
  record.finest_level = int(fields[2]);
  record.mesh_seconds = fields[3];
  record.min_dihedral = fields[4];
  record.min_liu_joe = fields[5];
  record.max_volume_deviation = fields[6];
  record.cells_below_floors = std::size_t(fields[7]);
  record.conforming = fields[8] != 0;
}

// Meshes on rank 0 (TetMeshResult filled there) and distributes the triangulation.
template <int dim>
std::unique_ptr<dealii::Triangulation<dim>>
mesh_and_distribute(const LabelVolume<dim>& volume, MPI_Comm comm, CycleRecord& record,
                    const std::function<TetMeshResult<dim>()>& make_mesh,
                    const std::function<void(SimplexMesh<dim>&)>& hook) {
  auto tria = make_triangulation<dim>(comm, [&](dealii::Triangulation<dim>& serial) {
    dealii::Timer timer;
    TetMeshResult<dim> result = make_mesh();
    record.mesh_seconds = timer.wall_time();
    record_mesh(volume, result, record);
    if (hook)
      hook(result.mesh);
    to_dealii(result.mesh, serial);
  });
  broadcast_mesh_fields(record, comm);
  return tria;
}

void print_progress(const CycleRecord& r, MPI_Comm comm, const std::string& what) {
  if (dealii::Utilities::MPI::this_mpi_process(comm) != 0)
    return;
  std::ostringstream line;
  line << what << " " << r.cycle << ": " << r.n_leaves << " leaves (finest 2^" << r.finest_level
       << " voxel), " << r.n_cells << " cells in " << std::fixed << std::setprecision(1)
       << r.mesh_seconds << " s, min dihedral " << r.min_dihedral << ", min Liu-Joe "
       << std::setprecision(3) << r.min_liu_joe << ", volumes within " << std::setprecision(2)
       << 100 * r.max_volume_deviation << "%; " << r.n_dofs << " DoFs, solved in "
       << std::setprecision(1) << r.solve_seconds << " s, estimate " << std::scientific
       << std::setprecision(3) << r.estimate;
  if (r.energy_error >= 0)
    line << ", energy error " << r.energy_error;
  if (r.h1_error >= 0)
    line << ", H1 error " << r.h1_error;
  if (r.l2_error >= 0)
    line << ", L2 error " << r.l2_error;
  for (const auto& [name, value] : r.quantities)
    line << ", " << name << " " << value;
  std::cout << line.str() << std::endl;
}

std::string cycle_output(const std::string& output, unsigned int cycle) {
  return output.empty() ? "" : output + "-" + dealii::Utilities::int_to_string(cycle, 2);
}

} // namespace

void record_solution(const CycleOutput& out, CycleRecord& record) {
  record.n_dofs = out.n_dofs;
  record.estimate = out.estimate;
  record.l2_error = out.l2_error.value_or(-1);
  record.h1_error = out.h1_error.value_or(-1);
  record.energy_error = out.energy_error.value_or(-1);
  record.solve_seconds = out.solve_seconds;
  record.estimate_seconds = out.estimate_seconds;
  record.quantities = out.quantities;
}

// The pipeline's parameters for the loop: adaptive, on a lattice finer than the geometry's
// finest leaves. The geometry asks for leaves down to Min size, the lattice goes on down to
// Finest size for the solution.
template <int dim>
TetMeshParameters on_loop_lattice(const TetMeshParameters& mesh, const LabelVolume<dim>& volume,
                                  const RemeshingLoopSettings& settings) {
  TetMeshParameters p = mesh;
  AdaptivityParameters& a = p.meshing.adaptivity;
  a.enabled = true;
  const double voxel = mean_voxel_size(volume);
  const double geometry_finest = a.min_size > 0 ? a.min_size : voxel;
  const double finest = settings.finest_size > 0 ? settings.finest_size : voxel / 64;
  if (finest > geometry_finest * (1 + 1e-9))
    throw Error("Adaptive loop: Finest size is larger than the mesh's Min size");
  a.lattice_size = finest;
  return p;
}

template <int dim>
RemeshingLoop<dim>::RemeshingLoop(const LabelVolume<dim>& volume, const TetMeshParameters& mesh,
                                  const RemeshingLoopSettings& settings, MPI_Comm comm)
    : volume_(volume), mesh_(on_loop_lattice(mesh, volume, settings)), settings_(settings),
      comm_(comm), geometry_(build_label_octree(volume, mesh_.meshing)), octree_(geometry_) {}

template <int dim>
void RemeshingLoop<dim>::run(const CycleSolver<dim>& solve) {
  records_.clear();
  for (unsigned int cycle = 0; cycle < settings_.cycles; ++cycle) {
    CycleRecord record;
    record.cycle = cycle;
    auto tria = mesh_and_distribute<dim>(
        volume_, comm_, record,
        [&] { return make_simplex_mesh_on_octree<dim>(volume_, mesh_, octree_); }, hook_);

    // Each cell goes to the leaf holding its centroid.
    CycleInput<dim> input;
    input.cycle = cycle;
    input.tria = tria.get();
    input.output = cycle_output(settings_.output, cycle);
    input.leaf_level.reinit(tria->n_active_cells());
    std::vector<std::size_t> leaf_of_cell(tria->n_active_cells(), AdaptiveOctree<dim>::none);
    for (const auto& cell : tria->active_cell_iterators())
      if (cell->is_locally_owned()) {
        const dealii::Point<dim> c = cell->center();
        Point<dim> x;
        for (int d = 0; d < dim; ++d)
          x[d] = c[d];
        const std::size_t leaf = leaf_at(octree_, volume_, x);
        leaf_of_cell[cell->active_cell_index()] = leaf;
        if (leaf != AdaptiveOctree<dim>::none)
          input.leaf_level[cell->active_cell_index()] =
              float(octree_.geometry.finest_level + int(octree_.tree.leaves()[leaf].level));
      }

    const CycleOutput output = solve(input);
    record_solution(output, record);

    std::vector<double> leaf_error(octree_.tree.n_leaves(), 0.0);
    for (const auto& cell : tria->active_cell_iterators())
      if (cell->is_locally_owned()) {
        const std::size_t leaf = leaf_of_cell[cell->active_cell_index()];
        const double eta = output.indicators[cell->active_cell_index()];
        if (leaf != AdaptiveOctree<dim>::none)
          leaf_error[leaf] += eta * eta;
      }
    dealii::Utilities::MPI::sum(leaf_error, comm_, leaf_error);

    const bool last = cycle + 1 == settings_.cycles || record.estimate <= settings_.tolerance ||
                      record.n_dofs >= settings_.max_dofs;
    if (!last)
      mark_and_adapt(leaf_error, record);
    records_.push_back(record);
    if (settings_.verbose)
      print_progress(record, comm_, "cycle");
    if (last || record.marked_refine == 0)
      break;
  }
  if (!settings_.table_file.empty() && dealii::Utilities::MPI::this_mpi_process(comm_) == 0) {
    std::ofstream out(settings_.table_file);
    if (!out)
      throw Error("cannot write '" + settings_.table_file + "'");
    convergence_table().write_text(out);
  }
}

template <int dim>
void RemeshingLoop<dim>::mark_and_adapt(const std::vector<double>& leaf_error,
                                        CycleRecord& record) {
  using Leaf = typename AdaptiveOctree<dim>::Leaf;
  const auto& leaves = octree_.tree.leaves();
  const std::size_t n = leaves.size();
  // Leaves by decreasing error (ties by index: the same order on every rank and run).
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return leaf_error[a] > leaf_error[b]; });
  const double total = std::accumulate(leaf_error.begin(), leaf_error.end(), 0.0);

  std::vector<char> refine(n, 0), coarsen(n, 0), splittable(n, 0);
  double splittable_total = 0;
  for (std::size_t l = 0; l < n; ++l)
    if ((splittable[l] = may_split(octree_, leaves[l])))
      splittable_total += leaf_error[l];
  if (settings_.marking == LeafMarking::fixed_fraction) {
    // Doerfler: the fraction of what refinement can reduce (leaves at the finest level, or held
    // a voxel wide at the image's faces, cannot be split).
    double sum = 0;
    for (const std::size_t l : order) {
      if (sum >= settings_.refine_fraction * splittable_total)
        break;
      if (splittable[l]) {
        sum += leaf_error[l];
        refine[l] = 1;
      }
    }
    sum = 0;
    for (auto it = order.rbegin(); it != order.rend(); ++it) {
      sum += leaf_error[*it];
      if (sum > settings_.coarsen_fraction * total)
        break;
      coarsen[*it] = !refine[*it];
    }
  } else {
    const auto n_refine = std::size_t(std::llround(settings_.refine_fraction * double(n)));
    const auto n_coarsen = std::size_t(std::llround(settings_.coarsen_fraction * double(n)));
    for (std::size_t k = 0, marked = 0; marked < n_refine && k < n; ++k)
      if (splittable[order[k]]) {
        refine[order[k]] = 1;
        ++marked;
      }
    for (std::size_t k = 0; k < n_coarsen && k < n; ++k)
      coarsen[order[n - 1 - k]] = !refine[order[n - 1 - k]];
  }
  record.marked_refine = std::size_t(std::count(refine.begin(), refine.end(), 1));

  // Merge first (leaves to refine keep their anchor and level), then split the marked ones.
  std::vector<Leaf> to_refine;
  for (std::size_t l = 0; l < n; ++l)
    if (refine[l])
      to_refine.push_back(leaves[l]);
  if (settings_.coarsen_fraction > 0)
    record.merged = octree_.tree.coarsen_marked(coarsen, [&](const Leaf& parent) {
      const std::size_t g = geometry_.tree.locate(parent.anchor);
      return g != AdaptiveOctree<dim>::none && geometry_.tree.leaves()[g].level >= parent.level;
    });
  std::vector<char> marked(octree_.tree.n_leaves(), 0);
  for (const Leaf& leaf : to_refine)
    marked[octree_.tree.locate(leaf.anchor)] = 1;
  octree_.tree.refine_marked(marked);
  octree_.tree.balance(mesh_.meshing.adaptivity.grading, mesh_.meshing.threads);
}

template <int dim>
dealii::ConvergenceTable RemeshingLoop<dim>::convergence_table() const {
  return fem::convergence_table(records_);
}

template <int dim>
std::vector<CycleRecord>
uniform_remeshing(const LabelVolume<dim>& volume, const TetMeshParameters& mesh,
                  const std::vector<double>& sizes_in_voxels, const CycleSolver<dim>& solve,
                  MPI_Comm comm, bool verbose, const std::function<void(SimplexMesh<dim>&)>& hook) {
  std::vector<CycleRecord> records;
  const double voxel = mean_voxel_size(volume);
  for (unsigned int k = 0; k < sizes_in_voxels.size(); ++k) {
    TetMeshParameters p = mesh;
    AdaptivityParameters& a = p.meshing.adaptivity;
    a.enabled = true;
    a.min_size = a.max_size = a.interface_size = sizes_in_voxels[k] * voxel;
    a.interface_flatness = 0;
    CycleRecord record;
    record.cycle = k;
    auto tria = mesh_and_distribute<dim>(
        volume, comm, record, [&] { return make_simplex_mesh<dim>(volume, p); }, hook);
    // Uniform meshes: report the leaf level of the size itself.
    record.finest_level = int(std::lround(std::log2(sizes_in_voxels[k])));
    CycleInput<dim> input;
    input.cycle = k;
    input.tria = tria.get();
    input.leaf_level.reinit(tria->n_active_cells());
    for (const auto& cell : tria->active_cell_iterators())
      if (cell->is_locally_owned())
        input.leaf_level[cell->active_cell_index()] = float(record.finest_level);
    record_solution(solve(input), record);
    records.push_back(record);
    if (verbose)
      print_progress(record, comm, "uniform");
  }
  return records;
}

dealii::ConvergenceTable convergence_table(const std::vector<CycleRecord>& records) {
  dealii::ConvergenceTable table;
  bool l2 = false, h1 = false, energy = false;
  for (const CycleRecord& r : records) {
    table.add_value("cycle", r.cycle);
    table.add_value("cells", r.n_cells);
    table.add_value("DoFs", r.n_dofs);
    table.add_value("leaves", r.n_leaves);
    table.add_value("finest", r.finest_level);
    table.add_value("estimate", r.estimate);
    if (r.l2_error >= 0) {
      table.add_value("L2", r.l2_error);
      l2 = true;
    }
    if (r.h1_error >= 0) {
      table.add_value("H1", r.h1_error);
      h1 = true;
    }
    if (r.energy_error >= 0) {
      table.add_value("energy", r.energy_error);
      energy = true;
    }
    for (const auto& [name, value] : r.quantities)
      table.add_value(name, value);
    table.add_value("min dih", r.min_dihedral);
    table.add_value("mesh s", r.mesh_seconds);
    table.add_value("solve s", r.solve_seconds);
    table.add_value("estimate s", r.estimate_seconds);
  }
  for (const auto& [column, present] : std::vector<std::pair<std::string, bool>>{
           {"estimate", true}, {"L2", l2}, {"H1", h1}, {"energy", energy}})
    if (present) {
      table.set_scientific(column, true);
      table.set_precision(column, 3);
      // dim = 1: the rate against DoFs, -d log e / d log N.
      table.evaluate_convergence_rates(column, "DoFs",
                                       dealii::ConvergenceTable::reduction_rate_log2, 1);
    }
  if (!records.empty())
    for (const auto& [name, value] : records.front().quantities) {
      table.set_scientific(name, true);
      table.set_precision(name, 5);
    }
  for (const char* column : {"min dih", "mesh s", "solve s", "estimate s"}) {
    table.set_precision(column, 2);
  }
  return table;
}

double dof_rate(const std::vector<CycleRecord>& records, std::size_t first, std::size_t last,
                ErrorKind kind) {
  const auto error = [kind](const CycleRecord& r) {
    switch (kind) {
    case ErrorKind::l2:
      return r.l2_error;
    case ErrorKind::h1:
      return r.h1_error;
    case ErrorKind::energy:
      return r.energy_error;
    default:
      return r.estimate;
    }
  };
  const CycleRecord& a = records.at(first);
  const CycleRecord& b = records.at(last);
  const double ea = error(a), eb = error(b);
  return -std::log(eb / ea) / std::log(double(b.n_dofs) / double(a.n_dofs));
}

template class RemeshingLoop<2>;
template class RemeshingLoop<3>;
template std::vector<CycleRecord> uniform_remeshing<2>(const LabelVolume<2>&,
                                                       const TetMeshParameters&,
                                                       const std::vector<double>&,
                                                       const CycleSolver<2>&, MPI_Comm, bool,
                                                       const std::function<void(SimplexMesh<2>&)>&);
template std::vector<CycleRecord> uniform_remeshing<3>(const LabelVolume<3>&,
                                                       const TetMeshParameters&,
                                                       const std::vector<double>&,
                                                       const CycleSolver<3>&, MPI_Comm, bool,
                                                       const std::function<void(SimplexMesh<3>&)>&);

} // namespace labelmesh::fem
