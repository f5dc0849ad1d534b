// Meshing per MPI rank against meshing on one: time and peak memory per rank.
//
//   mpirun -np N build/tests/benchmark_mesh_per_rank IMAGE SIZE [THREADS] [--serial]
//
// Each rank reads IMAGE and meshes its slab at SIZE (world units) with mesh_per_rank into a
// parallel::fullydistributed::Triangulation (raw elements: the improvement is not per rank yet).
// --serial (one rank) is the path without slabs instead: mesh_simplices on the whole image, then
// to_dealii into a serial Triangulation. Rank 0 prints one line per rank: the slab's layers, the
// owned and ghost cells, the seconds of the meshing and of deal.II's triangulation, and the
// peak resident memory after meshing and at the end (getrusage: the process's maximum).
#include "mesher/dealii/mesh_per_rank.h"
#include "mesher/dealii/to_dealii.h"
#include "mesher/volume/read_label_volume.h"

#include <deal.II/base/mpi.h>

#include <chrono>
#include <cstring>
#include <iomanip>
#include <iostream>

using namespace labelmesh;

namespace {

double seconds_since(const std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

} // namespace

int main(int argc, char** argv) {
  dealii::Utilities::MPI::MPI_InitFinalize mpi(argc, argv, 1);
  const MPI_Comm comm = MPI_COMM_WORLD;
  const unsigned int rank = dealii::Utilities::MPI::this_mpi_process(comm);
  if (argc < 3) {
    if (rank == 0)
      std::cerr << "usage: benchmark_mesh_per_rank IMAGE SIZE [THREADS] [--serial]" << std::endl;
    return 2;
  }
  const bool serial = argc > 4 && std::strcmp(argv[4], "--serial") == 0;
  try {
    const auto start = std::chrono::steady_clock::now();
    const LabelVolume<3> volume = read_label_volume<3>(argv[1]);
    const double read = seconds_since(start);
    MeshingParameters parameters;
    parameters.size = std::stod(argv[2]);
    parameters.threads = argc > 3 ? unsigned(std::stoul(argv[3])) : 1;

    std::vector<double> row(8, 0); // layers begin, end, owned, ghosts, mesh s, tria s, peaks
    const auto meshing = std::chrono::steady_clock::now();
    if (serial) {
      const TetMesh mesh = mesh_tetrahedra(volume, parameters);
      row[4] = seconds_since(meshing);
      row[6] = peak_memory_mib();
      const auto building = std::chrono::steady_clock::now();
      dealii::Triangulation<3> tria;
      to_dealii(mesh, tria);
      row[5] = seconds_since(building);
      row[2] = double(tria.n_active_cells());
    } else {
      dealii::parallel::fullydistributed::Triangulation<3> tria(comm);
      PhaseLog log;
      const PerRankMeshReport report = mesh_per_rank(volume, parameters, tria, &log);
      // The meshing's share: the phases up to the elements; the rest is deal.II's.
      for (const auto& phase : log.phases()) {
        row[4] += phase.seconds;
        row[6] = std::max(row[6], phase.peak_memory_mib);
      }
      row[5] = seconds_since(meshing) - row[4];
      row[0] = double(report.slab.begin);
      row[1] = double(report.slab.end);
      row[2] = double(report.owned_cells);
      row[3] = double(report.ghost_cells);
    }
    row[7] = peak_memory_mib();
    const auto rows = dealii::Utilities::MPI::gather(comm, row, 0);
    if (rank == 0) {
      std::cout << volume.size[0] << " x " << volume.size[1] << " x " << volume.size[2]
                << " voxels, size " << parameters.size << ", " << parameters.threads
                << " thread(s) per rank, read " << std::setprecision(3) << read << " s, "
                << (serial ? "serial (mesh_simplices + to_dealii)" : "mesh_per_rank") << "\n"
                << "rank  layers      owned cells  ghost cells  mesh s  tria s  peak MiB after "
                   "meshing  peak MiB\n";
      for (unsigned int r = 0; r < rows.size(); ++r) {
        const auto& x = rows[r];
        std::cout << std::setw(4) << r << "  " << std::setw(4) << x[0] << "-" << std::setw(4)
                  << x[1] << "  " << std::setw(11) << std::size_t(x[2]) << "  " << std::setw(11)
                  << std::size_t(x[3]) << "  " << std::fixed << std::setprecision(2)
                  << std::setw(6) << x[4] << "  " << std::setw(6) << x[5] << "  "
                  << std::setprecision(0) << std::setw(22) << x[6] << "  " << std::setw(8) << x[7]
                  << std::defaultfloat << std::setprecision(6) << "\n";
      }
    }
  } catch (const std::exception& e) {
    if (rank == 0)
      std::cerr << "benchmark_mesh_per_rank: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}
