// The table's .prm dialect against deal.II's ParameterHandler itself: the mesher's entries,
// declared in a ParameterHandler (declare_parameter_table), print the same file as the table
// does; a file of set values, continuations, comments and includes read by either gives the same
// values; what deal.II refuses the table refuses too.
#include "mesher/core/types.h"
#include "mesher/dealii/declare_parameter_table.h"
#include "mesher/parameters/declare_parameters.h"
#include "tests/temp_dir.h"

#include <deal.II/base/parameter_handler.h>

#include <gtest/gtest.h>

#include <fstream>
#include <memory>
#include <set>
#include <sstream>

namespace labelmesh {
namespace {

// Every entry of the mesher's structs, in the subsections the CLI uses, bound to its own copy.
struct Declared {
  ReadOptions read;
  MeshingParameters mesh;
  TetImprovementParameters tet;
  HexImprovementParameters hex;
  ParameterTable table;

  Declared() {
    table.enter_subsection("Input");
    declare_parameters(table, read);
    table.leave_subsection();
    table.enter_subsection("Mesh");
    declare_parameters(table, mesh);
    table.leave_subsection();
    table.enter_subsection("Improvement");
    declare_parameters(table, tet);
    table.leave_subsection();
    table.enter_subsection("Hex improvement", "hex-");
    declare_parameters(table, hex);
    table.leave_subsection();
  }
};

std::string printed(const ParameterTable& table) {
  std::ostringstream out;
  table.print_parameters(out);
  return out.str();
}

std::string printed(const dealii::ParameterHandler& prm) {
  std::ostringstream out;
  prm.print_parameters(
      out, dealii::ParameterHandler::OutputStyle(dealii::ParameterHandler::PRM |
                                                 dealii::ParameterHandler::KeepDeclarationOrder));
  return out.str();
}

TEST(ParameterTableDealII, PrintsAsParameterHandler) {
  Declared ours, theirs;
  dealii::ParameterHandler prm;
  declare_parameter_table(theirs.table, prm);
  const std::string text = printed(ours.table);
  EXPECT_GT(text.size(), 5000u);
  EXPECT_EQ(text, printed(prm));
}

TEST(ParameterTableDealII, ReadsFilesAsParameterHandler) {
  TempDir dir;
  std::ofstream(dir.file("more.prm")) << "subsection Hex improvement\n"
                                         "  set Target step = 0.125 # a comment\n"
                                         "end\n";
  std::ofstream(dir.file("run.prm")) << "# a run\n"
                                        "subsection Mesh\n"
                                        "  set Size = 3\n"
                                        "\tset Labels = 1, 2,\\\n"
                                        "               5\n"
                                        "  set Indicator smoothing passes = 2\n"
                                        "end\n"
                                        "subsection Input\n"
                                        "  set Merge = 4:5\n"
                                        "end\n"
                                        "SUBSECTION Improvement\n"
                                        "  set Edge ratio threshold = 6.5\n"
                                        "  set Flips = false\n"
                                        "END\n"
                                        "subsection Mesh\n"
                                        "  set Size boxes = 0,0,0,1,1,1:0.5\n"
                                        "end\n"
                                        "include "
                                     << dir.file("more.prm") << "\n";
  Declared ours, theirs;
  dealii::ParameterHandler prm;
  declare_parameter_table(theirs.table, prm);
  ours.table.parse_file(dir.file("run.prm"));
  prm.parse_input(dir.file("run.prm"));
  EXPECT_EQ(ours.mesh.size, 3);
  EXPECT_EQ(ours.mesh.meshed_labels, (std::set<Label>{1, 2, 5}));
  EXPECT_EQ(ours.hex.target_step, 0.125);
  EXPECT_FALSE(ours.tet.flips);
  ASSERT_EQ(ours.mesh.adaptivity.boxes.size(), 1u);
  // The same fields through deal.II's reading, and the same file printed with the values set.
  EXPECT_EQ(theirs.mesh.size, ours.mesh.size);
  EXPECT_EQ(theirs.mesh.meshed_labels, ours.mesh.meshed_labels);
  EXPECT_EQ(theirs.read.merge, ours.read.merge);
  EXPECT_EQ(theirs.tet.edge_ratio_threshold, ours.tet.edge_ratio_threshold);
  EXPECT_EQ(theirs.hex.target_step, ours.hex.target_step);
  EXPECT_EQ(theirs.mesh.indicator_smoothing_passes, ours.mesh.indicator_smoothing_passes);
  EXPECT_EQ(theirs.mesh.adaptivity.enabled, ours.mesh.adaptivity.enabled);
  EXPECT_EQ(printed(ours.table), printed(prm));
  EXPECT_TRUE(ours.table.was_set("Mesh/Labels"));
  EXPECT_FALSE(ours.table.was_set("Mesh/Cell margin"));
}

TEST(ParameterTableDealII, RefusesWhatParameterHandlerRefuses) {
  TempDir dir;
  for (const std::string text :
       {"subsection Mesh\n  set Sise = 2\nend\n", "subsection Mesh\n  set Size = -1\nend\n",
        "subsection Mesh\n  set Size = 2\n", "subsection Mesh\nend\nend\n",
        "subsection Outputs\nend\n", "subsection Mesh\n  Size = 2\nend\n",
        "subsection Improvement\n  set Flips = maybe\nend\n",
        "subsection Improvement\n  set Max flip rounds = 2.5\nend\n",
        "subsection Mesh\n  set Size = 2\nend  x\n"}) {
    std::ofstream(dir.file("bad.prm")) << text;
    Declared ours, theirs;
    dealii::ParameterHandler prm;
    declare_parameter_table(theirs.table, prm);
    bool dealii_refuses = false;
    try {
      prm.parse_input(dir.file("bad.prm"));
    } catch (const std::exception&) {
      dealii_refuses = true;
    }
    EXPECT_TRUE(dealii_refuses) << text;
    EXPECT_THROW(ours.table.parse_file(dir.file("bad.prm")), Error) << text;
  }
}

} // namespace
} // namespace labelmesh
