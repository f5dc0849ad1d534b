#include "mesher/dealii/mesh_per_rank.h"

#include "mesher/elements/simplex_measure.h"
#include "mesher/improvement/tet/mesh_part.h"
#include "mesher/quality/tet_quality.h"

#include <deal.II/base/mpi.h>
#include <deal.II/grid/cell_id.h>
#include <deal.II/grid/reference_cell.h>
#include <deal.II/grid/tria_accessor.h>
#include <deal.II/grid/tria_description.h>
#include <deal.II/grid/tria_iterator.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cstring>
#include <limits>
#include <map>
#include <numeric>
#include <type_traits>

namespace labelmesh {

namespace {

// Every rank calls this at the same point with its own error (empty: none); if any rank has
// one, every rank throws the lowest rank's, so that no rank waits in a later collective.
void agree_on_errors(const MPI_Comm comm, const std::string& error) {
  const std::vector<std::string> errors = dealii::Utilities::MPI::all_gather(comm, error);
  for (unsigned int r = 0; r < errors.size(); ++r)
    if (!errors[r].empty())
      throw Error(errors.size() > 1 && errors[r] == error
                      ? errors[r]
                      : "rank " + std::to_string(r) + ": " + errors[r]);
}

template <typename Body>
void on_every_rank(const MPI_Comm comm, const Body& body) {
  std::string error;
  try {
    body();
  } catch (const std::exception& e) {
    error = e.what();
    if (error.empty())
      error = "unknown error";
  }
  agree_on_errors(comm, error);
}

// A coarse cell's entry of a description: its id, its owner, flat manifolds, no boundary ids.
template <int dim>
dealii::TriangulationDescription::CellData<dim> coarse_cell_info(const std::size_t id,
                                                                 const unsigned int owner) {
  dealii::TriangulationDescription::CellData<dim> info;
  info.id = dealii::CellId(dealii::types::coarse_cell_id(id), {}).template to_binary<dim>();
  info.subdomain_id = owner;
  info.level_subdomain_id = dealii::numbers::invalid_subdomain_id;
  info.manifold_id = dealii::numbers::flat_manifold_id;
  std::fill(info.manifold_line_ids.begin(), info.manifold_line_ids.end(),
            dealii::numbers::flat_manifold_id);
  std::fill(info.manifold_quad_ids.begin(), info.manifold_quad_ids.end(),
            dealii::numbers::flat_manifold_id);
  return info;
}

// This rank's part of the description: its owned cells, the ghost cells that share a vertex
// with them, and the vertices of both, in the whole mesh's order.
template <int dim>
dealii::TriangulationDescription::Description<dim, dim>
describe(const SimplexSlabMesh<dim>& slab, const MPI_Comm comm, const unsigned int rank,
         const std::vector<std::size_t>& first_cell_of_rank, PerRankMeshReport& report) {
  const SimplexMesh<dim>& mesh = slab.mesh;
  const IndexRange owned = slab.cells_owned;
  std::vector<char> near_owned(mesh.n_vertices(), 0);
  for (std::size_t c = owned.begin; c < owned.end; ++c)
    for (const auto v : mesh.cells[c])
      near_owned[v] = 1;
  std::vector<char> included(mesh.n_cells(), 0);
  std::vector<unsigned int> local(mesh.n_vertices(), dealii::numbers::invalid_unsigned_int);
  for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
    bool relevant = c >= owned.begin && c < owned.end;
    for (const auto v : mesh.cells[c])
      relevant = relevant || near_owned[v];
    if (!relevant)
      continue;
    included[c] = 1;
    for (const auto v : mesh.cells[c])
      local[v] = 0;
  }

  dealii::TriangulationDescription::Description<dim, dim> description;
  description.comm = comm;
  description.settings = dealii::TriangulationDescription::Settings::default_setting;
  description.smoothing = dealii::Triangulation<dim>::none;
  unsigned int n_local = 0;
  for (std::size_t v = 0; v < mesh.n_vertices(); ++v)
    if (local[v] == 0) {
      local[v] = n_local++;
      dealii::Point<dim> x;
      for (int d = 0; d < dim; ++d)
        x[d] = mesh.vertices[v][d];
      description.coarse_cell_vertices.push_back(x);
    }

  // Boundary facets by their sorted vertices; boundary ids go to the faces they cover.
  std::map<std::array<std::uint32_t, dim>, BoundaryId> boundary;
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f) {
    auto key = mesh.boundary_facets[f];
    std::sort(key.begin(), key.end());
    boundary.emplace(key, mesh.boundary_ids[f]);
  }
  const dealii::ReferenceCell simplex = dealii::ReferenceCells::get_simplex<dim>();

  description.cell_infos.resize(1);
  for (std::size_t c = 0; c < mesh.n_cells(); ++c) {
    if (!included[c])
      continue;
    const Label label = mesh.materials[c];
    if (label < 0 || std::uint64_t(label) >= dealii::numbers::invalid_material_id)
      throw Error("label " + std::to_string(label) + " cannot be a deal.II material_id");
    std::array<Point<dim>, dim + 1> x;
    for (int k = 0; k <= dim; ++k)
      x[k] = mesh.vertices[mesh.cells[c][k]];
    if (!(simplex_measure<dim>(x) > 0))
      throw Error("a cell of this rank's slab is inverted or flat");

    dealii::CellData<dim> cell(dim + 1);
    for (int k = 0; k <= dim; ++k)
      cell.vertices[k] = local[mesh.cells[c][k]];
    cell.material_id = dealii::types::material_id(label);
    cell.manifold_id = dealii::numbers::flat_manifold_id;
    description.coarse_cells.push_back(cell);

    // The whole mesh's cell number: lower ghosts are the previous rank's last cells, upper
    // ghosts the next rank's first ones.
    std::size_t id;
    unsigned int owner = rank;
    if (c < owned.begin) {
      id = first_cell_of_rank[rank] - owned.begin + c;
      owner = rank - 1;
    } else if (c < owned.end)
      id = first_cell_of_rank[rank] + (c - owned.begin);
    else {
      id = first_cell_of_rank[rank + 1] + (c - owned.end);
      owner = rank + 1;
    }
    (owner == rank ? report.owned_cells : report.ghost_cells) += 1;
    description.coarse_cell_index_to_coarse_cell_id.push_back(dealii::types::coarse_cell_id(id));

    auto info = coarse_cell_info<dim>(id, owner);
    for (const unsigned int f : simplex.face_indices()) {
      std::array<std::uint32_t, dim> key;
      for (int k = 0; k < dim; ++k)
        key[k] = mesh.cells[c][simplex.face_to_cell_vertices(f, k, 1)];
      std::sort(key.begin(), key.end());
      const auto it = boundary.find(key);
      if (it != boundary.end())
        info.boundary_ids.emplace_back(f, dealii::types::boundary_id(it->second));
    }
    description.cell_infos[0].push_back(info);
  }
  return description;
}

