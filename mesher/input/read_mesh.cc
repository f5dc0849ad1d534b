#include "mesher/input/read_mesh.h"

#include "mesher/input/mesh_input.h"
#include "mesher/output/write_mesh.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace labelmesh {

namespace input {

std::string read_whole_file(const std::string& path) {
  // A directory opens and reports a size near 2^63: refused before anything is allocated.
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw Error(path + ": is a directory, not a file");
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in)
    throw Error(path + ": cannot open (" + std::strerror(errno) + ")");
  const std::streamoff size = in.tellg();
  if (size < 0)
    throw Error(path + ": cannot read (not a regular file?)");
  std::string bytes(static_cast<std::size_t>(size), '\0');
  in.seekg(0);
  if (!in.read(bytes.data(), size))
    throw Error(path + ": cannot read");
  return bytes;
}

} // namespace input

namespace {

// Checks what every format must satisfy, whoever read it.
void validate(const std::string& path, const input::RawMesh& raw) {
  const auto fail = [&](const std::string& what) { throw Error(path + ": " + what); };
  const std::size_t nv = raw.n_vertices(), nc = raw.materials.size();
  if (nc == 0)
    fail("the file holds no cells");
  if (raw.cells.size() != nc * std::size_t(raw.vertices_per_cell()))
    fail("internal reader error: cells and materials disagree");
  if (nv > std::size_t(0x7fffffff))
    fail("too many vertices (" + std::to_string(nv) + ")");
  for (std::size_t i = 0; i < raw.coordinates.size(); ++i)
    if (!std::isfinite(raw.coordinates[i]))
      fail("vertex " + std::to_string(i / 3 + 1) + " has a non-finite coordinate");
  for (std::size_t i = 0; i < raw.cells.size(); ++i)
    if (raw.cells[i] >= nv)
      fail("cell " + std::to_string(i / raw.vertices_per_cell() + 1) + " refers to vertex " +
           std::to_string(std::size_t(raw.cells[i]) + 1) + " of " + std::to_string(nv));
  for (std::size_t i = 0; i < raw.facets.size(); ++i)
    if (raw.facets[i] >= nv)
      fail("boundary facet " + std::to_string(i / raw.vertices_per_facet() + 1) +
           " refers to vertex " + std::to_string(std::size_t(raw.facets[i]) + 1) + " of " +
           std::to_string(nv));
  if (raw.facets.size() != raw.facet_ids.size() * std::size_t(raw.vertices_per_facet()))
    fail("internal reader error: boundary facets and ids disagree");
}

// The local outward facets of a cell, in labelmesh's conventions (conformity.h, cube_mesh.h).
template <int dim>
std::vector<std::vector<std::uint32_t>> outward_facets(const SimplexMesh<dim>& mesh,
                                                       std::size_t c) {
  std::vector<std::vector<std::uint32_t>> facets;
  for (int k = 0; k <= dim; ++k) {
    std::vector<std::uint32_t> f;
    for (int v = 0; v <= dim; ++v)
      if (v != k)
        f.push_back(mesh.cells[c][v]);
    if (k % 2 == 1)
      std::swap(f[0], f[1]);
    facets.push_back(f);
  }
  return facets;
}

template <int dim>
std::vector<std::vector<std::uint32_t>> outward_facets(const CubeMesh<dim>& mesh, std::size_t c) {
  std::vector<std::vector<std::uint32_t>> facets;
  for (const auto& face : cube_faces<dim>()) {
    std::vector<std::uint32_t> f;
    for (const int k : face)
      f.push_back(mesh.cells[c][k]);
    facets.push_back(f);
  }
  return facets;
}

template <typename Mesh, int dim>
Mesh build(const std::string& path, input::RawMesh& raw, const int* order) {
  Mesh mesh;
  constexpr int nv = Mesh::vertices_per_cell;
  constexpr int nf = std::tuple_size_v<typename decltype(mesh.boundary_facets)::value_type>;
  const std::size_t n_vertices = raw.n_vertices();
  mesh.vertices.resize(n_vertices);
  for (std::size_t v = 0; v < n_vertices; ++v)
    for (int d = 0; d < dim; ++d)
      mesh.vertices[v][d] = raw.coordinates[3 * v + d];
  mesh.cells.resize(raw.materials.size());
  for (std::size_t c = 0; c < mesh.cells.size(); ++c)
    for (int i = 0; i < nv; ++i)
      mesh.cells[c][order ? order[i] : i] = raw.cells[c * nv + i];
  mesh.materials = std::move(raw.materials);
  mesh.boundary_ids = std::move(raw.facet_ids);
  mesh.boundary_facets.resize(mesh.boundary_ids.size());
  for (std::size_t f = 0; f < mesh.boundary_facets.size(); ++f) {
    std::array<std::uint32_t, nf> facet;
    std::copy_n(raw.facets.begin() + f * nf, nf, facet.begin());
    if (!raw.facet_cells.empty()) {
      // Oriented by its cell: the cell's outward facet with the same vertices.
      const std::uint32_t c = raw.facet_cells[f];
      auto key = facet;
      std::sort(key.begin(), key.end());
      bool found = false;
      for (const auto& candidate : outward_facets(mesh, c)) {
        auto sorted = candidate;
        std::sort(sorted.begin(), sorted.end());
        if (std::equal(sorted.begin(), sorted.end(), key.begin())) {
          std::copy(candidate.begin(), candidate.end(), facet.begin());
          found = true;
        }
      }
      if (!found)
        throw Error(path + ": boundary facet " + std::to_string(f + 1) + " is no face of cell " +
                    std::to_string(c + 1));
    }
    mesh.boundary_facets[f] = facet;
  }
  return mesh;
}

} // namespace

MeshFile read_mesh_file(const std::string& path) {
  const std::string extension = file_extension(path);
  input::RawMesh (*reader)(const std::string&, const std::string&) = nullptr;
  if (extension == ".vtu")
    reader = input::read_vtu;
  else if (extension == ".msh")
    reader = input::read_msh;
  else if (extension == ".mesh")
    reader = input::read_medit;
  else if (extension == ".inp")
    reader = input::read_abaqus;
  else
    throw Error(path + ": unknown mesh format '" + extension +
                "' (labelmesh reads .vtu, .msh, .mesh and .inp)");
  const std::string bytes = input::read_whole_file(path);
  input::RawMesh raw = reader(path, bytes);
  validate(path, raw);

  MeshFile file;
  file.format = raw.format;
  file.boundary_in_file = raw.has_boundary;
  if (!raw.cube) {
    if (raw.dim == 2)
      file.mesh = build<SimplexMesh<2>, 2>(path, raw, nullptr);
    else
      file.mesh = build<SimplexMesh<3>, 3>(path, raw, nullptr);
  } else if (raw.dim == 2)
    file.mesh = build<CubeMesh<2>, 2>(path, raw, cube_cyclic_order<2>().data());
  else
    file.mesh = build<CubeMesh<3>, 3>(path, raw, cube_cyclic_order<3>().data());
  return file;
}

} // namespace labelmesh
