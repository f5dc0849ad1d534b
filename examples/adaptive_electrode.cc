// examples/adaptive_electrode: the remeshing loop on a brain atlas, with an electrode.
//
// The question
// ------------
// A stimulation electrode on the brain's surface (transcranial or cortical stimulation, an
// ECoG grid) holds a fixed potential over a patch, while the rest of the surface is insulated.
// Where the Dirichlet patch meets the insulated surface the potential behaves like r^(1/2)
// (r the distance to the patch's rim): the current density is singular along the rim, and that
// is where a mesh must be fine, in a region no sizing field would guess before solving. The
// rim crosses the folded interfaces of many Brodmann areas, each with its own conductivity.
//
// The problem
// -----------
// The Brodmann atlas (examples/data/brodmann), cropped to the top of the brain (subsection
// Input, Crop). The conductivity is given per area (subsection Poisson). Boundary ids, as
// labelmesh gives them: 0..5 the faces of the crop box, 6 the brain's surface. Before each mesh
// goes to deal.II, the loop's mesh hook gives the surface facets inside the electrode box (voxel
// indices of the cropped image, subsection Electrode) boundary id 10; the Poisson subsection puts
//   u = 1 on 10 (the electrode),  u = 0 on 4 (the crop's bottom face, deep in the brain),
// and k du/dn = 0 everywhere else.
//
// The loop
// --------
// As in examples/adaptive_poisson (fem/remeshing_loop.h), with the flux-jump estimator. Each
// cycle's mesh contours every area's interfaces from the atlas again, and leaves may go below
// the atlas's 1 mm voxels where the estimator asks. The program prints a ConvergenceTable of the
// estimate, writes adaptive_electrode-CYCLE.vtu, and prints how far the finest leaves are from the
// electrode box: whether the refinement gathers at the rim.
//
// Running it
// ----------
//   build/examples/adaptive_electrode [parameters/adaptive_electrode.prm]
#include "fem/mesh.h"
#include "fem/poisson.h"
#include "fem/remeshing_loop.h"
#include "mesher/volume/crop_volume.h"
#include "mesher/volume/read_label_volume.h"

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>

#include <algorithm>
#include <cmath>
#include <iostream>

using namespace labelmesh;
using namespace labelmesh::fem;