// ---------------------------------------------------------------------------------------------
// With improvement: slabs, bands, and the exchange of the bands between neighbouring ranks.

constexpr std::uint32_t no_number = std::numeric_limits<std::uint32_t>::max();

// Vectors of plain values in one buffer, for a neighbour rank.
struct Bytes {
  std::vector<char> data;
  std::size_t at = 0;
  template <typename T>
  void put(const std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const std::uint64_t n = v.size();
    const std::size_t start = data.size();
    data.resize(start + sizeof n + n * sizeof(T));
    std::memcpy(data.data() + start, &n, sizeof n);
    if (n)
      std::memcpy(data.data() + start + sizeof n, v.data(), n * sizeof(T));
  }
  template <typename T>
  std::vector<T> get() {
    std::uint64_t n = 0;
    if (at + sizeof n > data.size())
      throw Error("a neighbour rank's message is shorter than expected");
    std::memcpy(&n, data.data() + at, sizeof n);
    at += sizeof n;
    if (at + n * sizeof(T) > data.size())
      throw Error("a neighbour rank's message is shorter than expected");
    std::vector<T> v(n);
    if (n)
      std::memcpy(v.data(), data.data() + at, n * sizeof(T));
    at += n * sizeof(T);
    return v;
  }
};

using Coordinates = std::array<double, 3>; // points in messages (Eigen's are not plain values)

std::vector<Coordinates> coordinates_of(const std::vector<Point<3>>& x) {
  std::vector<Coordinates> out(x.size());
  for (std::size_t i = 0; i < x.size(); ++i)
    out[i] = {{x[i][0], x[i][1], x[i][2]}};
  return out;
}

std::vector<Point<3>> points_of(const std::vector<Coordinates>& x) {
  std::vector<Point<3>> out(x.size());
  for (std::size_t i = 0; i < x.size(); ++i)
    out[i] = Point<3>(x[i][0], x[i][1], x[i][2]);
  return out;
}

// Sends `out` to rank `to` and receives what rank `from` sends (MPI_PROC_NULL: nobody).
Bytes send_receive(const MPI_Comm comm, const Bytes& out, const int to, const int from) {
  std::uint64_t n_out = out.data.size(), n_in = 0;
  MPI_Sendrecv(&n_out, 1, MPI_UINT64_T, to, 7101, &n_in, 1, MPI_UINT64_T, from, 7101, comm,
               MPI_STATUS_IGNORE);
  Bytes in;
  in.data.resize(n_in);
  // Messages are bands and ghost layers; past INT_MAX bytes they go in pieces.
  constexpr std::uint64_t piece = std::uint64_t(INT_MAX) / 2;
  for (std::uint64_t done_out = 0, done_in = 0; done_out < n_out || done_in < n_in;) {
    const int a = int(std::min(piece, n_out - done_out)), b = int(std::min(piece, n_in - done_in));
    MPI_Sendrecv(out.data.data() + done_out, a, MPI_BYTE, a ? to : MPI_PROC_NULL, 7102,
                 in.data.data() + done_in, b, MPI_BYTE, b ? from : MPI_PROC_NULL, 7102, comm,
                 MPI_STATUS_IGNORE);
    done_out += std::uint64_t(a);
    done_in += std::uint64_t(b);
    if (a == 0 && b == 0)
      break;
  }
  return in;
}

// The image's voxels, once the elements exist and the volume is the caller's to give away.
template <int dim>
void free_voxels(LabelVolume<dim>* volume) {
  if (!volume)
    return;
  std::vector<Label>().swap(volume->labels);
  std::vector<std::vector<float>>().swap(volume->fractions);
}

// Enough for the two repair rounds label maps usually take (Brodmann at 1 and 2 mm: 2 and 1).
constexpr std::size_t first_margin = 6;

// The elements of slab (with one ghost layer), meshed again with a wider margin until the repair
// ended within it (lattice_slab.h): then its cells are the whole lattice's, whatever margin its
// neighbours needed, so a rank decides this alone. slab comes back with the margin used, build
// with the last meshing's statistics; attempts counts the meshings. voxels_to_free (the volume
// itself, or null): its voxels are freed once the repair has ended within the margin, before the
// elements are emitted, where a rank's peak is.
template <int dim>
SimplexSlabMesh<dim>
mesh_slab_until_exact(const LabelVolume<dim>& volume, const MeshingParameters& parameters,
                      LatticeSlab& slab, PhaseLog* log, SimplexBuildStatistics& build,
                      unsigned int& attempts, LabelVolume<dim>* voxels_to_free) {
  slab.ghost_layers = 1; // a unit's elements share vertices with the next layer's only
  for (;;) {
    ++attempts;
    build = {};
    bool exact = false;
    SimplexSlabMesh<dim> result = mesh_simplex_slab(volume, parameters, slab, log, &build,
                                                    [&](const unsigned int repair_rounds) {
                                                      exact = margin_suffices(slab, repair_rounds);
                                                      if (exact)
                                                        free_voxels(voxels_to_free);
                                                      return exact;
                                                    });
    if (exact)
      return result;
    slab.margin = result.repair_rounds + 3 + slab.ghost_layers;
    if (log)
      log->note("repair rounds reach beyond the slab's margin: meshing again with " +
                std::to_string(slab.margin) + " layers");
  }
}

