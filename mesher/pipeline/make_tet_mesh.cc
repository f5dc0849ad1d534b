#include "mesher/pipeline/make_tet_mesh.h"

#include "mesher/elements/adaptive_simplex_builder.h"
#include "mesher/improvement/tet/improve_in_slabs.h"
#include "mesher/improvement/tet/improve_tet_mesh.h"
#include "mesher/octree/build_octree.h"
#include "mesher/pipeline/check_finished_mesh.h"
#include "mesher/pipeline/vanished_labels.h"
#include "mesher/quality/tet_quality.h"

#include <algorithm>
#include <optional>

namespace labelmesh {

namespace {

// The elements below the improvement's quality floors.
std::vector<std::size_t> cells_below_floors(const TetMesh& mesh,
                                            const TetImprovementParameters& targets) {
  std::vector<std::size_t> bad;
  const auto& x = mesh.vertices;
  for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
    const auto& t = mesh.cells[c];
    const TetQuality q = tet_quality(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
    if (q.min_dihedral < targets.target_min_dihedral || q.liu_joe < targets.target_min_liu_joe)
      bad.push_back(c);
  }
  return bad;
}

// Adaptive meshes: a configuration of coarse leaves where no improvement reaches the floors (a
// junction curve next to a coarse flat interface, say) gets the finest leaves instead, in boxes
// of two finest leaves around each element below them.
std::vector<SizeBox> finest_leaves_around(const TetMesh& mesh, const std::vector<std::size_t>& bad,
                                          double leaf_size) {
  std::vector<SizeBox> boxes;
  for (const std::size_t c : bad) {
    const auto& t = mesh.cells[c];
    const auto& x = mesh.vertices;
    const Point<3> centre = 0.25 * (x[t[0]] + x[t[1]] + x[t[2]] + x[t[3]]);
    SizeBox box;
    for (int d = 0; d < 3; ++d) {
      box.lower[d] = centre[d] - 2 * leaf_size;
      box.upper[d] = centre[d] + 2 * leaf_size;
    }
    box.size = leaf_size;
    boxes.push_back(box);
  }
  return boxes;
}

// A given tree (a solution-adaptive loop's): the leaves that elements below the floors touch
// are split once per pass, on a copy, so that the caller's tree stays what its marks made it.
template <int dim>
bool refine_leaves_under(const TetMesh& mesh, const std::vector<std::size_t>& bad,
                         const LabelVolume<dim>& volume, LabelOctree<dim>& octree,
                         unsigned int grading, unsigned int threads) {
  if constexpr (dim != 3)
    return false;
  else {
    using Box = std::array<std::array<double, 3>, 2>; // units: lower, upper
    std::vector<Box> boxes;
    for (const std::size_t c : bad) {
      Box box{{{1e300, 1e300, 1e300}, {-1e300, -1e300, -1e300}}};
      for (const auto v : mesh.cells[c]) {
        const auto u = world_to_units(volume, octree.geometry, mesh.vertices[v]);
        for (int d = 0; d < 3; ++d) {
          box[0][d] = std::min(box[0][d], u[d]);
          box[1][d] = std::max(box[1][d], u[d]);
        }
      }
      boxes.push_back(box);
    }
    const auto& leaves = octree.tree.leaves();
    std::vector<char> marked(leaves.size(), 0);
    bool any = false;
    for (std::size_t l = 0; l < leaves.size(); ++l) {
      if (!may_split(octree, leaves[l]))
        continue;
      for (const Box& box : boxes) {
        bool meets = true;
        for (int d = 0; d < 3; ++d)
          meets = meets && double(leaves[l].anchor[d]) <= box[1][d] &&
                  double(leaves[l].anchor[d] + leaves[l].width()) >= box[0][d];
        if (meets) {
          marked[l] = 1;
          any = true;
          break;
        }
      }
    }
    if (!any)
      return false;
    octree.tree.refine_marked(marked);
    octree.tree.balance(grading, threads);
    return true;
  }
}

constexpr unsigned int max_quality_passes = 2;

// make_simplex_mesh and make_simplex_mesh_on_octree: the first pass on the tree of the size
// criteria or on the given one, then passes that refine around elements below the floors.
template <int dim>
TetMeshResult<dim> make_simplex_mesh_passes(const LabelVolume<dim>& volume,
                                            const TetMeshParameters& parameters, PhaseLog* log,
                                            const LabelOctree<dim>* given) {
  if (parameters.improvement.slabs > 1 && (dim != 3 || !parameters.improve))
    throw Error("Slabs is for the improvement of tetrahedra");
  if (parameters.improvement.slabs > 1 && (given || parameters.meshing.adaptivity.enabled))
    throw Error("improving in slabs needs uniform leaves (no adaptive octree yet)");
  // Before the meshing, so that slabs that cannot be are refused at once.
  const std::vector<LatticeSlab> slabs =
      parameters.improvement.slabs > 1
          ? partition_into_slabs(volume, parameters.meshing, parameters.improvement.slabs)
          : std::vector<LatticeSlab>();
  TetMeshResult<dim> result;
  SimplexMesh<dim>& mesh = result.mesh;
  TetMeshReport& report = result.report;
  MeshingParameters meshing = parameters.meshing;
  PhaseLog quiet;
  PhaseLog& phases = log ? *log : quiet;
  // Adaptive tetrahedra: the pass with the fewest elements below the floors so far, kept while
  // another pass is tried.
  std::optional<TetMeshResult<dim>> best;
  std::size_t best_misses = 0, n_leaves = 0, remeshed_around = 0;
  std::optional<LabelOctree<dim>> refined; // the given tree, refined around bad elements
  for (unsigned int pass = 0;; ++pass) {
    report = {};
    if (given) {
      if (pass == 0)
        refined = *given;
      mesh = mesh_simplices_on_octree<dim>(volume, meshing, *refined, phases, report.build);
    } else if (pass == 0)
      mesh = mesh_simplices<dim>(volume, meshing, log, &report.build);
    else {
      phases.begin("octree");
      const LabelOctree<dim> octree = build_label_octree(volume, meshing);
      if (octree.tree.n_leaves() == n_leaves) { // the finest leaves are there already
        phases.note("the leaves around them are the finest already: keeping the last mesh");
        break;
      }
      mesh = mesh_simplices_on_octree<dim>(volume, meshing, octree, phases, report.build);
    }
    n_leaves = 0;
    for (const auto n : report.build.leaves_per_level)
      n_leaves += n;
    report.vanished_labels =
        check_labels_kept(volume, report.build, mesh.materials, log, meshing.threads);
    if constexpr (dim == 3) {
      if (!parameters.improve)
        break;
      TetImprovementParameters improvement = parameters.improvement;
      improvement.threads = meshing.threads;
      if (improvement.length_scale == 0)
        improvement.length_scale = report.build.leaf_size;
      improvement.local_feature_scale = meshing.adaptivity.enabled;
      if (!slabs.empty()) {
        std::vector<std::uint32_t> slab_of = slab_of_cells(slabs, report.build.cells_before_layer);
        report.improvement = improve_in_slabs(mesh, slab_of, std::uint32_t(slabs.size()),
                                              improvement, default_band_rings, log)
                                 .whole;
      } else
        report.improvement = improve_tet_mesh(mesh, improvement, log);
      if (!meshing.adaptivity.enabled && !given)
        break;
      const std::vector<std::size_t> bad = cells_below_floors(mesh, improvement);
      const std::vector<SizeBox> boxes = finest_leaves_around(mesh, bad, report.build.leaf_size);
      const bool improved = !best || boxes.size() < best_misses;
      if (boxes.empty() || boxes.size() > 1000 || pass == max_quality_passes) {
        if (improved)
          best.reset();
        break;
      }
      if (given && !refine_leaves_under(mesh, bad, volume, *refined, meshing.adaptivity.grading,
                                        meshing.threads)) {
        phases.note("the leaves around them are the finest already: keeping this mesh");
        if (improved)
          best.reset();
        break;
      }
      if (improved) {
        best = std::move(result);
        best_misses = boxes.size();
      }
      phases.note(std::to_string(boxes.size()) +
                  " elements below the quality floors: meshing again with the finest leaves "
                  "around them");
      remeshed_around += boxes.size();
      if (!given)
        meshing.adaptivity.boxes.insert(meshing.adaptivity.boxes.end(), boxes.begin(), boxes.end());
    } else
      break;
  }
  if (best)
    result = std::move(*best);
  report.cells_remeshed_around = remeshed_around;
  if (log)
    log->note(std::to_string(mesh.n_cells()) + " cells, " + std::to_string(mesh.n_vertices()) +
              " vertices");

  check_finished_mesh(mesh, parameters.check_conformity, report, log, parameters.meshing.threads);
  if (log)
    log->begin("label pieces");
  const AdaptivityParameters& adaptivity = parameters.meshing.adaptivity;
  report.pieces = count_label_pieces(
      volume, mesh, report.build.meshed_labels,
      adaptivity.enabled ? std::max<std::size_t>(1, adaptivity.min_component_voxels) : 1,
      parameters.meshing.threads);
  if (log)
    log->end();
  return result;
}

} // namespace

template <int dim>
TetMeshResult<dim> make_simplex_mesh(const LabelVolume<dim>& volume,
                                     const TetMeshParameters& parameters, PhaseLog* log) {
  return make_simplex_mesh_passes<dim>(volume, parameters, log, nullptr);
}

template <int dim>
TetMeshResult<dim> make_simplex_mesh_on_octree(const LabelVolume<dim>& volume,
                                               const TetMeshParameters& parameters,
                                               const LabelOctree<dim>& octree, PhaseLog* log) {
  return make_simplex_mesh_passes<dim>(volume, parameters, log, &octree);
}

template TetMeshResult<2> make_simplex_mesh_on_octree<2>(const LabelVolume<2>&,
                                                         const TetMeshParameters&,
                                                         const LabelOctree<2>&, PhaseLog*);
template TetMeshResult<3> make_simplex_mesh_on_octree<3>(const LabelVolume<3>&,
                                                         const TetMeshParameters&,
                                                         const LabelOctree<3>&, PhaseLog*);
template TetMeshResult<2> make_simplex_mesh<2>(const LabelVolume<2>&, const TetMeshParameters&,
                                               PhaseLog*);
template TetMeshResult<3> make_simplex_mesh<3>(const LabelVolume<3>&, const TetMeshParameters&,
                                               PhaseLog*);

} // namespace labelmesh
