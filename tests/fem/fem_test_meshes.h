// Small meshes with known solutions for the fem tests: a box of two materials split by the plane
// x = 0 (labelmesh tets or voxel hexes), as label volumes built in code.
#pragma once

#include "fem/mesh.h"
#include "mesher/dealii/to_dealii.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/volume/label_volume.h"

#include <deal.II/grid/tria.h>

namespace labelmesh::fem::test_meshes {

// nx x ny x nz voxels of size h, centred on the origin: the image box is
// [-nx h/2, nx h/2] x [-ny h/2, ny h/2] x [-nz h/2, nz h/2]; label 1 for x < 0, 2 for x > 0
// (nx even).
inline LabelVolume<3> two_halves(const std::size_t nx, const std::size_t ny, const std::size_t nz,
                                 const double h) {
  LabelVolume<3> v;
  v.size = {{nx, ny, nz}};
  v.spacing = {{h, h, h}};
  v.origin =
      Point<3>(-(double(nx) - 1) * h / 2, -(double(ny) - 1) * h / 2, -(double(nz) - 1) * h / 2);
  v.labels.resize(v.n_points());
  for (std::size_t p = 0; p < v.n_points(); ++p)
    v.labels[p] = (p % nx) < nx / 2 ? 1 : 2;
  return v;
}

// The labelmesh tet mesh of volume (every label), or its voxel hex mesh.
inline void mesh_volume(const LabelVolume<3>& volume, const bool hexes,
                        dealii::Triangulation<3>& tria) {
  if (hexes)
    voxel_hex_mesh<3>(volume, {1, 2}, tria);
  else
    to_dealii(mesh_tetrahedra(volume, MeshingParameters()), tria);
}

} // namespace labelmesh::fem::test_meshes
