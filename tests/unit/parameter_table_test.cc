// The parameter table without deal.II: deal.II's .prm syntax read (continuations, comments,
// includes, subsections entered twice), values checked against their patterns, errors naming
// the file and line, the printed file read back to the same values, and size functions.
#include "mesher/core/types.h"
#include "mesher/parameters/declare_parameters.h"
#include "mesher/parameters/parameter_table.h"
#include "mesher/parameters/size_function.h"
#include "tests/temp_dir.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <thread>

namespace labelmesh {
namespace {

void write(const std::string& file, const std::string& text) {
  std::ofstream(file) << text;
}

// The message of the Error f throws ("" if it throws none).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

struct Fields {
  double size = 1;
  unsigned int rounds = 4;
  bool flips = true;
  std::string mode = "auto";
};

void declare(ParameterTable& table, Fields& f) {
  static const ParameterPattern positive = ParameterPattern::real(0);
  static const ParameterPattern few = ParameterPattern::integer(0, 10);
  table.enter_subsection("Mesh");
  table.add("Size", f.size, "Edge length", "", &positive);
  table.add("Mode", f.mode, "How", "", nullptr);
  table.leave_subsection();
  table.enter_subsection("Improvement");
  table.add("Rounds", f.rounds, "Rounds at most", "", &few);
  table.add("Flips", f.flips, "Flip");
  table.leave_subsection();
}

TEST(ParameterPattern, MatchesAsDealII) {
  const auto integer = ParameterPattern::integer(0, 10), real = ParameterPattern::real(0, 1);
  EXPECT_TRUE(integer.match("3"));
  EXPECT_TRUE(integer.match("10"));
  EXPECT_FALSE(integer.match("11"));
  EXPECT_FALSE(integer.match("-1"));
  EXPECT_FALSE(integer.match("3.5"));
  EXPECT_FALSE(integer.match("3x"));
  EXPECT_TRUE(real.match("0.5"));
  EXPECT_TRUE(real.match("1e-3"));
  EXPECT_FALSE(real.match("1.5"));
  EXPECT_FALSE(real.match("half"));
  EXPECT_FALSE(real.match(""));
  EXPECT_TRUE(ParameterPattern::boolean().match("false"));
  EXPECT_FALSE(ParameterPattern::boolean().match("yes"));
  EXPECT_TRUE(ParameterPattern::selection("tet|hex").match("hex"));
  EXPECT_FALSE(ParameterPattern::selection("tet|hex").match("he"));
  EXPECT_EQ(ParameterPattern::real(0).description(), "Double 0...MAX_DOUBLE (inclusive)");
  EXPECT_EQ(integer.description(), "Integer range 0...10 (inclusive)");
  // An unsigned field takes no negative value.
  EXPECT_FALSE(ParameterValue<unsigned int>::pattern().match("-1"));
}

TEST(ParameterTable, ReadsDealIISyntax) {
  TempDir dir;
  Fields f;
  ParameterTable table;
  declare(table, f);
  write(dir.file("inner.prm"), "subsection Improvement\n  set Flips = false\nend\n");
  write(dir.file("a.prm"), "# a comment\n"
                           "subsection Mesh\n"
                           "\tset Size = 2.5   # trailing comment\n"
                           "end\n"
                           "SUBSECTION Improvement\n"
                           "  set Rounds = \\\n"
                           "      7\n"
                           "END\n"
                           "subsection Mesh\n"
                           "  set Mode = hex tet\n"
                           "end\n"
                           "include " +
                               dir.file("inner.prm") + "\n");
  table.parse_file(dir.file("a.prm"));
  EXPECT_EQ(f.size, 2.5);
  EXPECT_EQ(f.rounds, 7u);
  EXPECT_FALSE(f.flips);
  EXPECT_EQ(f.mode, "hex tet");
  EXPECT_TRUE(table.was_set("Mesh/Size"));
  EXPECT_TRUE(table.was_set("Improvement/Flips"));

  Fields g;
  ParameterTable other;
  declare(other, g);
  EXPECT_FALSE(other.was_set("Mesh/Size")); // declaring is no setting
  other.set_flag("--rounds", "3");
  other.set_flag("--no-flips", "true");
  EXPECT_EQ(g.rounds, 3u);
  EXPECT_FALSE(g.flips);
  EXPECT_NE(error_of([&] { other.set_flag("--rounds", "11"); }).find("--rounds expects"),
            std::string::npos);
  EXPECT_EQ(g.rounds, 3u); // a refused value changes nothing
}

TEST(ParameterTable, RefusesWithFileAndLine) {
  TempDir dir;
  Fields f;
  ParameterTable table;
  declare(table, f);
  const auto refusal = [&](const std::string& text) {
    write(dir.file("bad.prm"), text);
    return error_of([&] { table.parse_file(dir.file("bad.prm")); });
  };
  const std::string unknown = refusal("subsection Mesh\n  set Sise = 2\nend\n");
  EXPECT_NE(unknown.find("bad.prm', line 2"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("Sise"), std::string::npos) << unknown;
  const std::string value = refusal("\nsubsection Mesh\n  set Size = -2\nend\n");
  EXPECT_NE(value.find("line 3: Mesh/Size"), std::string::npos) << value;
  EXPECT_EQ(f.size, 1); // nothing applied
  EXPECT_NE(refusal("subsection Mesh\n  set Size = 2\n").find("not closed"), std::string::npos);
  EXPECT_NE(refusal("subsection Output\nend\n").find("no subsection 'Output'"), std::string::npos);
  EXPECT_NE(refusal("end\n").find("line 1"), std::string::npos);
  EXPECT_NE(refusal("sett Size = 2\n").find("sett Size"), std::string::npos);
  EXPECT_NE(refusal("include " + dir.file("missing.prm") + "\n").find("missing.prm"),
            std::string::npos);
  EXPECT_NE(error_of([&] { table.parse_file(dir.file("none.prm")); }).find("none.prm"),
            std::string::npos);
}

// The printed table of set values, read into a fresh table, gives the same values and the same
// print; each value shows its default beside it.
TEST(ParameterTable, PrintedFileReadsBack) {
  TempDir dir;
  ReadOptions read;
  MeshingParameters mesh;
  TetImprovementParameters tet;
  HexImprovementParameters hex;
  ParameterTable table;
  const auto declare_all = [](ParameterTable& t, ReadOptions& r, MeshingParameters& m,
                              TetImprovementParameters& i, HexImprovementParameters& h) {
    t.enter_subsection("Input");
    declare_parameters(t, r);
    t.leave_subsection();
    t.enter_subsection("Mesh");
    declare_parameters(t, m);
    t.leave_subsection();
    t.enter_subsection("Improvement");
    declare_parameters(t, i);
    t.leave_subsection();
    t.enter_subsection("Hex improvement", "hex-");
    declare_parameters(t, h);
    t.leave_subsection();
  };
  declare_all(table, read, mesh, tet, hex);
  table.set_flag("--size", "3");
  table.set_flag("--merge", "4:5");
  table.set_flag("--edge-ratio", "6.5");
  table.set_flag("--hex-target-step", "0.125");
  std::ostringstream printed;
  table.print_parameters(printed);
  const std::string text = printed.str();
  const auto line_at = text.find("\n  set Size ");
  ASSERT_NE(line_at, std::string::npos);
  const std::string line = text.substr(line_at + 1, text.find('\n', line_at + 1) - line_at - 1);
  EXPECT_NE(line.find("= 3 "), std::string::npos) << line;
  EXPECT_EQ(line.substr(line.size() - 12), "# default: 0") << line;
  write(dir.file("all.prm"), printed.str());

  ReadOptions read2;
  MeshingParameters mesh2;
  TetImprovementParameters tet2;
  HexImprovementParameters hex2;
  ParameterTable again;
  declare_all(again, read2, mesh2, tet2, hex2);
  again.parse_file(dir.file("all.prm"));
  EXPECT_EQ(mesh2.size, 3);
  EXPECT_EQ(read2.merge.at(4), 5);
  EXPECT_EQ(tet2.edge_ratio_threshold, 6.5);
  EXPECT_EQ(hex2.target_step, 0.125);
  std::ostringstream reprinted;
  again.print_parameters(reprinted);
  EXPECT_EQ(printed.str(), reprinted.str());
}

TEST(SizeFunction, EvaluatesDealIIsDialectOnThreads) {
  const SizeFunction h = parse_size_function("1 + 0.05*abs(x)");
  EXPECT_DOUBLE_EQ(h({-20, 0, 0}), 2);
  EXPECT_DOUBLE_EQ(parse_size_function("if(x > 0, 1, 2) + pow (y, 2)")({1, 3, 0}), 10);
  EXPECT_DOUBLE_EQ(parse_size_function("log(z) + floor(2.5) + int(1.5)")({0, 0, M_E}), 5);
  EXPECT_NEAR(parse_size_function("sin(pi/2)")({0, 0, 0}), 1, 1e-15);
  const std::string problem = error_of([] { parse_size_function("1 + ("); });
  EXPECT_NE(problem.find("cannot parse '1 + ('"), std::string::npos) << problem;
  EXPECT_NE(error_of([] { parse_size_function("1 + w"); }), "");

  // Two threads evaluating one function at once see their own points.
  const SizeFunction g = parse_size_function("x + 2*y + 3*z");
  std::vector<double> a(20000), b(20000);
  std::thread other([&] {
    for (std::size_t i = 0; i < b.size(); ++i)
      b[i] = g({double(i), 1, 0});
  });
  for (std::size_t i = 0; i < a.size(); ++i)
    a[i] = g({0, double(i), 1});
  other.join();
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i], 2.0 * double(i) + 3) << i;
    ASSERT_EQ(b[i], double(i) + 2) << i;
  }
}

} // namespace
} // namespace labelmesh
