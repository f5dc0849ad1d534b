// Gmsh 4.1 ASCII as msh_writer.cc writes it: $Entities carry the physical tags (material labels of
// the dim-dimensional entities, boundary ids of the (dim-1)-dimensional ones; an entity without a
// physical tag stands for 0), $Nodes and $Elements come in entity blocks, cell c has element tag
// c + 1 and boundary facet f has tag n_cells + f + 1. Binary .msh and other versions are refused.
#include "mesher/input/mesh_input.h"

#include <algorithm>
#include <limits>
#include <map>

namespace labelmesh::input {

namespace {

struct ElementKind {
  int dim = -1;
  bool cube = false;
  int nodes = 0;
};

ElementKind element_kind(std::int64_t type) {
  switch (type) {
  case 1:
    return {1, false, 2}; // 2-node line
  case 2:
    return {2, false, 3}; // 3-node triangle
  case 3:
    return {2, true, 4}; // 4-node quadrangle
  case 4:
    return {3, false, 4}; // 4-node tetrahedron
  case 5:
    return {3, true, 8}; // 8-node hexahedron
  case 15:
    return {0, false, 1}; // 1-node point
  default:
    return {};
  }
}

struct Block {
  int entity_dim = 0;
  std::int64_t physical = 0;
  std::int64_t type = 0;
  ElementKind kind;
  std::size_t first = 0, count = 0; // into the element arrays
};

} // namespace

RawMesh read_msh(const std::string& path, const std::string& bytes) {
  TextReader r(path, bytes);
  RawMesh raw;
  raw.format = "Gmsh 4.1 (.msh)";
  raw.has_boundary = true;
  if (r.at_end() || r.word("$MeshFormat") != "$MeshFormat")
    r.fail("not a Gmsh file (no $MeshFormat)");
  const std::string_view version = r.word("$MeshFormat");
  if (version != "4.1")
    r.fail("Gmsh format version " + std::string(version.substr(0, 20)) + " is not read (only 4.1)");
  if (r.integer("the file type") != 0)
    r.fail("binary .msh is not read (labelmesh writes ASCII)");
  r.integer("the data size");
  r.expect("$EndMeshFormat");

  std::map<std::pair<int, std::int64_t>, std::int64_t> physical; // (dim, entity tag) -> tag
  bool have_entities = false, have_nodes = false, have_elements = false;
  std::size_t n_nodes = 0;
  std::vector<Block> blocks;
  std::vector<std::int64_t> element_tags;
  std::vector<std::uint32_t> element_nodes;
  std::vector<std::size_t> element_start;   // per element: its first node in element_nodes
  std::vector<std::uint32_t> element_block; // per element: its block
  while (!r.at_end()) {
    const std::string section(r.word("a section"));
    if (section == "$PhysicalNames") {
      const std::size_t n = r.count("the number of physical names", 3);
      r.line();
      for (std::size_t i = 0; i < n; ++i)
        if (r.at_end())
          r.fail("the file ends in $PhysicalNames (truncated?)");
        else
          r.line();
      r.expect("$EndPhysicalNames");
    } else if (section == "$Entities") {
      have_entities = true;
      std::size_t counts[4];
      for (int d = 0; d < 4; ++d)
        counts[d] = r.count("the number of entities", 5);
      for (int d = 0; d < 4; ++d)
        for (std::size_t i = 0; i < counts[d]; ++i) {
          const std::int64_t tag = r.integer("an entity tag");
          for (int k = 0; k < (d == 0 ? 3 : 6); ++k)
            r.real("an entity's bounding box");
          const std::size_t n_physical = r.count("the number of physical tags", 1);
          std::int64_t tag_value = 0;
          for (std::size_t k = 0; k < n_physical; ++k) {
            const std::int64_t t = r.integer("a physical tag");
            if (k == 0)
              tag_value = t;
          }
          if (d > 0) {
            const std::size_t n_bounding = r.count("the number of bounding entities", 1);
            for (std::size_t k = 0; k < n_bounding; ++k)
              r.integer("a bounding entity");
          }
          if (!physical.emplace(std::make_pair(d, tag), tag_value).second)
            r.fail("entity " + std::to_string(tag) + " of dimension " + std::to_string(d) +
                   " is declared twice");
        }
      r.expect("$EndEntities");
    } else if (section == "$Nodes") {
      if (have_nodes)
        r.fail("a second $Nodes section");
      have_nodes = true;
      const std::size_t n_blocks = r.count("the number of node blocks", 4);
      n_nodes = r.count("the number of nodes", 4);
      r.integer("the smallest node tag");
      r.integer("the largest node tag");
      raw.coordinates.assign(3 * n_nodes, 0.0);
      std::vector<char> seen(n_nodes, 0);
      std::vector<std::uint32_t> tags;
      std::size_t total = 0;
      for (std::size_t b = 0; b < n_blocks; ++b) {
        r.integer("a node block's entity dimension");
        r.integer("a node block's entity tag");
        if (r.integer("a node block's parametric flag") != 0)
          r.fail("parametric nodes are not read");
        const std::size_t n = r.count("the number of nodes in a block", 4);
        if (n > n_nodes - total)
          r.fail("the node blocks hold more than the " + std::to_string(n_nodes) +
                 " nodes of the header");
        total += n;
        tags.resize(n);
        for (auto& t : tags) {
          t = r.index("node tag", n_nodes);
          if (seen[t]++)
            r.fail("node tag " + std::to_string(std::size_t(t) + 1) + " appears twice");
        }
        for (const std::uint32_t t : tags)
          for (int d = 0; d < 3; ++d)
            raw.coordinates[3 * std::size_t(t) + d] = r.real("a node coordinate");
      }
      if (total != n_nodes)
        r.fail("the header announces " + std::to_string(n_nodes) + " nodes, the blocks hold " +
               std::to_string(total));
      r.expect("$EndNodes");
    } else if (section == "$Elements") {
      if (!have_nodes)
        r.fail("$Elements before $Nodes");
      if (have_elements)
        r.fail("a second $Elements section");
      have_elements = true;
      const std::size_t n_blocks = r.count("the number of element blocks", 4);
      const std::size_t n_elements = r.count("the number of elements", 2);
      r.integer("the smallest element tag");
      r.integer("the largest element tag");
      std::size_t total = 0;
      for (std::size_t b = 0; b < n_blocks; ++b) {
        Block block;
        block.entity_dim = static_cast<int>(r.integer("an element block's entity dimension"));
        const std::int64_t entity = r.integer("an element block's entity tag");
        block.type = r.integer("an element type");
        block.kind = element_kind(block.type);
        if (block.kind.nodes == 0)
          r.fail("element type " + std::to_string(block.type) +
                 " is not a point, line, triangle, quadrangle, tetrahedron or hexahedron");
        if (block.kind.dim != block.entity_dim)
          r.fail("element type " + std::to_string(block.type) + " on an entity of dimension " +
                 std::to_string(block.entity_dim));
        const auto it = physical.find({block.entity_dim, entity});
        if (it == physical.end())
          r.fail("element block on undeclared entity " + std::to_string(entity) + " of dimension " +
                 std::to_string(block.entity_dim));
        block.physical = it->second;
        block.count = r.count("the number of elements in a block", block.kind.nodes + 1);
        if (block.count > n_elements - total)
          r.fail("the element blocks hold more than the " + std::to_string(n_elements) +
                 " elements of the header");
        total += block.count;
        block.first = element_tags.size();
        for (std::size_t e = 0; e < block.count; ++e) {
          element_tags.push_back(r.integer("an element tag"));
          element_start.push_back(element_nodes.size());
          element_block.push_back(static_cast<std::uint32_t>(blocks.size()));
          for (int k = 0; k < block.kind.nodes; ++k)
            element_nodes.push_back(r.index("node", n_nodes));
        }
        blocks.push_back(block);
      }
      if (total != n_elements)
        r.fail("the header announces " + std::to_string(n_elements) +
               " elements, the blocks hold " + std::to_string(total));
      r.expect("$EndElements");
    } else if (section.size() > 1 && section[0] == '$') {
      // A section labelmesh does not write ($NodeData, ...): skipped up to its end.
      const std::string end = "$End" + section.substr(1);
      while (r.word("section " + section) != end) {
      }
    } else
      r.fail("expected a section name, found '" + section.substr(0, 40) + "'");
  }
  if (!have_entities || !have_nodes || !have_elements)
    r.fail(std::string("no ") +
           (!have_entities ? "$Entities"
            : !have_nodes  ? "$Nodes"
                           : "$Elements") +
           " section");

  // The cells are the blocks of the highest dimension; facets are those one below.
  for (const Block& b : blocks)
    raw.dim = std::max(raw.dim, b.entity_dim);
  if (raw.dim < 2)
    r.fail("no triangles, quadrangles, tetrahedra or hexahedra");
  std::int64_t cell_type = -1;
  for (const Block& b : blocks)
    if (b.entity_dim == raw.dim) {
      if (cell_type >= 0 && b.type != cell_type)
        r.fail("mixed cell types (" + std::to_string(cell_type) + " and " + std::to_string(b.type) +
               "); labelmesh writes one type per mesh");
      cell_type = b.type;
      raw.cube = b.kind.cube;
    }
  const int facet_type = raw.dim == 2 ? 1 : (raw.cube ? 3 : 2);
  // Elements in tag order: the order labelmesh wrote them in (cells c + 1, facets after them).
  const auto collect = [&](int entity_dim, std::vector<std::uint32_t>& nodes, auto&& add_id) {
    std::vector<std::pair<std::int64_t, std::size_t>> order; // (tag, element)
    for (std::size_t b = 0; b < blocks.size(); ++b)
      if (blocks[b].entity_dim == entity_dim) {
        if (entity_dim == raw.dim - 1 && blocks[b].type != facet_type)
          r.fail("boundary elements of type " + std::to_string(blocks[b].type) + " in a mesh of " +
                 "cells of type " + std::to_string(cell_type));
        for (std::size_t e = 0; e < blocks[b].count; ++e)
          order.emplace_back(element_tags[blocks[b].first + e], blocks[b].first + e);
      }
    std::sort(order.begin(), order.end());
    for (std::size_t i = 1; i < order.size(); ++i)
      if (order[i].first == order[i - 1].first)
        r.fail("element tag " + std::to_string(order[i].first) + " appears twice");
    for (const auto& [tag, e] : order) {
      const Block& b = blocks[element_block[e]];
      const std::size_t start = element_start[e];
      nodes.insert(nodes.end(), element_nodes.begin() + start,
                   element_nodes.begin() + start + b.kind.nodes);
      add_id(b.physical);
    }
  };
  collect(raw.dim, raw.cells, [&](std::int64_t id) {
    if (id < std::numeric_limits<Label>::min() || id > std::numeric_limits<Label>::max())
      r.fail("material tag " + std::to_string(id) + " is no 32-bit label");
    raw.materials.push_back(static_cast<Label>(id));
  });
  collect(raw.dim - 1, raw.facets, [&](std::int64_t id) {
    if (id < 0 || id > std::numeric_limits<std::int32_t>::max())
      r.fail("boundary tag " + std::to_string(id) + " is out of range");
    raw.facet_ids.push_back(static_cast<BoundaryId>(id));
  });
  return raw;
}

} // namespace labelmesh::input
