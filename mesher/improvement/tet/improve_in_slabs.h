// The tet improvement of a mesh cut into slabs, slab by slab, so that each rank of a mesh made
// per rank improves its own slabs (mesher/dealii/mesh_per_rank.h). The result depends on the
// slabs, never on who improves them:
//  1. every slab on its own, the vertices it shares with other slabs frozen
//     (improve_tet_mesh with TetImprovementPart; the rim stays as meshed);
//  2. around every cut between slabs s and s + 1, a band: the cells of each of the two slabs
//     within band_rings rings of cells (through that slab's cells) of the vertices the slabs
//     share. Each band on its own, its rim frozen; its cells then belong to slab s.
// The frozen vertices of step 1 lie inside the bands, so no vertex stays as meshed; bands of
// neighbouring cuts may touch, but not overlap (a slab too thin for two bands is an Error), so
// that they can be improved at the same time.
#pragma once

#include "mesher/elements/simplex_mesh.h"
#include "mesher/elements/vertex_star.h"
#include "mesher/improvement/tet/tet_improvement_parameters.h"
#include "mesher/improvement/tet/tet_improvement_report.h"
#include "mesher/report/phase_log.h"

#include <cstdint>
#include <vector>

namespace labelmesh {

struct SlabImprovementReport {
  std::vector<TetImprovementReport> slabs, bands; // step 1 per slab, step 2 per cut
  std::vector<std::size_t> band_cells;            // per cut
  // The whole mesh's, as improve_tet_mesh reports it: before, after and the misses measured on
  // the whole mesh; the steps of every slab and band, named "slab 1: edge contraction", ...,
  // "band 1: ..." (band s between slabs s and s + 1); the slabs' vertex classes summed (vertices
  // on a cut count in both slabs).
  TetImprovementReport whole;
};

// Rings of cells on each side of a cut that its band takes, unless told otherwise.
constexpr unsigned int default_band_rings = 3;

// slab_of_cell: per cell its slab, 0 .. n_slabs - 1; it follows the cells (band cells go to the
// lower slab). Unused vertices are removed at the end.
SlabImprovementReport improve_in_slabs(TetMesh& mesh, std::vector<std::uint32_t>& slab_of_cell,
                                       std::uint32_t n_slabs,
                                       const TetImprovementParameters& parameters,
                                       unsigned int band_rings = default_band_rings,
                                       PhaseLog* log = nullptr);

// The pieces, for meshes whose slabs live on several ranks (mesh_per_rank.h).

// Improves the cells tagged `selected` as one part (mesh_part.h), their vertices on other cells
// and those flagged in shared_elsewhere (if given: per vertex, on cells this mesh does not have)
// frozen; puts them back tagged new_tag. Nothing happens without such cells. When every cell is
// selected the mesh is improved in place (no copy): then its vertices are renumbered, and
// renumbered (if given) receives each one's number before; else it is left empty.
TetImprovementReport improve_tagged_part(TetMesh& mesh, std::vector<std::uint32_t>& tag,
                                         std::uint32_t selected, std::uint32_t new_tag,
                                         const TetImprovementParameters& parameters,
                                         const std::vector<char>* shared_elsewhere = nullptr,
                                         PhaseLog* log = nullptr,
                                         std::vector<std::uint32_t>* renumbered = nullptr);

// One side of a cut's band: sets band_of[c] = cut for the cells tagged `side` within `rings`
// rings (through such cells) of the vertices flagged in `shared`; cells_of is the mesh's
// vertex -> cell star. Throws Error where a cell is in another cut's band already.
void mark_band_side(const TetMesh& mesh, const VertexStar& cells_of,
                    const std::vector<std::uint32_t>& tag, std::uint32_t side,
                    const std::vector<char>& shared, unsigned int rings, std::uint32_t cut,
                    std::vector<std::uint32_t>& band_of);

} // namespace labelmesh
