// The tet improvement as the CLI runs it, and the quality floors its meshes must meet (min
// dihedral >= 10 deg, 1st percentile >= 25 deg, min Liu-Joe >= 0.1, none inverted, conforming):
// shared by the tests of uniform, adaptive and real-map meshes.
#pragma once

#include "mesher/elements/conformity.h"
#include "mesher/elements/simplex_builder.h"
#include "mesher/improvement/tet/improve_tet_mesh.h"
#include "mesher/quality/quality_summary.h"

#include <gtest/gtest.h>

namespace labelmesh {

// The CLI's improvement defaults, on 2 threads, with the displacement bound of the leaf size
// (of each vertex's own elements on adaptive meshes).
inline void improve_as_the_cli_does(TetMesh& mesh, const SimplexBuildStatistics& build) {
  TetImprovementParameters improvement;
  improvement.threads = 2;
  improvement.length_scale = build.leaf_size;
  improvement.local_feature_scale = !build.leaves_per_level.empty(); // adaptive
  improve_tet_mesh(mesh, improvement);
}

inline void expect_quality_floors(const TetMesh& mesh) {
  const auto conformity = check_conformity(mesh);
  EXPECT_TRUE(conformity.ok()) << conformity.summary();
  const QualitySummary quality = summarize_quality(mesh);
  EXPECT_EQ(quality.n_inverted, 0u);
  EXPECT_GE(quality.figure("min_dihedral").min, 10.0);
  EXPECT_GE(quality.figure("min_dihedral").p01, 25.0);
  EXPECT_GE(quality.figure("liu_joe").min, 0.1);
}

} // namespace labelmesh
