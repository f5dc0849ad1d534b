// Synthetic label maps with known geometry: the test set of the pipeline, and the analytic
// reference for volumes and convergence studies.
//
// Every phantom lives in the unit box [-0.5, 0.5]^dim sampled by n voxels per axis (voxel centres
// at -0.5 + (i + 1/2)/n), so its analytic volumes are in the same units as the mesh.
#pragma once

#include "mesher/volume/label_volume.h"

#include <cstdint>

namespace labelmesh::phantoms {

// Core (label 1, r < r_core) inside a shell (label 2, r_core < r < r_shell) inside background 0.
// With fractions, each voxel also carries the exact volume fraction of each material (computed by
// exact chord lengths along z and 8x8 Gauss quadrature in x and y).
template <int dim>
LabelVolume<dim> nested_spheres(std::size_t n, double r_core = 0.25, double r_shell = 0.40,
                                bool fractions = false);

// Analytic measure of a ball (disc in 2D) of radius r.
template <int dim>
double ball_measure(double r);

// Four materials (1..4) meeting along a line through the box, tilted against the grid.
LabelVolume<3> four_materials_along_line(std::size_t n);
LabelVolume<2> four_materials_at_point(std::size_t n);

// A Voronoi polycrystal: grains labelled 1..grains around seeded random centres; triple lines and
// quadruple points everywhere.
LabelVolume<3> voronoi_polycrystal(std::size_t n, unsigned int grains, std::uint32_t seed);

// Oblique sheets of one and two voxels' thickness (labels 1 and 2) in background 0, and a
// three-voxel sheet (label 3).
LabelVolume<3> thin_sheets(std::size_t n);

// Single-voxel islands of labels 1 and 2 scattered in a block of label 3 and in background 0.
LabelVolume<3> islands(std::size_t n, std::uint32_t seed);

// A ball cut by three box faces (label 1) and a slab through the box (label 2), background 0.
LabelVolume<3> touching_box(std::size_t n);

// Many labels at one place: seven sectors around an axis tilted against the grid, cut by three
// tilted slabs (labels 1..21), in a ball (background 0 outside): seven labels meet along lines
// and fourteen at points, as at the junctions of fine atlases. The seed draws the tilts and
// offsets.
LabelVolume<3> sector_junctions(std::size_t n, std::uint32_t seed);

// Two families of oblique layers, 1.5 and 2 voxels thick, crossing each other (labels 1..12,
// one per pair of layers), in a ball: thin regions meeting at angles. The seed draws the
// directions and offsets.
LabelVolume<3> crossing_sheets(std::size_t n, std::uint32_t seed);

// Independent random labels 0..n_labels-1 per voxel.
template <int dim>
LabelVolume<dim> random_noise(std::size_t n, unsigned int n_labels, std::uint32_t seed);

} // namespace labelmesh::phantoms
