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
// estimate, writes adaptive_electrode-CYCLE.vtu, and counts where the finest leaves are.
//
// What to expect
// --------------
// The rim is not the only singular line: where the grounded bottom face cuts the brain's surface
// (the sulci it crosses) Dirichlet meets Neumann again, and the areas' interfaces meet that face.
// At the defaults (8 cycles, about 30 s) the finest leaves, a quarter of a voxel, all lie within
// 4 mm of the electrode's rim or of the grounded face but a handful, and none farther than 5 mm;
// coarse leaves stay in between.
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
#include <limits>
#include <map>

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
    ParameterTable table; // the mesher's entries, declared in prm
    MeshSettings mesh_settings;
    mesh_settings.input = "examples/data/brodmann/brodmann.nii.gz";
    mesh_settings.meshing.adaptivity.enabled = true;
    mesh_settings.add_parameters(table);
    declare_parameter_table(table, prm);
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
    // The hook also keeps the electrode's rim, where the solution is singular, as edges of the
    // last mesh: those between an electrode facet and an insulated surface facet.
    RemeshingLoop<3> loop(image, mesh, loop_settings, comm);
    using Segment = std::array<Point<3>, 2>;
    std::vector<Segment> electrode_rim;
    loop.set_mesh_hook([&](TetMesh& m) {
      // Per boundary edge, the kinds of facets around it; bit 0: electrode, 1: insulated surface.
      std::map<std::array<std::uint32_t, 2>, std::uint8_t> kinds;
      for (std::size_t f = 0; f < m.boundary_facets.size(); ++f) {
        const auto& t = m.boundary_facets[f];
        const Point<3> c = (m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]]) / 3;
        BoundaryId& id = m.boundary_ids[f];
        if (id == label_surface_boundary_id && inside(c))
          id = 10;
        const std::uint8_t bit = id == 10                          ? 1
                                 : id == label_surface_boundary_id ? 2
                                 : id == 4                         ? 4
                                                                   : 0;
        for (int k = 0; k < 3; ++k)
          kinds[{std::min(t[k], t[(k + 1) % 3]), std::max(t[k], t[(k + 1) % 3])}] |= bit;
      }
      electrode_rim.clear();
      for (const auto& [edge, kind] : kinds)
        if (kind == 3)
          electrode_rim.push_back({m.vertices[edge[0]], m.vertices[edge[1]]});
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
      // Each finest leaf's distance to the electrode's rim and to the grounded face. (Where that
      // face cuts the brain's surface and the areas' interfaces, the solution is singular too.)
      const auto distance = [](const std::vector<Segment>& line, const Point<3>& x) {
        double d = std::numeric_limits<double>::infinity();
        for (const auto& [a, b] : line) {
          const double t = std::clamp((x - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
          d = std::min(d, (a + t * (b - a) - x).norm());
        }
        return d;
      };
      const double near = 4; // mm
      std::size_t n_finest = 0, at_electrode = 0, at_ground = 0, elsewhere = 0;
      double farthest = 0;
      for (const auto& leaf : octree.tree.leaves()) {
        if (leaf.level != finest)
          continue;
        ++n_finest;
        Point<3> index;
        for (int d = 0; d < 3; ++d)
          index[d] = octree.geometry.voxel_coordinate(d, leaf.anchor[d] + leaf.width() / 2);
        const Point<3> x = image.to_world(index);
        const double e = distance(electrode_rim, x);
        const double g = (index[2] + 0.5) * image.spacing[2];
        farthest = std::max(farthest, std::min(e, g));
        if (e <= near)
          ++at_electrode;
        else if (g <= near)
          ++at_ground;
        else
          ++elsewhere;
      }
      std::cout << "\n"
                << n_finest << " leaves of the finest level ("
                << std::ldexp(1.0, octree.geometry.finest_level + int(finest)) << " voxel):\n  "
                << at_electrode << " within " << near << " mm of the electrode's rim ("
                << electrode_rim.size() << " edges),\n  " << at_ground << " within " << near
                << " mm of the grounded face,\n  " << elsewhere
                << " elsewhere; the farthest from both is " << farthest << " mm" << std::endl;
    }
  } catch (const std::exception& e) {
    if (root)
      std::cerr << "adaptive_electrode: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}