// A rank's part of the mesh while it is improved: vertices in the order of their numbers in
// the whole lattice (as in the whole mesh), per cell its slab (or n_slabs + cut in a band).
struct RankMesh {
  TetMesh mesh;
  std::vector<std::uint64_t> id;
  std::vector<std::uint32_t> tag;
  std::vector<char> shared_lower, shared_upper; // per vertex: on cells of the rank below, above

  std::uint32_t find(const std::uint64_t v) const {
    const auto it = std::lower_bound(id.begin(), id.end(), v);
    return it != id.end() && *it == v ? std::uint32_t(it - id.begin()) : no_number;
  }
  // After the mesh's vertices were renumbered: before[v] is new vertex v's number before.
  void keep_vertices(const std::vector<std::uint32_t>& before) {
    std::vector<std::uint64_t> kept_id(before.size());
    std::vector<char> lower(before.size()), upper(before.size());
    for (std::size_t v = 0; v < before.size(); ++v) {
      kept_id[v] = id[before[v]];
      lower[v] = shared_lower[before[v]];
      upper[v] = shared_upper[before[v]];
    }
    id.swap(kept_id);
    shared_lower.swap(lower);
    shared_upper.swap(upper);
  }
  std::vector<char> shared_elsewhere() const {
    std::vector<char> any(id.size());
    for (std::size_t v = 0; v < id.size(); ++v)
      any[v] = shared_lower[v] | shared_upper[v];
    return any;
  }
  // Adds vertices (ids sorted or not, some already here) and renumbers everything so that the
  // ids stay increasing.
  void add_vertices(const std::vector<std::uint64_t>& ids, const std::vector<Point<3>>& x) {
    std::vector<std::uint64_t> all = id;
    all.insert(all.end(), ids.begin(), ids.end());
    std::sort(all.begin(), all.end());
    all.erase(std::unique(all.begin(), all.end()), all.end());
    std::vector<std::uint32_t> number(id.size());
    for (std::size_t v = 0; v < id.size(); ++v)
      number[v] = std::uint32_t(std::lower_bound(all.begin(), all.end(), id[v]) - all.begin());
    std::vector<Point<3>> position(all.size());
    std::vector<char> lower(all.size(), 0), upper(all.size(), 0);
    for (std::size_t v = 0; v < id.size(); ++v) {
      position[number[v]] = mesh.vertices[v];
      lower[number[v]] = shared_lower[v];
      upper[number[v]] = shared_upper[v];
    }
    for (std::size_t i = 0; i < ids.size(); ++i) {
      const auto v = std::size_t(std::lower_bound(all.begin(), all.end(), ids[i]) - all.begin());
      if (!std::binary_search(id.begin(), id.end(), ids[i]))
        position[v] = x[i];
    }
    for (auto& t : mesh.cells)
      for (auto& v : t)
        v = number[v];
    for (auto& t : mesh.boundary_facets)
      for (auto& v : t)
        v = number[v];
    for (auto& t : mesh.interface_facets)
      for (auto& v : t)
        v = number[v];
    id.swap(all);
    mesh.vertices.swap(position);
    shared_lower.swap(lower);
    shared_upper.swap(upper);
  }
};

// Slab s's own elements, in place (no second copy): ghost cells and facets dropped, vertices
// that only ghosts used removed, the rest in their order (that of their ids). below / above:
// whether slab s has a neighbour slab there, whose ghost cells mark the vertices shared with it.
RankMesh slab_piece(SimplexSlabMesh<3>& slab, const std::size_t s, const bool below,
                    const bool above) {
  TetMesh& m = slab.mesh;
  const IndexRange owned = slab.cells_owned;
  std::vector<char> lower(m.n_vertices(), 0), upper(m.n_vertices(), 0);
  if (below)
    for (std::size_t c = 0; c < owned.begin; ++c)
      for (const auto v : m.cells[c])
        lower[v] = 1;
  if (above)
    for (std::size_t c = owned.end; c < m.n_cells(); ++c)
      for (const auto v : m.cells[c])
        upper[v] = 1;
  const auto keep_range = [](auto& list, const IndexRange range) {
    std::move(list.begin() + std::ptrdiff_t(range.begin), list.begin() + std::ptrdiff_t(range.end),
              list.begin());
    list.resize(range.size());
  };
  keep_range(m.cells, owned);
  keep_range(m.materials, owned);
  keep_range(m.boundary_facets, slab.boundary_owned);
  keep_range(m.boundary_ids, slab.boundary_owned);
  keep_range(m.interface_facets, slab.interfaces_owned);
  keep_range(m.interface_materials, slab.interfaces_owned);
  RankMesh r;
  const std::vector<std::uint32_t> before = remove_unused_vertices(m);
  for (const auto v : before) {
    r.id.push_back(slab.vertex_ids[v]);
    r.shared_lower.push_back(lower[v]);
    r.shared_upper.push_back(upper[v]);
  }
  r.mesh = std::move(m);
  r.tag.assign(r.mesh.n_cells(), std::uint32_t(s));
  slab = {};
  return r;
}

// Lists that grow by exactly what comes: doubling a rank's cell list would leave it half
// empty at the rank's peak.
template <class List>
void grow_by(List& list, const std::size_t more) {
  list.reserve(list.size() + more);
}

// Appends part's cells (tagged tags[c]) and facets to the rank's mesh; local[v] is part vertex
// v's number in the rank's mesh, which has all of them already.
void append_part(RankMesh& r, const TetMesh& part, const std::vector<std::uint32_t>& tags,
                 const std::vector<std::uint32_t>& local) {
  const auto mapped = [&](auto t) {
    for (auto& v : t)
      v = local.at(v);
    return t;
  };
  grow_by(r.mesh.cells, part.n_cells());
  grow_by(r.mesh.materials, part.n_cells());
  grow_by(r.tag, part.n_cells());
  grow_by(r.mesh.boundary_facets, part.boundary_facets.size());
  grow_by(r.mesh.boundary_ids, part.boundary_facets.size());
  grow_by(r.mesh.interface_facets, part.interface_facets.size());
  grow_by(r.mesh.interface_materials, part.interface_facets.size());
  for (std::size_t c = 0; c < part.n_cells(); ++c) {
    r.mesh.cells.push_back(mapped(part.cells[c]));
    r.mesh.materials.push_back(part.materials.at(c));
    r.tag.push_back(tags.at(c));
  }
  for (std::size_t f = 0; f < part.boundary_facets.size(); ++f) {
    r.mesh.boundary_facets.push_back(mapped(part.boundary_facets[f]));
    r.mesh.boundary_ids.push_back(part.boundary_ids.at(f));
  }
  for (std::size_t f = 0; f < part.interface_facets.size(); ++f) {
    r.mesh.interface_facets.push_back(mapped(part.interface_facets[f]));
    r.mesh.interface_materials.push_back(part.interface_materials.at(f));
  }
}

