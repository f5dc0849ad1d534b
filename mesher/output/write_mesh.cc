#include "mesher/output/write_mesh.h"

#include "mesher/output/abaqus_writer.h"
#include "mesher/output/medit_writer.h"
#include "mesher/output/msh_writer.h"
#include "mesher/output/vtu_writer.h"

#include <algorithm>
#include <cctype>

namespace labelmesh {

std::string file_extension(const std::string& filename) {
  const std::size_t slash = filename.find_last_of('/');
  const std::size_t name_start = slash == std::string::npos ? 0 : slash + 1;
  const std::size_t dot = filename.find_last_of('.');
  if (dot == std::string::npos || dot < name_start)
    return "";
  std::string extension = filename.substr(dot);
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension;
}

bool is_supported_mesh_extension(const std::string& filename_or_extension) {
  const std::string extension = file_extension(filename_or_extension);
  return extension == ".vtu" || extension == ".msh" || extension == ".mesh" || extension == ".inp";
}

namespace {

template <typename Mesh>
void write_any_mesh(const Mesh& mesh, const std::string& filename) {
  const std::string extension = file_extension(filename);
  if (extension == ".vtu")
    write_vtu(mesh, filename);
  else if (extension == ".msh")
    write_msh(mesh, filename);
  else if (extension == ".mesh")
    write_medit(mesh, filename);
  else if (extension == ".inp")
    write_abaqus(mesh, filename);
  else
    throw Error("unknown output format '" + extension + "' (use .vtu, .msh, .mesh or .inp)");
}

} // namespace

template <int dim>
void write_mesh(const SimplexMesh<dim>& mesh, const std::string& filename) {
  write_any_mesh(mesh, filename);
}

template <int dim>
void write_mesh(const CubeMesh<dim>& mesh, const std::string& filename) {
  write_any_mesh(mesh, filename);
}

template void write_mesh<2>(const CubeMesh<2>&, const std::string&);
template void write_mesh<3>(const CubeMesh<3>&, const std::string&);
template void write_mesh<2>(const SimplexMesh<2>&, const std::string&);
template void write_mesh<3>(const SimplexMesh<3>&, const std::string&);

} // namespace labelmesh
