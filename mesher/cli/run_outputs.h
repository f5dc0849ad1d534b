// The files a run writes: each checked writable before any work, and either all of them are
// left or none (also when the run is interrupted or stopped by its time limit between two).
#pragma once

#include "mesher/elements/simplex_mesh.h"
#include "mesher/output/removal_on_signal.h"

#include <cstdio>

#include <string>
#include <vector>

namespace labelmesh {

// Fails before any work is done if a file cannot be created where the user asked for it.
void check_writable(const std::string& filename);

// Registers written files; they are removed again unless keep() is called.
class OutputFiles {
public:
  void written(const std::string& filename) {
    files_.push_back(filename);
    handles_.push_back(remove_on_signal(filename));
  }
  void keep() {
    for (const int h : handles_)
      forget_file(h);
    files_.clear();
    handles_.clear();
  }
  ~OutputFiles() {
    for (const auto& f : files_)
      std::remove(f.c_str());
    for (const int h : handles_)
      forget_file(h);
  }

private:
  std::vector<std::string> files_;
  std::vector<int> handles_;
};

// One surface per material pair: P_A_B.EXT for the pattern P.EXT (3D: triangles; 2D: polylines).
template <int dim>
void write_interfaces(const SimplexMesh<dim>& mesh, const std::string& pattern,
                      OutputFiles& outputs);

} // namespace labelmesh