// The rank's improved slabs as one mesh, the first slab's grown by the others: vertices by id
// (those the slabs share once), cells slab after slab with their slabs' tags. Shared with
// other ranks: the first slab's lower and the last slab's upper vertices.
RankMesh merge(std::vector<RankMesh>& pieces) {
  RankMesh r = std::move(pieces[0]);
  // Grown once for all of them, so that no list is ever copied twice.
  std::size_t n_cells = 0, n_boundary = 0, n_interfaces = 0;
  for (std::size_t k = 1; k < pieces.size(); ++k) {
    n_cells += pieces[k].mesh.n_cells();
    n_boundary += pieces[k].mesh.boundary_facets.size();
    n_interfaces += pieces[k].mesh.interface_facets.size();
  }
  grow_by(r.mesh.cells, n_cells);
  grow_by(r.mesh.materials, n_cells);
  grow_by(r.tag, n_cells);
  grow_by(r.mesh.boundary_facets, n_boundary);
  grow_by(r.mesh.boundary_ids, n_boundary);
  grow_by(r.mesh.interface_facets, n_interfaces);
  grow_by(r.mesh.interface_materials, n_interfaces);
  for (std::size_t k = 1; k < pieces.size(); ++k) {
    RankMesh& piece = pieces[k];
    r.add_vertices(piece.id, piece.mesh.vertices); // the shared ones were frozen: equal
    std::vector<std::uint32_t> local(piece.id.size());
    for (std::size_t v = 0; v < local.size(); ++v)
      local[v] = r.find(piece.id[v]);
    if (k + 1 == pieces.size()) {
      std::fill(r.shared_upper.begin(), r.shared_upper.end(), 0);
      for (std::size_t v = 0; v < local.size(); ++v)
        r.shared_upper[local[v]] = piece.shared_upper[v];
    }
    append_part(r, piece.mesh, piece.tag, local);
    piece = {}; // in the rank's mesh now
  }
  return r;
}

// The cells of `tag`, cut out of the rank's mesh for the rank below: vertices (ids, positions,
// whether cells outside the band use them), cells, facets. The rank's own mesh loses them, and
// shared_lower becomes the vertices it still shares with them.
Bytes give_band_side(RankMesh& r, const std::uint32_t tag) {
  std::vector<char> in_part(r.mesh.n_cells(), 0);
  for (std::size_t c = 0; c < r.mesh.n_cells(); ++c)
    in_part[c] = r.tag[c] == tag;
  const TetMeshPart part = extract_part(r.mesh, in_part);
  std::vector<std::uint64_t> ids(part.whole_vertex.size());
  std::vector<char> outside(part.whole_vertex.size());
  for (std::size_t v = 0; v < ids.size(); ++v) {
    ids[v] = r.id[part.whole_vertex[v]];
    outside[v] = part.frozen[v] | r.shared_upper[part.whole_vertex[v]];
  }
  std::vector<std::array<std::uint32_t, 3>> boundary;
  std::vector<BoundaryId> boundary_ids;
  for (std::size_t f = 0; f < part.mesh.boundary_facets.size(); ++f)
    if (part.mesh.boundary_ids[f] != part_rim_boundary_id) {
      boundary.push_back(part.mesh.boundary_facets[f]);
      boundary_ids.push_back(part.mesh.boundary_ids[f]);
    }
  Bytes out;
  out.put(ids);
  out.put(coordinates_of(part.mesh.vertices));
  out.put(outside);
  out.put(part.mesh.cells);
  out.put(part.mesh.materials);
  out.put(boundary);
  out.put(boundary_ids);
  out.put(part.mesh.interface_facets);
  out.put(part.mesh.interface_materials);

  std::vector<char> still_shared(r.id.size(), 0);
  for (std::size_t v = 0; v < part.whole_vertex.size(); ++v)
    still_shared[part.whole_vertex[v]] = part.frozen[v];
  r.shared_lower.swap(still_shared);
  put_back(r.mesh, in_part, part, TetMesh(), {}, r.tag, 0);
  return out;
}

// The upper rank's side of the band of `cut`: appended to the rank's mesh in its order, tagged
// as the band; shared_upper becomes the vertices that the upper rank's other cells use.
void take_band_side(RankMesh& r, Bytes& in, const std::uint32_t tag) {
  const auto ids = in.get<std::uint64_t>();
  const auto x = points_of(in.get<Coordinates>());
  const auto outside = in.get<char>();
  TetMesh side;
  side.cells = in.get<std::array<std::uint32_t, 4>>();
  side.materials = in.get<Label>();
  side.boundary_facets = in.get<std::array<std::uint32_t, 3>>();
  side.boundary_ids = in.get<BoundaryId>();
  side.interface_facets = in.get<std::array<std::uint32_t, 3>>();
  side.interface_materials = in.get<std::array<Label, 2>>();
  r.add_vertices(ids, x);
  std::vector<std::uint32_t> local(ids.size());
  std::fill(r.shared_upper.begin(), r.shared_upper.end(), 0);
  for (std::size_t v = 0; v < ids.size(); ++v) {
    local[v] = r.find(ids[v]);
    r.shared_upper[local[v]] = outside[v];
  }
  append_part(r, side, std::vector<std::uint32_t>(side.n_cells(), tag), local);
}

