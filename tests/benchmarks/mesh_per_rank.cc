// Meshing per MPI rank against meshing on one: time and peak memory per rank.
//
//   mpirun -np N build/tests/benchmark_mesh_per_rank IMAGE SIZE THREADS [MODE]
//
// MODE:
//   (none)             every rank meshes its slab with mesh_per_rank (raw elements) into a
//                      parallel::fullydistributed::Triangulation;
//   --slabs K          the same, improved in K slabs (0: one per rank);
//   --serial           one rank, no slabs: mesh_simplices on the whole image, to_dealii into a
//                      serial Triangulation;
//   --serial-improved  the same with make_tet_mesh (improved, as the CLI does).
// With LABELMESH_PHASES set, rank 0 also lists its phases with the peak memory at their ends.
// Rank 0 prints one line per rank: the slab's layers, the owned and ghost cells, the seconds of
// the meshing (improvement included) and of deal.II's side (the description and the
// triangulation), the peak resident memory after meshing and at the end (getrusage: the
// process's maximum), the resident memory at the start (the libraries), and for improved meshes
// the smallest dihedral angle and the share of cells below 25 degrees.
#include "mesher/dealii/mesh_per_rank.h"
#include "mesher/dealii/huge_page_heap_on_ranks.h"
#include "mesher/dealii/to_dealii.h"
#include "mesher/pipeline/make_tet_mesh.h"
#include "mesher/quality/tet_quality.h"
#include "mesher/volume/read_label_volume.h"

#include <deal.II/base/mpi.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iostream>

using namespace labelmesh;

namespace {

double seconds_since(const std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The process's resident memory now (VmRSS), in MiB; 0 where /proc does not tell.
double resident_mib() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmRSS:", 0) == 0)
      return std::stod(line.substr(6)) / 1024;
  return 0;
}

} // namespace

int main(int argc, char** argv) {
  dealii::Utilities::MPI::MPI_InitFinalize mpi(argc, argv, 1);
  const MPI_Comm comm = MPI_COMM_WORLD;
  const unsigned int rank = dealii::Utilities::MPI::this_mpi_process(comm);
  // What the process holds before it meshes (the loaded libraries, MPI): the peaks above it are
  // what meshing adds.
  const double resident_at_start = resident_mib();
  // The heap on huge pages, as fem::label_map_triangulation has it (LABELMESH_HUGE_PAGES=0:
  // without).
  reserve_huge_page_heap_on_ranks(comm);
  if (argc < 4) {
    if (rank == 0)
      std::cerr << "usage: benchmark_mesh_per_rank IMAGE SIZE THREADS [--slabs K | --serial | "
                   "--serial-improved]"
                << std::endl;
    return 2;
  }
  const std::string mode = argc > 4 ? argv[4] : "";
  const bool serial = mode == "--serial" || mode == "--serial-improved";
  const bool improved = mode == "--serial-improved" || mode == "--slabs";
  try {
    const auto start = std::chrono::steady_clock::now();
    LabelVolume<3> volume = read_label_volume<3>(argv[1]);
    const double read = seconds_since(start);
    MeshingParameters parameters;
    parameters.size = std::stod(argv[2]);
    parameters.threads = unsigned(std::stoul(argv[3]));

    // layers begin, end, owned, ghosts, mesh s, tria s, peaks, min dihedral, cells below 25
    std::vector<double> row(11, 0);
    row[10] = resident_at_start;
    std::size_t n_slabs = 0;
    const auto meshing = std::chrono::steady_clock::now();
    if (serial) {
      TetMesh mesh;
      if (improved) {
        TetMeshParameters pipeline;
        pipeline.meshing = parameters;
        pipeline.improvement.threads = parameters.threads;
        pipeline.check_conformity = false;
        mesh = make_tet_mesh(volume, pipeline).mesh;
      } else
        mesh = mesh_tetrahedra(volume, parameters);
      row[4] = seconds_since(meshing);
      row[6] = peak_memory_mib();
      row[8] = 180;
      for (const auto& t : mesh.cells) {
        const auto& x = mesh.vertices;
        const double angle = tet_quality(x[t[0]], x[t[1]], x[t[2]], x[t[3]]).min_dihedral;
        row[8] = std::min(row[8], angle);
        row[9] += angle < 25;
      }
      const auto building = std::chrono::steady_clock::now();
      dealii::Triangulation<3> tria;
      to_dealii(mesh, tria);
      row[5] = seconds_since(building);
      row[2] = double(tria.n_active_cells());
    } else {
      dealii::parallel::fullydistributed::Triangulation<3> tria(comm);
      PerRankImprovement improvement;
      improvement.improve = improved;
      improvement.parameters.threads = parameters.threads;
      improvement.parameters.slabs = improved ? unsigned(std::stoul(argv[5])) : 0;
      PhaseLog log;
      // The volume goes to mesh_per_rank, which frees its voxels once the elements exist (as
      // fem::label_map_triangulation does); its geometry stays.
      const PerRankMeshReport report =
          mesh_per_rank(std::move(volume), parameters, tria, &log, improvement);
      // Where the peak grows: each phase's end, on rank 0 (stderr).
      if (rank == 0 && std::getenv("LABELMESH_PHASES"))
        for (const auto& phase : log.phases())
          std::cerr << "  " << phase.name << ": " << phase.seconds << " s, peak "
                    << phase.peak_memory_mib << " MiB" << std::endl;
      n_slabs = report.n_slabs;
      row[4] = report.seconds_meshing;
      row[6] = report.peak_mib_meshing;
      row[5] = seconds_since(meshing) - row[4];
      row[8] = report.min_dihedral;
      row[9] = double(report.cells_below_25);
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
                << (serial ? (improved ? "serial (make_tet_mesh + to_dealii)"
                                       : "serial (mesh_simplices + to_dealii)")
                           : (improved ? "mesh_per_rank, improved in " + std::to_string(n_slabs) +
                                             " slabs"
                                       : std::string("mesh_per_rank")))
                << "\n"
                << "rank  layers      owned cells  ghost cells  mesh s  tria s  peak MiB after "
                   "meshing  peak MiB  MiB at start"
                << (improved ? "  min dihedral  % below 25" : "") << "\n";
      for (unsigned int r = 0; r < rows.size(); ++r) {
        const auto& x = rows[r];
        std::cout << std::setw(4) << r << "  " << std::setw(4) << x[0] << "-" << std::setw(4)
                  << x[1] << "  " << std::setw(11) << std::size_t(x[2]) << "  " << std::setw(11)
                  << std::size_t(x[3]) << "  " << std::fixed << std::setprecision(2) << std::setw(6)
                  << x[4] << "  " << std::setw(6) << x[5] << "  " << std::setprecision(0)
                  << std::setw(22) << x[6] << "  " << std::setw(8) << x[7] << "  " << std::setw(12)
                  << x[10];
        if (improved)
          std::cout << std::setprecision(2) << "  " << std::setw(12) << x[8] << "  "
                    << std::setprecision(3) << std::setw(10) << 100 * x[9] / std::max(1.0, x[2]);
        std::cout << std::defaultfloat << std::setprecision(6) << "\n";
      }
    }
  } catch (const std::exception& e) {
    if (rank == 0)
      std::cerr << "benchmark_mesh_per_rank: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}