int main(int argc, char** argv) {
  dealii::Utilities::MPI::MPI_InitFinalize mpi(argc, argv, 1);
  const MPI_Comm comm = MPI_COMM_WORLD;
  const bool root = dealii::Utilities::MPI::this_mpi_process(comm) == 0;
  try {
    // 1. Parameters: the mesher's (Input, Mesh, Improvement), Poisson and Solver, the loop's,
    // and the electrode's box.
    dealii::ParameterHandler prm;
    ParameterTable table(prm);
    MeshSettings mesh_settings;
    mesh_settings.input = "examples/data/brodmann/brodmann.nii.gz";
    mesh_settings.meshing.adaptivity.enabled = true;
    mesh_settings.add_parameters(table);
    PoissonSettings<3>::declare_parameters(prm);
    RemeshingLoopSettings::declare_parameters(prm);
    prm.enter_subsection("Electrode");
    prm.declare_entry("Box", "16, 16, 24, 32, 32, 40", dealii::Patterns::Anything(),
                      "Voxel index box i0,j0,k0,i1,j1,k1 (half open, of the cropped image): the "
                      "brain surface inside it gets boundary id 10");
    prm.leave_subsection();
    parse_parameter_file(prm, argc > 1 ? argv[1]
                                       : LABELMESH_SOURCE_DIR "/parameters/adaptive_electrode.prm");
    mesh_settings.resolve_input(LABELMESH_SOURCE_DIR);
    PoissonSettings<3> poisson;
    poisson.parse_parameters(prm);
    RemeshingLoopSettings loop_settings;
    loop_settings.parse_parameters(prm);
    prm.enter_subsection("Electrode");
    std::vector<double> box;
    for (const auto& v : split_top_level(prm.get("Box"), ','))
      box.push_back(std::stod(v));
    prm.leave_subsection();
    if (box.size() != 6)
      throw Error("Electrode: Box needs 6 indices i0,j0,k0,i1,j1,k1");

    // Every rank reads the image: the loop's octree lives on every rank (it is small), the
    // meshes on rank 0 only.
    LabelVolume<3> image = read_label_volume<3>(mesh_settings.input);
    if (!mesh_settings.crop.empty())
      image = crop_volume<3>(
          image, {{mesh_settings.crop[0], mesh_settings.crop[1], mesh_settings.crop[2]}},
          {{mesh_settings.crop[3], mesh_settings.crop[4], mesh_settings.crop[5]}});
    // The electrode box in world coordinates (voxel boxes reach half a voxel beyond centres).
    Point<3> lower, upper;
    {
      const Point<3> a = image.to_world(Point<3>(box[0] - 0.5, box[1] - 0.5, box[2] - 0.5));
      const Point<3> b = image.to_world(Point<3>(box[3] - 0.5, box[4] - 0.5, box[5] - 0.5));
      lower = a.cwiseMin(b);
      upper = a.cwiseMax(b);
    }
    const auto inside = [&](const Point<3>& x) {
      return (x.array() >= lower.array()).all() && (x.array() <= upper.array()).all();
    };
    if (root)
      std::cout << "Brodmann atlas, cropped to " << image.size[0] << " x " << image.size[1] << " x "
                << image.size[2] << " voxels; electrode box [" << lower.transpose() << "] .. ["
                << upper.transpose() << "] mm" << std::endl;

    // 2. The mesh hook: surface facets (id 6) with their centroid in the box become id 10.
    TetMeshParameters mesh;
    mesh.meshing = mesh_settings.meshing;
    mesh.improve = mesh_settings.improve;
    mesh.improvement = mesh_settings.improvement;
    RemeshingLoop<3> loop(image, mesh, loop_settings, comm);
    loop.set_mesh_hook([&](TetMesh& m) {
      for (std::size_t f = 0; f < m.boundary_facets.size(); ++f) {
        const auto& t = m.boundary_facets[f];
        const Point<3> c = (m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]]) / 3;
        if (m.boundary_ids[f] == label_surface_boundary_id && inside(c))
          m.boundary_ids[f] = 10;
      }
    });

    // 3. One cycle: solve, estimate, write.
    const CycleSolver<3> solve = [&](const CycleInput<3>& input) {
      Poisson<3> problem(*input.tria, poisson);
      CycleOutput out;
      out.n_dofs = problem.n_dofs();
      out.solve_seconds = problem.run().seconds;
      out.indicators = problem.flux_jump_indicators();
      out.estimate = std::sqrt(
          dealii::Utilities::MPI::sum(double(out.indicators.norm_sqr()), problem.communicator()));
      if (!input.output.empty())
        problem.write_vtu(input.output,
                          {{"indicator", out.indicators}, {"leaf_level", input.leaf_level}});
      return out;
    };
    loop.run(solve);

    // 4. Where the finest leaves are: their distance from the electrode's rim (the box's
    // boundary), against the crop's size.
    if (root) {
      std::cout << "\nAdaptive remeshing (rate of the estimate against DoFs):\n";
      loop.convergence_table().write_text(std::cout);
      const auto& octree = loop.octree();
      unsigned int finest = ~0u;
      for (const auto& leaf : octree.tree.leaves())
        finest = std::min(finest, leaf.level);
      double farthest = 0;
      std::size_t n_finest = 0;
      for (const auto& leaf : octree.tree.leaves()) {
        if (leaf.level != finest)
          continue;
        ++n_finest;
        Point<3> index;
        for (int d = 0; d < 3; ++d)
          index[d] = octree.geometry.voxel_coordinate(d, leaf.anchor[d] + leaf.width() / 2);
        const Point<3> x = image.to_world(index);
        // Distance to the box's surface (the rim lies on it).
        const Point<3> below = (lower - x).cwiseMax(0), above = (x - upper).cwiseMax(0);
        double to_surface = (below + above).norm();
        if (to_surface == 0)
          to_surface = std::min((x - lower).minCoeff(), (upper - x).minCoeff());
        farthest = std::max(farthest, to_surface);
      }
      std::cout << "\n"
                << n_finest << " leaves of the finest level ("
                << std::ldexp(1.0, octree.geometry.finest_level + int(finest))
                << " voxel); the farthest is " << farthest
                << " mm from the electrode box's surface (the crop is " << image.size[0]
                << " mm wide)" << std::endl;
    }
  } catch (const std::exception& e) {
    if (root)
      std::cerr << "adaptive_electrode: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}