// Boundary ids of a cell's faces in deal.II's face order (none: no_number).
std::array<std::uint32_t, 4>
face_boundary_ids(const std::array<std::uint32_t, 4>& cell,
                  const std::map<std::array<std::uint32_t, 3>, BoundaryId>& boundary) {
  const dealii::ReferenceCell tet = dealii::ReferenceCells::Tetrahedron;
  std::array<std::uint32_t, 4> ids;
  for (unsigned int f = 0; f < 4; ++f) {
    std::array<std::uint32_t, 3> key;
    for (unsigned int k = 0; k < 3; ++k)
      key[k] = cell[tet.face_to_cell_vertices(f, k, 1)];
    std::sort(key.begin(), key.end());
    const auto it = boundary.find(key);
    ids[f] = it == boundary.end() ? no_number : it->second;
  }
  return ids;
}

// The rank's cells that touch flagged vertices, for a neighbour's ghost layer.
Bytes ghost_layer(const RankMesh& r, const std::vector<char>& flag, const std::size_t first_id,
                  const std::map<std::array<std::uint32_t, 3>, BoundaryId>& boundary) {
  std::vector<std::uint64_t> cell_ids, vertex_ids;
  std::vector<std::array<std::uint64_t, 4>> cells;
  std::vector<std::array<std::uint32_t, 4>> faces;
  std::vector<Label> materials;
  std::vector<char> sent(r.id.size(), 0);
  std::vector<Point<3>> x;
  for (std::size_t c = 0; c < r.mesh.n_cells(); ++c) {
    const auto& t = r.mesh.cells[c];
    if (!(flag[t[0]] || flag[t[1]] || flag[t[2]] || flag[t[3]]))
      continue;
    cell_ids.push_back(first_id + c);
    std::array<std::uint64_t, 4> global;
    for (int k = 0; k < 4; ++k) {
      global[k] = r.id[t[k]];
      if (!sent[t[k]]) {
        sent[t[k]] = 1;
        vertex_ids.push_back(r.id[t[k]]);
        x.push_back(r.mesh.vertices[t[k]]);
      }
    }
    cells.push_back(global);
    faces.push_back(face_boundary_ids(t, boundary));
    materials.push_back(r.mesh.materials[c]);
  }
  Bytes out;
  out.put(cell_ids);
  out.put(cells);
  out.put(faces);
  out.put(materials);
  out.put(vertex_ids);
  out.put(coordinates_of(x));
  return out;
}

std::map<std::array<std::uint32_t, 3>, BoundaryId> boundary_map(const TetMesh& mesh) {
  std::map<std::array<std::uint32_t, 3>, BoundaryId> boundary;
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f) {
    auto key = mesh.boundary_facets[f];
    std::sort(key.begin(), key.end());
    boundary.emplace(key, mesh.boundary_ids[f]);
  }
  return boundary;
}

// The description of the rank's improved cells (owned) and the ghost layers its neighbours
// sent.
dealii::TriangulationDescription::Description<3, 3> describe_improved(
    const RankMesh& r, std::vector<Bytes>& ghosts, const std::vector<unsigned int>& ghost_owner,
    const MPI_Comm comm, const unsigned int rank, const std::size_t first_id,
    const std::map<std::array<std::uint32_t, 3>, BoundaryId>& boundary, PerRankMeshReport& report) {
  struct Cell {
    std::uint64_t id;
    std::array<std::uint64_t, 4> vertices;
    std::array<std::uint32_t, 4> faces;
    Label material;
    unsigned int owner;
  };
  std::vector<Cell> cells;
  std::vector<std::uint64_t> ids = r.id;
  std::vector<Point<3>> x = r.mesh.vertices;
  for (std::size_t c = 0; c < r.mesh.n_cells(); ++c) {
    Cell cell{
        first_id + c, {}, face_boundary_ids(r.mesh.cells[c], boundary), r.mesh.materials[c], rank};
    for (int k = 0; k < 4; ++k)
      cell.vertices[k] = r.id[r.mesh.cells[c][k]];
    cells.push_back(cell);
  }
  report.owned_cells = cells.size();
  for (std::size_t g = 0; g < ghosts.size(); ++g) {
    Bytes& in = ghosts[g];
    const auto cell_ids = in.get<std::uint64_t>();
    const auto vertices = in.get<std::array<std::uint64_t, 4>>();
    const auto faces = in.get<std::array<std::uint32_t, 4>>();
    const auto materials = in.get<Label>();
    const auto vertex_ids = in.get<std::uint64_t>();
    const auto positions = points_of(in.get<Coordinates>());
    for (std::size_t c = 0; c < cell_ids.size(); ++c)
      cells.push_back({cell_ids[c], vertices.at(c), faces.at(c), materials.at(c), ghost_owner[g]});
    ids.insert(ids.end(), vertex_ids.begin(), vertex_ids.end());
    x.insert(x.end(), positions.begin(), positions.end());
    report.ghost_cells += cell_ids.size();
  }
  // Vertices by their numbers in the whole lattice (one position each: shared vertices are the
  // same on both ranks), cells by their ids.
  std::vector<std::size_t> order(ids.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) { return ids[a] < ids[b]; });
  std::vector<std::uint64_t> sorted_ids;
  dealii::TriangulationDescription::Description<3, 3> description;
  description.comm = comm;
  description.settings = dealii::TriangulationDescription::Settings::default_setting;
  description.smoothing = dealii::Triangulation<3>::none;
  for (std::size_t k = 0; k < order.size(); ++k) {
    const std::size_t i = order[k];
    if (!sorted_ids.empty() && sorted_ids.back() == ids[i]) {
      // A vertex this rank shares with a neighbour: both must have it at one place, or the
      // cells around it would not meet.
      if (!(x[i] == x[order[k - 1]]))
        throw Error("the ranks disagree on the position of vertex " + std::to_string(ids[i]));
      continue;
    }
    sorted_ids.push_back(ids[i]);
    dealii::Point<3> p;
    for (int d = 0; d < 3; ++d)
      p[d] = x[i][d];
    description.coarse_cell_vertices.push_back(p);
  }
  std::sort(cells.begin(), cells.end(), [](const Cell& a, const Cell& b) { return a.id < b.id; });
  description.cell_infos.resize(1);
  for (std::size_t c = 0; c < cells.size(); ++c) {
    const Cell& cell = cells[c];
    if (c > 0 && cells[c - 1].id == cell.id)
      throw Error("cell " + std::to_string(cell.id) + " came twice from the neighbour ranks");
    if (cell.material < 0 || std::uint64_t(cell.material) >= dealii::numbers::invalid_material_id)
      throw Error("label " + std::to_string(cell.material) + " cannot be a deal.II material_id");
    dealii::CellData<3> data(4);
    std::array<Point<3>, 4> p;
    for (int k = 0; k < 4; ++k) {
      data.vertices[k] =
          unsigned(std::lower_bound(sorted_ids.begin(), sorted_ids.end(), cell.vertices[k]) -
                   sorted_ids.begin());
      for (int d = 0; d < 3; ++d)
        p[k][d] = description.coarse_cell_vertices[data.vertices[k]][d];
    }
    if (!(simplex_measure<3>(p) > 0))
      throw Error("an improved cell is inverted or flat");
    data.material_id = dealii::types::material_id(cell.material);
    data.manifold_id = dealii::numbers::flat_manifold_id;
    description.coarse_cells.push_back(data);
    description.coarse_cell_index_to_coarse_cell_id.push_back(
        dealii::types::coarse_cell_id(cell.id));
    auto info = coarse_cell_info<3>(cell.id, cell.owner);
    for (unsigned int f = 0; f < 4; ++f)
      if (cell.faces[f] != no_number)
        info.boundary_ids.emplace_back(f, dealii::types::boundary_id(cell.faces[f]));
    description.cell_infos[0].push_back(info);
  }
  return description;
}

