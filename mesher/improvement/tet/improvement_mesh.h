// The tetrahedral mesh while it is being improved, with what every improvement step needs to
// know about it: which vertices lie on which features, and which cells surround each vertex.
//
// Feature facets are the boundary facets and the interface facets. Each carries a key: the two
// materials it separates, or its material and its boundary id. From the feature facets every
// vertex gets a feature dimension (its "constraint"):
//   interior (3): no feature facet;
//   surface  (2): its feature facets all have one key and form one disk: inside an interface,
//                 a label surface or a box face;
//   curve    (1): on exactly two feature edges of the same kind, where the facets around the edge
//                 are not two of one key: a triple line, an interface meeting the boundary, a box
//                 edge, a non-manifold interface edge;
//   corner   (0): everything else (quadruple points, curve ends, pinches).
// Box-face vertices also remember their faces, so that moves keep them in those planes.
//
// Cells and feature facets keep their numbers while contraction and flips kill some and append
// others; compact() writes the result back into the TetMesh with dead cells and facets and
// unused vertices removed. Meanwhile the feature facets live here only: the TetMesh's facet
// lists are empty from construction to compact(). Topological steps work in rounds: a change marks
// the vertices it touches dirty (their stars are stale) and rebuild() renews stars and
// classification.
#pragma once

#include "mesher/elements/simplex_mesh.h"
#include "mesher/elements/vertex_star.h"
#include "mesher/improvement/tet/measures.h"

#include <cstdint>
#include <limits>
#include <map>
#include <utility>
#include <vector>

namespace labelmesh::tet {

enum FeatureDimension : std::uint8_t { corner = 0, curve = 1, surface = 2, interior = 3 };

// Interface (A, B) with A < B: {A, B}. Boundary facet of material A with id i: {A, -1 - i}, which
// no label value of the second slot can be confused with because the second slot is 64 bits.
using FeatureKey = std::pair<Label, std::int64_t>;

// Volume drift of moves made concurrently: per key the sum over one block's moves, in the order
// of the moves, added to the drift afterwards (move_schedule.h).
using DriftLog = std::vector<std::pair<std::uint32_t, double>>;

class ImprovementMesh {
public:
  // length_scale 0: estimated as the leaf width of a dual contouring mesh, (12 mean |V|)^(1/3).
  // local_feature_scale: the feature cap of each vertex scales with its own mean edge length.
  // threads: for the stars and the classification (the same result on any number).
  // frozen (if given, one flag per vertex): vertices that stay where they are and stay in the
  // mesh, as the vertices a part of a mesh shares with the rest (meshing per rank).
  ImprovementMesh(TetMesh& mesh, double length_scale, bool local_feature_scale = false,
                  unsigned int threads = 1, const std::vector<char>* frozen = nullptr);

  // Stars (vertex -> alive cells, vertex -> alive feature facets) and classification.
  void rebuild();
  // Only the vertex -> cell stars (after flips, which leave the features alone).
  void rebuild_cell_stars();
  // Writes cells, materials, boundary and interface facets back; renumbers the vertices (in
  // their order). input_vertex, if given, receives each kept vertex's number before.
  void compact(std::vector<std::uint32_t>* input_vertex = nullptr);

  TetMesh& mesh;
  unsigned int threads = 1;
  std::vector<char> cell_alive;

  std::vector<std::array<std::uint32_t, 3>> facets; // oriented as in the input lists
  std::vector<std::uint32_t> facet_key;             // index into keys
  std::vector<char> facet_alive;
  std::vector<FeatureKey> keys;
  bool key_is_boundary(const std::uint32_t k) const { return keys[k].second < 0; }
  BoundaryId boundary_id(const std::uint32_t k) const {
    return static_cast<BoundaryId>(-1 - keys[k].second);
  }

  // Volume moved across each key's facets (first order, positive along the facet normals) by
  // the moves of feature vertices; the geometric flow gives it back. Concurrent moves log their
  // drift instead of adding it.
  std::vector<double> volume_drift;
  void record_move(std::uint32_t v, const Point<3>& displacement, DriftLog* log = nullptr);

  // Alive facets per key and alive cells per material: no contraction may remove the last one.
  std::vector<std::size_t> facets_per_key;
  std::map<Label, std::size_t> cells_per_material;

  std::vector<char> vertex_alive;
  // Vertices that never move nor go (empty: none); the classification makes them corners, so
  // that flow and volume restoration leave them, and contraction and corner moves check this.
  std::vector<char> frozen;
  bool is_frozen(const std::uint32_t v) const { return !frozen.empty() && frozen[v]; }
  // Input positions, for the feature caps only: floats relative to the first vertex (their
  // error is 1e-7 of the mesh's extent, the caps are a fraction of a leaf) halve a mesh-sized
  // array.
  std::vector<Eigen::Vector3f> original_position;
  Point<3> original_origin = Point<3>::Zero();
  double length_scale = 1;
  std::vector<double> feature_scale; // per vertex, with local_feature_scale; else length_scale

