// Checks that a simplex mesh is a valid, conforming finite element mesh: what the tests assert and
// what `labelmesh check` reports.
#pragma once

#include "mesher/elements/simplex_mesh.h"

#include <string>

namespace labelmesh {

struct ConformityReport {
  std::size_t non_positive_cells = 0;        // measure <= 0
  std::size_t over_shared_facets = 0;        // facets shared by more than two cells
  std::size_t open_facets = 0;               // facets of one cell that are not boundary facets
  std::size_t unmatched_boundary_facets = 0; // listed boundary facets that are not open facets
  std::size_t misoriented_boundary_facets = 0;
  std::size_t interface_mismatches = 0; // facets between two materials not listed as interface
                                        // facets exactly once with the right orientation, or
                                        // listed ones that are not such facets
  std::size_t duplicate_vertices = 0;   // distinct vertices at the same position
  std::size_t unused_vertices = 0;
  std::size_t interior_facets = 0, boundary_facets = 0, interface_facets = 0;

  bool ok() const {
    return non_positive_cells == 0 && over_shared_facets == 0 && open_facets == 0 &&
           unmatched_boundary_facets == 0 && misoriented_boundary_facets == 0 &&
           interface_mismatches == 0 && duplicate_vertices == 0 && unused_vertices == 0;
  }
  std::string summary() const;
};

// The same report on any number of threads.
template <int dim>
ConformityReport check_conformity(const SimplexMesh<dim>& mesh, unsigned int threads = 1);

// Signed measure (volume or area) of cell c.
template <int dim>
double cell_measure(const SimplexMesh<dim>& mesh, std::size_t c);

} // namespace labelmesh
