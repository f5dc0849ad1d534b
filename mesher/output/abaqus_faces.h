// Abaqus' face numbering (S1, S2, ...) of the elements labelmesh writes, shared by the writer and
// the reader of .inp files.
#pragma once

#include <array>

namespace labelmesh::internal {

// Abaqus face k (S1, S2, ...) of a C3D4 / CPS3 element, by 0-based local node numbers.
template <int dim>
constexpr std::array<std::array<int, dim>, dim + 1> abaqus_faces();
template <>
constexpr std::array<std::array<int, 2>, 3> abaqus_faces<2>() {
  return {{{0, 1}, {1, 2}, {2, 0}}};
}
template <>
constexpr std::array<std::array<int, 3>, 4> abaqus_faces<3>() {
  return {{{0, 1, 2}, {0, 3, 1}, {1, 3, 2}, {2, 3, 0}}};
}

// Abaqus face k of a CPS4 / C3D8 element, by 0-based positions in Abaqus' node order.
template <int dim>
constexpr std::array<std::array<int, (1 << (dim - 1))>, 2 * dim> abaqus_cube_faces() {
  if constexpr (dim == 2)
    return {{{0, 1}, {1, 2}, {2, 3}, {3, 0}}};
  else
    return {{{0, 1, 2, 3}, {4, 7, 6, 5}, {0, 4, 5, 1}, {1, 5, 6, 2}, {2, 6, 7, 3}, {3, 7, 4, 0}}};
}

} // namespace labelmesh::internal