// Meshes this rank's slabs, improves them and the bands, and builds tria.
void mesh_and_improve(const LabelVolume<3>& volume, LabelVolume<3>* voxels_to_free,
                      const MeshingParameters& parameters,
                      dealii::parallel::fullydistributed::Triangulation<3>& tria, PhaseLog* log,
                      const PerRankImprovement& improvement, PerRankMeshReport& report) {
  const auto start = std::chrono::steady_clock::now();
  const MPI_Comm comm = tria.get_communicator();
  const unsigned int rank = dealii::Utilities::MPI::this_mpi_process(comm);
  const unsigned int n_ranks = dealii::Utilities::MPI::n_mpi_processes(comm);
  const std::size_t n_slabs = improvement.parameters.slabs ? improvement.parameters.slabs : n_ranks;
  on_every_rank(comm, [&] {
    if (n_slabs < n_ranks)
      throw Error(std::to_string(n_slabs) + " slabs for " + std::to_string(n_ranks) +
                  " ranks: every rank needs one at least");
  });
  const int lower = rank > 0 ? int(rank - 1) : MPI_PROC_NULL;
  const int upper = rank + 1 < n_ranks ? int(rank + 1) : MPI_PROC_NULL;
  report.n_slabs = n_slabs;
  report.first_slab = n_slabs * rank / n_ranks;
  report.end_slab = n_slabs * (rank + 1) / n_ranks;

  // 1. The raw elements of this rank's slabs, with their ghost layers, each meshed again with a
  //    wider margin until its repair ended within it (mesh_slab_until_exact).
  std::vector<SimplexSlabMesh<3>> slabs;
  on_every_rank(comm, [&] {
    if (tria.n_active_cells() != 0)
      throw Error("mesh_per_rank needs an empty triangulation");
    const auto all = partition_into_slabs(volume, parameters, n_slabs, 1, first_margin);
    for (std::size_t s = report.first_slab; s < report.end_slab; ++s) {
      const bool first = s == report.first_slab;
      LatticeSlab slab = all[s];
      SimplexBuildStatistics build;
      // The voxels stay until the last slab's elements exist. Freed before its elements (as
      // without improvement), they leave a hole in the heap that makes the improvement's peak
      // larger, not smaller: 1517 MiB instead of 1270 for Brodmann at 1 mm in 2 slabs on 1 rank.
      slabs.push_back(
          mesh_slab_until_exact<3>(volume, parameters, slab, log, build, report.attempts, nullptr));
      if (first) {
        report.slab = slab;
        report.build = std::move(build);
      }
    }
  });
  free_voxels(voxels_to_free);
  unsigned int rounds = 0;
  for (const auto& slab : slabs)
    rounds = std::max(rounds, slab.repair_rounds);
  report.repair_rounds = dealii::Utilities::MPI::max(rounds, comm);
  // Each slab on its own, its ghost cells dropped: shared with a neighbour slab are the
  // vertices of those cells.
  std::vector<RankMesh> pieces;
  on_every_rank(comm, [&] {
    for (std::size_t k = 0; k < slabs.size(); ++k) {
      const std::size_t s = report.first_slab + k;
      pieces.push_back(slab_piece(slabs[k], s, s > 0, s + 1 < n_slabs));
    }
    slabs.clear();
    slabs.shrink_to_fit();
  });

  // 2. The slabs, each improved in place on its own with the vertices it shares frozen (the
  //    same as improve_in_slabs' copies of them, and whichever rank has them), then as one
  //    mesh.
  TetImprovementParameters p = improvement.parameters;
  if (p.length_scale == 0)
    p.length_scale = report.build.leaf_size;
  p.length_scale = dealii::Utilities::MPI::max(p.length_scale, comm);
  const std::uint32_t band = std::uint32_t(n_slabs); // cut s's band is tagged band + s
  RankMesh r;
  on_every_rank(comm, [&] {
    for (std::size_t k = 0; k < pieces.size(); ++k) {
      RankMesh& piece = pieces[k];
      const auto s = std::uint32_t(report.first_slab + k);
      const std::vector<char> elsewhere = piece.shared_elsewhere();
      std::vector<std::uint32_t> renumbered;
      report.improvements.push_back(
          improve_tagged_part(piece.mesh, piece.tag, s, s, p, &elsewhere, log, &renumbered));
      if (!renumbered.empty())
        piece.keep_vertices(renumbered);
    }
    r = merge(pieces);
  });

  // 3. The bands, found on the slabs' result, as improve_in_slabs does.
  on_every_rank(comm, [&] {
    std::vector<std::uint32_t> band_of(r.mesh.n_cells(), no_number);
    VertexStar cells_of;
    cells_of.build(r.mesh.n_vertices(), r.mesh.cells, {}, p.threads);
    for (std::size_t s = report.first_slab; s + 1 < report.end_slab; ++s) {
      std::vector<char> below(r.id.size(), 0), shared(r.id.size(), 0);
      for (std::size_t c = 0; c < r.mesh.n_cells(); ++c)
        if (r.tag[c] == s)
          for (const auto v : r.mesh.cells[c])
            below[v] = 1;
      for (std::size_t c = 0; c < r.mesh.n_cells(); ++c)
        if (r.tag[c] == s + 1)
          for (const auto v : r.mesh.cells[c])
            shared[v] = below[v];
      mark_band_side(r.mesh, cells_of, r.tag, std::uint32_t(s), shared, improvement.band_rings,
                     std::uint32_t(s), band_of);
      mark_band_side(r.mesh, cells_of, r.tag, std::uint32_t(s + 1), shared, improvement.band_rings,
                     std::uint32_t(s), band_of);
    }
    if (lower != MPI_PROC_NULL)
      mark_band_side(r.mesh, cells_of, r.tag, std::uint32_t(report.first_slab), r.shared_lower,
                     improvement.band_rings, std::uint32_t(report.first_slab - 1), band_of);
    if (upper != MPI_PROC_NULL)
      mark_band_side(r.mesh, cells_of, r.tag, std::uint32_t(report.end_slab - 1), r.shared_upper,
                     improvement.band_rings, std::uint32_t(report.end_slab - 1), band_of);
    for (std::size_t c = 0; c < r.mesh.n_cells(); ++c)
      if (band_of[c] != no_number)
        r.tag[c] = band + band_of[c];
  });

  // 4. The lower side of each cut between ranks goes to the rank below; each band is improved
  //    by the rank that now has all of it.
  Bytes give;
  on_every_rank(comm, [&] {
    if (lower != MPI_PROC_NULL)
      give = give_band_side(r, band + std::uint32_t(report.first_slab - 1));
  });
  Bytes take = send_receive(comm, give, lower, upper);
  on_every_rank(comm, [&] {
    if (upper != MPI_PROC_NULL)
      take_band_side(r, take, band + std::uint32_t(report.end_slab - 1));
    const std::vector<char> elsewhere = r.shared_elsewhere();
    const std::size_t last_cut = upper != MPI_PROC_NULL ? report.end_slab : report.end_slab - 1;
    for (std::size_t s = report.first_slab; s < last_cut; ++s)
      report.improvements.push_back(improve_tagged_part(r.mesh, r.tag, band + std::uint32_t(s),
                                                        std::uint32_t(s), p, &elsewhere, log));
    r.keep_vertices(remove_unused_vertices(r.mesh));
  });

  report.seconds_meshing =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  report.peak_mib_meshing = peak_memory_mib();
  for (const auto& t : r.mesh.cells) {
    const auto& x = r.mesh.vertices;
    const TetQuality q = tet_quality(x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
    report.min_dihedral = std::min(report.min_dihedral, q.min_dihedral);
    report.min_liu_joe = std::min(report.min_liu_joe, q.liu_joe);
    report.cells_below_10 += q.min_dihedral < 10;
    report.cells_below_25 += q.min_dihedral < 25;
  }

  // 5. Both sides of each cut between ranks must name the same vertices, or deal.II would wait
  //    forever for ghost cells: a count and a sum of their numbers, checked by the upper rank.
  {
    const auto fingerprint = [&](const std::vector<char>& flag) {
      std::vector<std::uint64_t> f{0, 0};
      for (std::size_t v = 0; v < flag.size(); ++v)
        if (flag[v]) {
          ++f[0];
          f[1] += r.id[v] * 0x9e3779b97f4a7c15ull;
        }
      return f;
    };
    Bytes mine;
    mine.put(fingerprint(r.shared_upper));
    Bytes theirs = send_receive(comm, mine, upper, lower);
    on_every_rank(comm, [&] {
      if (lower != MPI_PROC_NULL && theirs.get<std::uint64_t>() != fingerprint(r.shared_lower))
        throw Error("the ranks disagree on the vertices they share (an internal error)");
    });
  }

  // 6. Cell ids in rank order, ghost layers from both neighbours, the description.
  const std::vector<std::size_t> counts =
      dealii::Utilities::MPI::all_gather(comm, r.mesh.n_cells());
  std::size_t first_id = 0;
  for (unsigned int k = 0; k < rank; ++k)
    first_id += counts[k];
  for (const auto n : counts)
    report.global_cells += n;
  const auto boundary = boundary_map(r.mesh);
  std::vector<Bytes> ghosts;
  std::vector<unsigned int> ghost_owner;
  {
    Bytes down = ghost_layer(r, r.shared_lower, first_id, boundary);
    Bytes up = ghost_layer(r, r.shared_upper, first_id, boundary);
    Bytes from_upper = send_receive(comm, down, lower, upper);
    Bytes from_lower = send_receive(comm, up, upper, lower);
    if (upper != MPI_PROC_NULL) {
      ghosts.push_back(std::move(from_upper));
      ghost_owner.push_back(rank + 1);
    }
    if (lower != MPI_PROC_NULL) {
      ghosts.push_back(std::move(from_lower));
      ghost_owner.push_back(rank - 1);
    }
  }
  dealii::TriangulationDescription::Description<3, 3> description;
  on_every_rank(comm, [&] {
    if (report.global_cells >= std::numeric_limits<dealii::types::coarse_cell_id>::max())
      throw Error("the mesh has more cells than deal.II's coarse cell ids count");
    if (r.mesh.n_cells() == 0)
      throw Error("its slabs have no elements; use fewer ranks");
    description = describe_improved(r, ghosts, ghost_owner, comm, rank, first_id, boundary, report);
  });
  const std::size_t owned_boundary = r.mesh.boundary_facets.size();
  r = RankMesh();
  tria.create_triangulation(description);
  on_every_rank(comm, [&] {
    std::size_t at_boundary = 0;
    for (const auto& cell : tria.active_cell_iterators())
      if (cell->is_locally_owned())
        for (const unsigned int f : cell->face_indices())
          at_boundary += cell->face(f)->at_boundary();
    if (at_boundary != owned_boundary)
      throw Error("the rank's cells have " + std::to_string(at_boundary) +
                  " boundary faces but the mesh lists " + std::to_string(owned_boundary) +
                  " boundary facets: the mesh is not closed");
  });
}

// voxels_to_free: volume itself, or null to leave it as it is.
template <int dim>
PerRankMeshReport mesh_on_ranks(const LabelVolume<dim>& volume, LabelVolume<dim>* voxels_to_free,
                                const MeshingParameters& parameters,
                                dealii::parallel::fullydistributed::Triangulation<dim>& tria,
                                PhaseLog* log, const PerRankImprovement& improvement) {
  const MPI_Comm comm = tria.get_communicator();
  const unsigned int rank = dealii::Utilities::MPI::this_mpi_process(comm);
  const unsigned int n_ranks = dealii::Utilities::MPI::n_mpi_processes(comm);
  const auto start = std::chrono::steady_clock::now();
  PerRankMeshReport report;
  if (improvement.improve) {
    if constexpr (dim == 3)
      mesh_and_improve(volume, voxels_to_free, parameters, tria, log, improvement, report);
    else
      on_every_rank(comm, [] { throw Error("meshing per rank improves tetrahedra only"); });
    return report;
  }

  // 1. This rank's slab, meshed again with a wider margin until its repair ended within it
  //    (mesh_slab_until_exact): then the cells are the whole mesh's.
  SimplexSlabMesh<dim> slab;
  on_every_rank(comm, [&] {
    if (tria.n_active_cells() != 0)
      throw Error("mesh_per_rank needs an empty triangulation");
    report.slab = partition_into_slabs(volume, parameters, n_ranks, 1, first_margin)[rank];
    slab = mesh_slab_until_exact(volume, parameters, report.slab, log, report.build,
                                 report.attempts, voxels_to_free);
  });
  report.repair_rounds = dealii::Utilities::MPI::max(slab.repair_rounds, comm);

  report.seconds_meshing =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  report.peak_mib_meshing = peak_memory_mib();

  // 2. Coarse cell ids: the ranks' owned cells in slab order, as in the whole mesh.
  const std::vector<std::size_t> counts =
      dealii::Utilities::MPI::all_gather(comm, slab.cells_owned.size());
  std::vector<std::size_t> first_cell_of_rank(n_ranks + 1, 0);
  for (unsigned int r = 0; r < n_ranks; ++r)
    first_cell_of_rank[r + 1] = first_cell_of_rank[r] + counts[r];
  report.global_cells = first_cell_of_rank[n_ranks];

  // 3. The description, and the triangulation.
  dealii::TriangulationDescription::Description<dim, dim> description;
  on_every_rank(comm, [&] {
    if (report.global_cells == 0)
      throw Error("the mesh has no cells");
    if (report.global_cells >= std::numeric_limits<dealii::types::coarse_cell_id>::max())
      throw Error("the mesh has more cells than deal.II's coarse cell ids count");
    if (slab.cells_owned.size() == 0)
      throw Error("its slab (grid-point layers " + std::to_string(report.slab.begin) + " to " +
                  std::to_string(report.slab.end) + ") has no elements; use fewer ranks");
    description = describe(slab, comm, rank, first_cell_of_rank, report);
  });
  const std::size_t owned_boundary = slab.boundary_owned.size();
  slab = {}; // the description has all that is needed
  tria.create_triangulation(description);

  // 4. deal.II's view: positive cells, and boundary faces exactly where the mesh has facets.
  on_every_rank(comm, [&] {
    std::size_t at_boundary = 0;
    for (const auto& cell : tria.active_cell_iterators()) {
      if (!cell->is_locally_owned())
        continue;
      if (!(cell->measure() > 0))
        throw Error("deal.II cell " + cell->id().to_string() + " has measure <= 0");
      for (const unsigned int f : cell->face_indices())
        at_boundary += cell->face(f)->at_boundary();
    }
    if (at_boundary != owned_boundary)
      throw Error("the slab's cells have " + std::to_string(at_boundary) +
                  " boundary faces but the mesh lists " + std::to_string(owned_boundary) +
                  " boundary facets: the mesh is not closed");
  });
  return report;
}

} // namespace

