// Edge contraction (seed paper, 5.1): the element with the worst edge ratio loses its shortest
// edge, repeatedly, until no edge ratio exceeds the threshold.
//
// Contracting a onto b removes a and the cells around the edge ab; a's other cells get b. It is
// made only if
//  - a may move to b: an interface or boundary vertex only along an edge of its surface, a curve
//    vertex only along its curve, a corner only along a curve onto another corner (so b has an
//    equal or higher constraint on a feature a belongs to), and a box-face vertex only onto a
//    vertex of the same faces; no interface loses its last facet, no material its last cell; a
//    feature vertex only onto a vertex within max_feature_displacement of its input position;
//  - the topology survives: the link condition holds for the tet complex (closed by a vertex at
//    infinity over the boundary), for the complex of interface and boundary facets, and for the
//    feature curves. This also excludes the seed's Fig. 10 case (a vertex inside a triangle or
//    tet), which is resolved by removing the embedded vertex first;
//  - no new cell is inverted or flat and the neighbourhood gets better (ContractionGoal).
// Needles (edge ratio above the threshold) are worked on worst first, then (on request) elements
// below the dihedral or Liu-Joe target, which may have a short edge that is better gone.
#pragma once

#include "mesher/improvement/tet/improvement_mesh.h"
#include "mesher/improvement/tet/tet_improvement_parameters.h"

#include <cstddef>
#include <vector>

namespace labelmesh::tet {

// Why a contraction is not made, in the order of the checks.
enum class ContractionRefusal {
  none,
  corner,            // a is a corner and b no corner at the other end of a curve edge
  leaves_box_face,   // b is not on all of a's box faces
  not_along_feature, // ab is not an edge of a's surface or curve
  too_far,           // b is farther from a's input position than features may move
  topology,          // a link condition fails
  feature_vanishes,  // the last facet of an interface or the last cell of a material would go
  inverts,           // a new cell would be inverted or flat
  no_improvement     // the neighbourhood would not get better
};

const char* to_string(ContractionRefusal refusal);

// What a contraction must achieve besides validity: for needles a smaller worst edge ratio
// around a, with the worst Liu-Joe ratio dropping to min(before, 0.2) at most; for slivers and
// caps with a short edge a better worst of (smallest dihedral / its target, Liu-Joe / its
// target), with the worst edge ratio growing to max(before, threshold) at most; for removing
// embedded vertices nothing.
enum class ContractionGoal { edge_ratio, shape, validity };

struct ContractionCheck {
  ContractionRefusal refusal = ContractionRefusal::none;
  double new_min_quality = 0;  // worst Liu-Joe ratio of the changed cells
  double new_min_dihedral = 0; // their smallest dihedral angle (degrees)
  // On a topology refusal: the vertices adjacent to both ends, among which an embedded vertex
  // (the seed's Fig. 10 case) would be.
  std::vector<std::uint32_t> common_neighbours;
};

// Whether a may be contracted onto b.
ContractionCheck check_contraction(const ImprovementMesh& mesh, std::uint32_t a, std::uint32_t b,
                                   ContractionGoal goal = ContractionGoal::edge_ratio,
                                   const TetImprovementParameters& targets = {});

// Contracts a onto b (check first). Marks the touched vertices dirty.
void contract(ImprovementMesh& mesh, std::uint32_t a, std::uint32_t b);

// The seed's Fig. 10 case: a vertex with few cells that fill a triangle or tet of its
// neighbours blocks the contraction of that triangle's or tet's edges. Removes it by contracting
// it onto the neighbour that leaves the best tets (if any may take it); returns whether it did.
bool remove_embedded_vertex(ImprovementMesh& mesh, std::uint32_t p,
                            const TetImprovementParameters& parameters = {});

struct EdgeContractionStatistics {
  std::size_t contractions = 0;
  std::size_t embedded_vertices_removed = 0; // Fig. 10 cases resolved
  unsigned int rounds = 0;
};

// Needles; with slivers also the elements below the dihedral and Liu-Joe targets (the driver
// asks for those only once smoothing and optimization had their go).
EdgeContractionStatistics contract_edges(ImprovementMesh& mesh,
                                         const TetImprovementParameters& parameters, bool slivers);

} // namespace labelmesh::tet
