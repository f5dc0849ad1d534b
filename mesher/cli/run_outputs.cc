#include "mesher/cli/run_outputs.h"

#include "mesher/output/atomic_file.h"
#include "mesher/output/surface_writer.h"
#include "mesher/output/write_mesh.h"

#include <filesystem>
#include <map>

namespace labelmesh {

void check_writable(const std::string& filename) {
  if (filename.empty())
    return;
  std::error_code ec;
  if (std::filesystem::is_directory(filename, ec))
    throw Error("cannot write " + filename + ": it is a directory");
  AtomicFile probe(filename); // removed again when it goes out of scope
}

template <int dim>
void write_interfaces(const SimplexMesh<dim>& mesh, const std::string& pattern,
                      OutputFiles& outputs) {
  const std::string extension = file_extension(pattern);
  const std::string stem = pattern.substr(0, pattern.size() - extension.size());
  std::map<std::pair<Label, Label>, std::vector<std::size_t>> by_pair;
  for (std::size_t f = 0; f < mesh.interface_facets.size(); ++f)
    by_pair[{mesh.interface_materials[f][0], mesh.interface_materials[f][1]}].push_back(f);
  for (const auto& [pair, facets] : by_pair) {
    std::map<std::uint32_t, std::uint32_t> local;
    std::vector<Point<dim>> vertices;
    std::vector<std::array<std::uint32_t, dim>> elements;
    for (const auto f : facets) {
      std::array<std::uint32_t, dim> e;
      for (int k = 0; k < dim; ++k) {
        const auto v = mesh.interface_facets[f][k];
        const auto it = local.emplace(v, static_cast<std::uint32_t>(vertices.size()));
        if (it.second)
          vertices.push_back(mesh.vertices[v]);
        e[k] = it.first->second;
      }
      elements.push_back(e);
    }
    const std::string name =
        stem + "_" + std::to_string(pair.first) + "_" + std::to_string(pair.second) + extension;
    if constexpr (dim == 3)
      write_surface(vertices, elements, name);
    else {
      std::vector<std::vector<std::uint32_t>> lines;
      for (const auto& e : elements)
        lines.push_back({e[0], e[1]});
      write_polylines(vertices, lines, name);
    }
    outputs.written(name);
  }
}

template void write_interfaces<2>(const SimplexMesh<2>&, const std::string&, OutputFiles&);
template void write_interfaces<3>(const SimplexMesh<3>&, const std::string&, OutputFiles&);

} // namespace labelmesh
