// labelmesh: the command-line tool. `labelmesh mesh IMAGE -o MESH` reads a label map (or a soft
// segmentation), meshes all its materials at once and writes the mesh, a report and, on request,
// the interface surfaces. Every option is an entry of one parameter table (run_options.h): a
// .prm file in deal.II's syntax (--parameters) and the flags set the same entries, flags last.
#include "mesher/cli/check_command.h"
#include "mesher/cli/info_command.h"
#include "mesher/cli/mesh_command.h"
#include "mesher/cli/run_options.h"
#include "mesher/core/types.h"

#include <algorithm>
#include <iostream>
#include <new>
#include <string>

namespace labelmesh {
namespace {

const char* usage = R"(usage: labelmesh mesh IMAGE -o MESH [options]
       labelmesh mesh --fractions F1,F2,... --fraction-labels L1,L2,... -o MESH [options]
       labelmesh info IMAGE [--json]     geometry, labels, voxel counts, pieces of an image
       labelmesh check MESH [--json]     validity, conformity, quality of a mesh (exit 1 if bad)
       labelmesh --print-parameters      the full .prm file of every option, at its default
       labelmesh --help | --version

Meshes every material of a segmented image at once (octree dual contouring for multiple
materials) into one conforming mesh whose cell material ids are the image's label values.

  --parameters F.prm          read options from a .prm file (deal.II's syntax; flags override it)

Every option below is an entry of the parameter file (its name in brackets). Boolean options
stand alone (true) or take true / false; --no-OPTION sets one false (e.g. --no-improve).
)";

// Runs a command; anything the user can fix is one line on stderr and exit status 1.
template <class Command>
int guarded(Command command) {
  try {
    return command();
  } catch (const Error& e) {
    std::cerr << "labelmesh: error: " << e.what() << "\n";
  } catch (const std::bad_alloc&) {
    std::cerr << "labelmesh: error: out of memory (try a larger --size)\n";
  } catch (const std::exception& e) {
    std::string what = e.what();
    std::replace(what.begin(), what.end(), '\n', ' ');
    std::cerr << "labelmesh: error: " << what << "\n";
  }
  return 1;
}

} // namespace
} // namespace labelmesh

int main(int argc, char** argv) {
  using namespace labelmesh;
  const std::string command = argc > 1 ? argv[1] : "";
  if (command == "--help" || command == "-h" || command == "help")
    return guarded([] {
      std::cout << usage << option_help();
      return 0;
    });
  if (command == "--version") {
    std::cout << "labelmesh 0.1.0\n";
    return 0;
  }
  if (command == "--print-parameters")
    return guarded([] {
      print_default_parameters(std::cout);
      return 0;
    });
  if (command == "mesh")
    return guarded([&] { return run_mesh_command(argc, argv); });
  if (command == "info")
    return guarded([&] { return run_info_command(argc, argv); });
  if (command == "check")
    return guarded([&] { return run_check_command(argc, argv); });
  std::cerr << "labelmesh: error: "
            << (command.empty() ? "no command given" : "unknown command '" + command + "'")
            << " (usage: labelmesh mesh IMAGE -o MESH [options]; see labelmesh --help)\n";
  return 2;
}