  VertexStar cells_of, facets_of;
  std::vector<std::uint8_t> dimension;    // FeatureDimension
  std::vector<std::uint8_t> box_faces;    // bit i: on box face i (boundary id i < 6)
  std::vector<std::uint32_t> surface_key; // the key of a surface vertex's facets
  // Neighbours along feature curves (for curve vertices exactly two; corners may have many).
  std::vector<std::size_t> curve_offsets;
  std::vector<std::uint32_t> curve_neighbours;
  std::vector<char> dirty;

  // Box face planes: unit outward normal and offset (n.x = offset) per boundary id 0..5.
  std::array<Point<3>, 6> box_normal;
  std::array<double, 6> box_offset{};

  bool has_normal_freedom(const std::uint32_t v) const {
    return dimension[v] == surface && box_faces[v] == 0;
  }
  const std::uint32_t* curve_begin(const std::uint32_t v) const {
    return curve_neighbours.data() + curve_offsets[v];
  }
  const std::uint32_t* curve_end(const std::uint32_t v) const {
    return curve_neighbours.data() + curve_offsets[v + 1];
  }

  // Unit normal of a surface vertex: the area-weighted normal of its (consistently oriented)
  // feature facets.
  Point<3> surface_normal(std::uint32_t v) const;
  // Unit tangent of a curve vertex: from one curve neighbour to the other.
  Point<3> curve_tangent(std::uint32_t v) const;
  // The part of a displacement the vertex may make without leaving its features to first order:
  // all of it inside, the tangential part on a surface, the part along the curve on a curve,
  // nothing at a corner; box-face vertices never leave their planes.
  // With free_corners, a corner may move in any direction (in its box-face planes).
  Point<3> allowed_displacement(std::uint32_t v, const Point<3>& d,
                                bool free_corners = false) const;
  // Removes the components along the normals of the box faces the vertex lies on.
  Point<3> keep_on_box_faces(std::uint32_t v, Point<3> d) const;
  // Whether a feature vertex at x stays within max_feature_displacement of its input position.
  bool within_feature_cap(std::uint32_t v, const Point<3>& x, double cap) const;

  // Smallest mean ratio of the alive cells around v with v placed at x (negative if any is
  // inverted or flat), and whether cell c contains vertex v.
  double star_min_quality(std::uint32_t v, const Point<3>& x) const;
  double star_min_quality(std::uint32_t v) const { return star_min_quality(v, mesh.vertices[v]); }
  // Smallest mean ratio and smallest dihedral angle (degrees) around v with v at x; both
  // negative if a cell is inverted or flat.
  struct StarShape {
    double min_liu_joe, min_dihedral;
  };
  StarShape star_shape(std::uint32_t v, const Point<3>& x) const;
  StarShape star_shape(std::uint32_t v) const { return star_shape(v, mesh.vertices[v]); }
  // Whether every alive cell around v, with v at x, is within the bounds (stops at the first
  // that is not; tests `first`, or else the cell with the smallest cached dihedral angle, first).
  static constexpr std::uint32_t no_cell = std::numeric_limits<std::uint32_t>::max();
  bool star_within(std::uint32_t v, const Point<3>& x, const ShapeBounds& bounds,
                   std::uint32_t first = no_cell) const;
  // One pass over the alive cells around v: the cached worst figures and the cell with the
  // smallest dihedral angle, the largest edge ratio, and the shortest edge at v.
  struct StarSummary {
    double min_liu_joe, min_dihedral, max_edge_ratio, shortest_edge;
    std::uint32_t worst_cell;
  };
  StarSummary star_summary(std::uint32_t v) const;
  double star_max_edge_ratio(std::uint32_t v) const { return star_summary(v).max_edge_ratio; }
  double cell_quality(std::uint32_t c) const;
  double cell_min_dihedral(std::uint32_t c) const;

  // Per cell mean ratio and smallest dihedral angle (degrees; both -1 if inverted), filled by
  // measure_quality and kept current by every step that moves vertices or makes cells.
  std::vector<float> cached_liu_joe, cached_dihedral;
  void refresh_cell(std::uint32_t c);
  // Appends an alive cell with current cached figures; returns its number. The cell arrays grow
  // by a few percent at a time, not twofold: a mesh of tens of millions of cells has no room to
  // double.
  std::uint32_t add_cell(const std::array<std::uint32_t, 4>& cell, Label material);
  // Puts an alive cell in place of the dead cell c (whose stars are stale until the next
  // rebuild); returns c.
  std::uint32_t replace_cell(std::uint32_t c, const std::array<std::uint32_t, 4>& cell,
                             Label material);
  void refresh_star(std::uint32_t v);
  StarShape cached_star_shape(std::uint32_t v) const;
  bool contains(const std::uint32_t c, const std::uint32_t v) const {
    const auto& t = mesh.cells[c];
    return t[0] == v || t[1] == v || t[2] == v || t[3] == v;
  }

  std::size_t n_alive_cells() const;

private:
  void classify();
  // Classifies vertices first..last-1; their curve neighbours go to curve_list in vertex order,
  // each vertex's first position in curve_list to curve_offsets.
  void classify_range(std::size_t first, std::size_t last, std::vector<std::uint32_t>& curve_list);
};

} // namespace labelmesh::tet