template <int dim>
PerRankMeshReport mesh_per_rank(const LabelVolume<dim>& volume, const MeshingParameters& parameters,
                                dealii::parallel::fullydistributed::Triangulation<dim>& tria,
                                PhaseLog* log, const PerRankImprovement& improvement) {
  return mesh_on_ranks<dim>(volume, nullptr, parameters, tria, log, improvement);
}

template <int dim>
PerRankMeshReport mesh_per_rank(LabelVolume<dim>&& volume, const MeshingParameters& parameters,
                                dealii::parallel::fullydistributed::Triangulation<dim>& tria,
                                PhaseLog* log, const PerRankImprovement& improvement) {
  return mesh_on_ranks<dim>(volume, &volume, parameters, tria, log, improvement);
}

template PerRankMeshReport mesh_per_rank<2>(const LabelVolume<2>&, const MeshingParameters&,
                                            dealii::parallel::fullydistributed::Triangulation<2>&,
                                            PhaseLog*, const PerRankImprovement&);
template PerRankMeshReport mesh_per_rank<2>(LabelVolume<2>&&, const MeshingParameters&,
                                            dealii::parallel::fullydistributed::Triangulation<2>&,
                                            PhaseLog*, const PerRankImprovement&);
template PerRankMeshReport mesh_per_rank<3>(const LabelVolume<3>&, const MeshingParameters&,
                                            dealii::parallel::fullydistributed::Triangulation<3>&,
                                            PhaseLog*, const PerRankImprovement&);
template PerRankMeshReport mesh_per_rank<3>(LabelVolume<3>&&, const MeshingParameters&,
                                            dealii::parallel::fullydistributed::Triangulation<3>&,
                                            PhaseLog*, const PerRankImprovement&);

} // namespace labelmesh
