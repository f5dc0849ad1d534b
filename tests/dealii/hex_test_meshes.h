// Mesh helpers shared by the deal.II and p4est tests of the hex pipeline.
#pragma once

#include "mesher/core/meshing_parameters.h"
#include "mesher/dealii/to_dealii.h"
#include "mesher/elements/cube_mesh.h"
#include "mesher/improvement/hex/improve_hex_mesh.h"

#include <deal.II/base/mpi.h>
#include <deal.II/grid/grid_in.h>
#include <deal.II/grid/tria.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace labelmesh::test {

// The label 0 background meshed as a material too.
inline MeshingParameters with_background() {
  MeshingParameters parameters;
  parameters.mesh_background = true;
  return parameters;
}

// The mesh after pillowing, geometric flow and the Jacobian optimization (one thread: the same
// mesh on every MPI rank).
template <int dim>
CubeMesh<dim> improved(CubeMesh<dim> mesh) {
  HexImprovementParameters parameters;
  parameters.threads = 1;
  improve_hex_mesh(mesh, parameters);
  return mesh;
}

// Per cell: does its centre (the vertex mean) lie left of the given fraction of all cell centres
// in x? Refining those gives hanging nodes between them and the rest.
template <int dim>
std::vector<char> cells_left_of(const CubeMesh<dim>& mesh, double fraction) {
  std::vector<double> xs;
  for (const auto& cell : mesh.cells) {
    double x = 0;
    for (const auto v : cell)
      x += mesh.vertices[v][0] / cell.size();
    xs.push_back(x);
  }
  std::vector<double> sorted = xs;
  const auto at = sorted.begin() + static_cast<std::ptrdiff_t>(fraction * (sorted.size() - 1));
  std::nth_element(sorted.begin(), at, sorted.end());
  std::vector<char> refine(xs.size());
  for (std::size_t c = 0; c < xs.size(); ++c)
    refine[c] = xs[c] < *at;
  return refine;
}

// A .msh file written by the CLI, read by deal.II into tria (whose check_for_distorted_cells
// applies). Throws if the file cannot be opened or deal.II rejects it.
inline void read_msh(const std::string& file, dealii::Triangulation<3>& tria) {
  dealii::GridIn<3> in(tria);
  std::ifstream stream(file);
  if (!stream)
    throw std::runtime_error("cannot read " + file);
  in.read_msh(stream);
}

// The same, returned as a CubeMesh (with check_for_distorted_cells if distortion_check). The
// triangulation is gone on return, so a large mesh is held once.
inline CubeMesh<3> read_msh_as_cube_mesh(const std::string& file, bool distortion_check) {
  dealii::Triangulation<3> tria(dealii::Triangulation<3>::none, distortion_check);
  read_msh(file, tria);
  return cube_mesh_from_dealii(tria);
}

// For the measurement tests on CLI output: f(file, mesh) for each file of the comma-separated
// list, read by read_msh_as_cube_mesh with the distortion check on MPI rank 0 only (one check is
// enough, and the check's copy of a mesh of millions of cells would be held on every rank).
template <typename F>
void for_each_listed_msh(const std::string& files, const F& f) {
  const bool root = dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0;
  std::stringstream list(files);
  for (std::string file; std::getline(list, file, ',');) {
    SCOPED_TRACE(file);
    CubeMesh<3> mesh;
    ASSERT_NO_THROW(mesh = read_msh_as_cube_mesh(file, root));
    if (root)
      std::cout << file << ": " << mesh.n_cells() << " hexahedra accepted with the distortion check"
                << std::endl;
    f(file, std::move(mesh));
  }
}

} // namespace labelmesh::test
