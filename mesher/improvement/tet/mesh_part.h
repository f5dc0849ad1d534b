// A part of a tetrahedral mesh as a mesh of its own, and the way back: the pieces of improving
// a mesh part by part (improve_in_slabs.h), where each part keeps the vertices it shares with
// the rest where they are.
//
// The part has the chosen cells and their vertices, the whole mesh's boundary facets on them,
// the interface facets between two chosen cells, and its rim (the faces towards the rest of the
// mesh, interfaces or not) as boundary facets of id part_rim_boundary_id, so that it is closed.
// Its vertices on cells outside the part are frozen: with improve_tet_mesh's TetImprovementPart
// they neither move nor go, and the rim stays as it was.
#pragma once

#include "mesher/elements/simplex_mesh.h"

#include <cstdint>
#include <vector>

namespace labelmesh {

inline constexpr BoundaryId part_rim_boundary_id = 7;

struct TetMeshPart {
  TetMesh mesh;
  std::vector<std::uint32_t> whole_vertex; // per vertex of the part: its number in the whole
  std::vector<char> frozen;                // per vertex of the part: on a cell outside it
  // The whole mesh's facets the part has (put_back replaces them).
  std::vector<std::size_t> whole_boundary, whole_interfaces;
};

// The cells c with in_part[c] set.
TetMeshPart extract_part(const TetMesh& whole, const std::vector<char>& in_part);

// Puts the improved part back in place of the cells of in_part and their facets: the whole
// mesh's other cells in their order, then the improved part's; its vertices at their new places
// (input_vertex: per vertex of improved, its number in part.mesh, as improve_tet_mesh reports
// it). Vertices no cell uses any more stay until remove_unused_vertices. cell_tag (one entry per
// cell) follows the cells; the part's cells get new_tag.
void put_back(TetMesh& whole, const std::vector<char>& in_part, const TetMeshPart& part,
              const TetMesh& improved, const std::vector<std::uint32_t>& input_vertex,
              std::vector<std::uint32_t>& cell_tag, std::uint32_t new_tag);

// The rim of a mesh that is a part (faces of one cell that are no listed boundary facet), as
// boundary facets of part_rim_boundary_id after the others, in the order of the cells; and
// away again.
void add_rim_facets(TetMesh& mesh);
void remove_rim_facets(TetMesh& mesh);

// Removes the vertices no cell uses, keeping the order of the others; returns, per vertex
// kept, its number before.
std::vector<std::uint32_t> remove_unused_vertices(TetMesh& mesh);

} // namespace labelmesh
