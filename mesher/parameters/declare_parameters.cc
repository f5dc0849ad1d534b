#include "mesher/parameters/declare_parameters.h"

#include "mesher/core/text_lists.h"
#include "mesher/input/read_vtu_field.h"
#include "mesher/parameters/size_function.h"

#include <cmath>
#include <limits>
#include <sstream>
#include <thread>

namespace labelmesh {

namespace {

// A check for ParameterTable::add: the value must be positive.
template <class T>
std::function<std::string(const T&)> positive() {
  return [](const T& x) { return x > 0 ? "" : "must be positive"; };
}

const ParameterPattern counts = ParameterPattern::integer(0, 1000);
const ParameterPattern non_negative = ParameterPattern::real(0);
const ParameterPattern at_least_one = ParameterPattern::real(1);
const ParameterPattern quarter = ParameterPattern::real(0, 0.25);
const ParameterPattern half = ParameterPattern::real(0, 0.5);
const ParameterPattern smoothing_passes = ParameterPattern::integer(0, 4);
const ParameterPattern fraction = ParameterPattern::real(0, 1);
const ParameterPattern degrees = ParameterPattern::real(0, 90);
const ParameterPattern grading_reach = ParameterPattern::integer(1, 8);
const ParameterPattern non_negative_count = ParameterPattern::integer(0);

// A positive world size; setting one makes the mesh adaptive.
std::function<std::string(const double&)> adaptive_size(MeshingParameters& p) {
  return [&p](const double& x) -> std::string {
    if (x < 0)
      return "must not be negative";
    if (x > 0)
      p.adaptivity.enabled = true;
    return "";
  };
}

// "number" as a positive double, or what is wrong with it.
std::string parse_size(const std::string& text, double& size) {
  std::size_t used = 0;
  try {
    size = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !std::isfinite(size) || !(size > 0))
    return "'" + text + "' is not a positive size";
  return "";
}

// The adaptive octree's entries (mesher/octree/build_octree.h).
void declare_adaptivity(ParameterTable& table, MeshingParameters& p) {
  AdaptivityParameters& a = p.adaptivity;
  table.add("Adaptive", a.enabled,
            "Adaptive octree: fine leaves at interfaces and where the sizes below ask, coarse "
            "ones inside (any of them implies it)",
            "adaptive");
  table.add("Min size", a.min_size,
            "Adaptive: finest leaves in world units (0: the voxel size; smaller: below a voxel)",
            "min-size", &non_negative, adaptive_size(p));
  table.add("Max size", a.max_size,
            "Adaptive: coarsest leaves in world units (0: 16 voxels, capped by the image)",
            "max-size", &non_negative, adaptive_size(p));
  table.add("Interface size", a.interface_size,
            "Adaptive: leaves holding two labels are at most this wide (0: the finest)",
            "interface-size", &non_negative, adaptive_size(p));
  table.add("Interface flatness", a.interface_flatness,
            "Adaptive: leaves holding two labels whose interface lies within this many voxels of "
            "a plane, crossing every line of voxels once, may be coarser than the interface size "
            "(0: never; not on anisotropic voxels)",
            "interface-flatness", &non_negative);
  table.add("Match volumes", a.match_volumes,
            "Adaptive: move interfaces by less than a quarter of an element, more where elements "
            "are coarse, until every material's volume is its voxel volume",
            "match-volumes");
  table.add_parsed("Size per label", "",
                   "Adaptive: label:size pairs, e.g. 17:1,18:4; leaves holding the label are at "
                   "most that wide",
                   "size-per-label", [&p](const std::string& text) {
                     std::map<Label, double> sizes;
                     for (const auto& pair : split_list(text)) {
                       const auto parts = split_list(pair, ':');
                       if (parts.size() != 2)
                         return "'" + pair + "' is not label:size";
                       Label l = 0;
                       double h = 0;
                       if (std::string problem = parse_label(parts[0], l); !problem.empty())
                         return problem;
                       if (std::string problem = parse_size(parts[1], h); !problem.empty())
                         return problem;
                       sizes[l] = h;
                     }
                     p.adaptivity.size_per_label = sizes;
                     if (!sizes.empty())
                       p.adaptivity.enabled = true;
                     return std::string();
                   });
  table.add_parsed(
      "Size boxes", "",
      "Adaptive: boxes x0,y0,z0,x1,y1,z1:size (world coordinates; x0,y0,x1,y1:size in 2D), "
      "separated by ';'; leaves meeting a box are at most that wide",
      "size-box", [&p](const std::string& text) {
        std::vector<SizeBox> boxes;
        for (const auto& item : split_list(text, ';')) {
          const auto parts = split_list(item, ':');
          SizeBox box;
          std::vector<double> corners;
          if (parts.size() == 2)
            for (const auto& c : split_list(parts[0])) {
              std::size_t used = 0;
              double x = 0;
              try {
                x = std::stod(c, &used);
              } catch (const std::exception&) {
                used = 0;
              }
              if (used != c.size() || !std::isfinite(x))
                return "'" + item + "': '" + c + "' is not a coordinate";
              corners.push_back(x);
            }
          if (parts.size() != 2 || (corners.size() != 4 && corners.size() != 6))
            return "'" + item + "' is not x0,y0,z0,x1,y1,z1:size";
          if (std::string problem = parse_size(parts[1], box.size); !problem.empty())
            return problem;
          const std::size_t n = corners.size() / 2;
          for (std::size_t d = 0; d < n; ++d) {
            box.lower[d] = std::min(corners[d], corners[n + d]);
            box.upper[d] = std::max(corners[d], corners[n + d]);
          }
          if (n == 2) {
            box.lower[2] = -std::numeric_limits<double>::infinity();
            box.upper[2] = std::numeric_limits<double>::infinity();
          }
          boxes.push_back(box);
        }
        p.adaptivity.boxes = boxes;
        if (!boxes.empty())
          p.adaptivity.enabled = true;
        return std::string();
      });
  table.add_parsed(
      "Size function", "",
      "Adaptive: a size h(x,y,z) in world units, e.g. 1 + 0.05*abs(x) (deal.II FunctionParser "
      "syntax, with pi); leaves are at most h at their corners and centre",
      "size-function", [&p](const std::string& text) -> std::string {
        if (text.empty()) {
          p.adaptivity.size_function = nullptr;
          return "";
        }
        try {
          p.adaptivity.size_function = parse_size_function(text);
        } catch (const Error& e) {
          return e.what();
        }
        p.adaptivity.enabled = true;
        return "";
      });
  table.add_parsed(
      "Size field", "",
      "Adaptive: FILE:NAME, a target size (world units) per cell of an earlier run's .vtu or "
      ".pvtu, its cell (or point) data NAME; leaves meeting a cell are at most that wide",
      "size-field", [&p](const std::string& text) -> std::string {
        AdaptivityParameters& a = p.adaptivity;
        a.size_field.clear();
        a.size_field_file.clear();
        if (text.empty())
          return "";
        const auto colon = text.rfind(':');
        if (colon == std::string::npos || colon == 0 || colon + 1 == text.size())
          return "'" + text + "' is not FILE:NAME";
        const std::string file = text.substr(0, colon), name = text.substr(colon + 1);
        VtuCellField field;
        try {
          field = read_vtu_cell_field(file, name);
        } catch (const Error& e) {
          return e.what();
        }
        for (std::size_t c = 0; c < field.values.size(); ++c) {
          if (!(field.values[c] > 0)) {
            std::ostringstream problem;
            problem << file << ": " << name << " is " << field.values[c] << " at cell " << c + 1
                    << ", not a positive size";
            return problem.str();
          }
          a.size_field.push_back({field.lower[c], field.upper[c], field.values[c]});
        }
        a.size_field_file = file;
        a.enabled = true;
        return "";
      });
  table.add("Min component voxels", a.min_component_voxels,
            "Adaptive: every face-connected piece of a label with at least this many voxels keeps "
            "elements with its label, the octree refined around it down to the min size (0: no "
            "such refinement)",
            "min-component-voxels", &non_negative_count);
  table.add("Grading", a.grading,
            "Adaptive: a leaf within this many of its widths of a finer one is at most one level "
            "coarser (1: 2:1 balance only)",
            "grading", &grading_reach,
            [](const unsigned int& g) { return g >= 1 ? "" : "must be at least 1"; });
}

} // namespace

std::string parse_label_list(const std::string& text, std::vector<Label>& labels) {
  labels.clear();
  for (const auto& part : split_list(text)) {
    Label l = 0;
    if (const std::string problem = parse_label(part, l); !problem.empty())
      return problem;
    labels.push_back(l);
  }
  return "";
}

void declare_parameters(ParameterTable& table, ReadOptions& options) {
  table.add_parsed(
      "Spacing", "",
      "Override of the voxel size, SX,SY[,SZ] (TIFF stacks often carry a wrong one); empty: the "
      "file's",
      "spacing", [&options](const std::string& text) -> std::string {
        if (text.empty()) {
          options.spacing.reset();
          return "";
        }
        std::vector<double> spacing;
        for (const auto& s : split_list(text)) {
          std::size_t used = 0;
          double x = 0;
          try {
            x = std::stod(s, &used);
          } catch (const std::exception&) {
            used = 0;
          }
          if (used != s.size() || !std::isfinite(x) || !(x > 0))
            return "spacing values must be positive numbers, got '" + s + "'";
          spacing.push_back(x);
        }
        if (spacing.empty())
          return "expects SX,SY[,SZ]";
        options.spacing = spacing;
        return "";
      });
  table.add_parsed("Merge", "", "Relabelling before meshing, A:B,C:D (A becomes B)", "merge",
                   [&options](const std::string& text) -> std::string {
                     std::map<Label, Label> merge;
                     for (const auto& pair : split_list(text)) {
                       const auto ab = split_list(pair, ':');
                       if (ab.size() != 2)
                         return "expects A:B pairs, got '" + pair + "'";
                       Label a = 0, b = 0;
                       for (const auto& [t, l] : {std::pair{ab[0], &a}, std::pair{ab[1], &b}})
                         if (const std::string problem = parse_label(t, *l); !problem.empty())
                           return problem;
                       merge[a] = b;
                     }
                     options.merge = merge;
                     return "";
                   });
  table.add("Fraction sum tolerance", options.fraction_sum_tolerance,
            "Soft segmentations: fractions must lie in [0, 1] and sum to 1 within this at every "
            "voxel",
            "fraction-tolerance", &fraction);
}

void declare_parameters(ParameterTable& table, MeshingParameters& p) {
  table.add("Size", p.size,
            "Target edge length in world units, rounded to a power of two of voxels (0: the voxel "
            "size)",
            "size", &non_negative);
  declare_adaptivity(table, p);
  table.add_parsed("Labels", "",
                   "Labels to mesh, e.g. 1,2,5 (empty: every label in the image but the "
                   "background); the others still bound the mesh",
                   "labels", [&p](const std::string& text) {
                     std::vector<Label> labels;
                     const std::string problem = parse_label_list(text, labels);
                     if (problem.empty())
                       p.meshed_labels = {labels.begin(), labels.end()};
                     return problem;
                   });
  table.add("Mesh background", p.mesh_background, "Also mesh the background label",
            "mesh-background");
  table.add("Background label", p.background_label, "The background label", "background");
  table.add("Indicator smoothing passes", p.indicator_smoothing_passes,
            "Binomial smoothing passes of the material indicators for the Hermite normals (label "
            "maps; soft segmentations use 0 unless this is set)",
            "smoothing", &smoothing_passes);
  table.add("Smoothed interface positions", p.smoothed_interface_positions,
            "Label maps: interface points at the smoothed indicators' crossing instead of edge "
            "midpoints (smoother, but thin regions shrink)",
            "smoothed-positions");
  table.add("QEF truncation", p.qef_truncation,
            "Singular values of the QEF below this fraction of the largest are truncated", "",
            &fraction, [](const double& x) { return x > 0 && x < 1 ? "" : "must lie in (0, 1)"; });
  table.add("Cell margin", p.cell_margin,
            "Minimizers stay this fraction of a cell width away from the cell faces", "", &quarter,
            [](const double& x) { return x < 0.25 ? "" : "must lie in [0, 0.25)"; });
  table.add("Minimum relative volume", p.min_relative_volume,
            "Smallest element volume, relative to its volume with all minimizers at cell centres",
            "min-relative-volume", &half, positive<double>());
  table.add("One piece blocks", p.one_piece_blocks,
            "Hexahedra: relabel grid points so that each material is one piece at junctions of "
            "three labels (false keeps a material touching itself there)",
            "hex-one-piece-blocks");
  table.add_parsed(
      "Threads", "0", "Worker threads (0: all cores); the mesh does not depend on it", "threads",
      [&p](const std::string& text) -> std::string {
        const unsigned int n = unsigned(std::stoul(text));
        p.threads = n == 0 ? std::max(1u, std::thread::hardware_concurrency()) : n;
        return "";
      },
      ParameterPattern::integer(0, 1024));
}

void declare_parameters(ParameterTable& table, TetImprovementParameters& p) {
  table.add("Edge contraction", p.edge_contraction,
            "Contract the shortest edge of the elements with the worst edge ratio");
  table.add("Edge ratio threshold", p.edge_ratio_threshold,
            "Contract until no element's edge ratio exceeds this", "edge-ratio", &at_least_one,

            [](const double& x) { return x > 1 ? "" : "must be larger than 1"; });
  table.add("Max contraction rounds", p.max_contraction_rounds, "Edge contraction rounds at most",
            "", &counts);
  table.add("Geometric flow", p.geometric_flow,
            "Surface diffusion on interfaces and boundaries, volume-weighted averaging inside");
  table.add("Flow steps", p.flow_steps, "Geometric flow steps per round", "", &counts);
  table.add("Flow step length", p.flow_step_length,
            "Normal bi-Laplacian step, dimensionless (umbrella weights)", "", &fraction);
  table.add("Tangential weight", p.tangential_weight,
            "Fraction of the flow step towards the neighbours' centroid in the tangent plane", "",
            &fraction);
  table.add("Interior smoothing", p.interior_smoothing,
            "Volume-weighted averaging of interior vertices");
  table.add("Smoothing quality threshold", p.smoothing_quality_threshold,
            "Smoothing may not bring a vertex's worst tet below min(before, this) Liu-Joe ratio",
            "", &fraction);
  table.add("Smoothing dihedral threshold", p.smoothing_dihedral_threshold,
            "... nor below min(before, this) smallest dihedral angle (degrees)", "", &degrees);
  table.add("Sliver optimization", p.sliver_optimization,
            "Local optimization of vertex positions around slivers");
  table.add("Flips", p.flips, "2-3 face flips and edge removal inside one material");
  table.add("Sliver quality threshold", p.sliver_quality_threshold,
            "Tets below this Liu-Joe ratio are worked on", "", &fraction);
  table.add("Sliver dihedral threshold", p.sliver_dihedral_threshold,
            "... and tets with a smaller dihedral angle (degrees)", "", &degrees);
  table.add("Optimization sweeps", p.optimization_sweeps, "Vertex optimization sweeps per round",
            "", &counts);
  table.add("Max flip rounds", p.max_flip_rounds, "Flip rounds at most", "", &counts);
  table.add("Max feature displacement", p.max_feature_displacement,
            "How far interface, boundary and curve vertices may move from their input position, "
            "in leaf widths",
            "", &fraction);
  table.add("Corner displacement", p.corner_displacement,
            "How far corners (where four or more materials meet) of elements still below the "
            "target floors may move, in leaf widths (0: corners stay)",
            "", &fraction);
  table.add("Length scale", p.length_scale,
            "Leaf width (world units) for the displacement bound (0: the mesh's leaf size)", "",
            &non_negative);
  table.add("Rounds", p.max_rounds, "Rounds of the three steps at most", "improvement-rounds",
            &counts);
  table.add("Target min dihedral", p.target_min_dihedral,
            "Stop when the smallest dihedral angle (degrees) is at least this, ...", "", &degrees);
  table.add("Target p01 dihedral", p.target_p01_dihedral,
            "... its 1st percentile at least this, ...", "", &degrees);
  table.add("Target min Liu-Joe", p.target_min_liu_joe,
            "... and the smallest Liu-Joe ratio at least this", "", &fraction);
  table.add("Slabs", p.slabs,
            "Improve in this many slabs of the image, each on its own, then the bands around the "
            "cuts: the mesh depends on them, and meshing per MPI rank with as many gives the same "
            "cells on any number of ranks up to them (0: the whole mesh at once; per rank, one "
            "slab per rank)",
            "slabs", &counts);
}

void declare_parameters(ParameterTable& table, HexImprovementParameters& p) {
  table.add("Pillowing", p.pillowing,
            "Pillow material regions with a cell on two boundary faces or a doublet");
  table.add("Pillow offset", p.pillow_offset,
            "New sheet vertices start this fraction of the way inward", "", &fraction,
            positive<double>());
  table.add("Pillow adjustments", p.pillow_adjustments,
            "Times a region leaves cells at saddle vertices out of its shrink set (0: skipped)", "",
            &counts);
  table.add("Flow iterations", p.flow_iterations, "Geometric flow iterations (0: no flow)", "",
            &counts);
  table.add("Flow normal step", p.flow_normal_step,
            "Fraction of the surface diffusion velocity per iteration", "", &fraction);
  table.add("Flow tangential step", p.flow_tangential_step,
            "Fraction of the way to the surface neighbours' centroid", "", &fraction);
  table.add("Flow interior step", p.flow_interior_step,
            "Fraction of the way to the volume-weighted average (interior vertices)", "",
            &fraction);
  table.add("Flow quality floor", p.flow_quality_floor,
            "A flow move may not take a scaled Jacobian below min(before, this)", "", &fraction,
            positive<double>());
  table.add("Optimization", p.optimization, "Jacobian optimization with Ceres");
  table.add("Target scaled Jacobian", p.target_scaled_jacobian,
            "Cells below this free their vertices", "", &fraction, positive<double>());
  table.add("Target step", p.target_step,
            "Each round aims this far above the current worst cell (at most at the target)", "",
            &fraction);
  table.add("Optimization rounds", p.optimization_rounds, "Global rounds per cycle at most", "",
            &counts);
  table.add("Solver iterations", p.max_solver_iterations, "Ceres iterations per round", "",
            &counts);
  table.add("Condition weight", p.condition_weight,
            "Weight of the condition number term of the cost", "", &non_negative);
  table.add("Oddy weight", p.oddy_weight, "Weight of the Oddy metric term of the cost", "",
            &non_negative);
  table.add("Displacement weight", p.displacement_weight,
            "Pull to the start position, per leaf width of displacement", "", &non_negative);
  table.add("Local sweeps", p.local_sweeps,
            "Passes optimizing single vertices of bad cells after the rounds (0: none)", "",
            &counts);
  table.add("Optimization cycles", p.optimization_cycles,
            "Cycles of global rounds and local passes", "", &counts);
  table.add("Local threshold", p.local_threshold,
            "Cell corners below this scaled Jacobian get local passes", "", &fraction,
            positive<double>());
  table.add("Shortfall moves", p.shortfall_moves,
            "Where a vertex cannot raise its star's worst cell, raise the others towards the "
            "target (the worst kept)");
  table.add("Max feature displacement", p.max_feature_displacement,
            "How far curve and corner vertices may leave their curve in the local passes, in mean "
            "edge lengths (0: along the curve only)",
            "", &fraction);
  table.add("Grow patches", p.grow_patches,
            "Free also the vertices of the cells around a bad cell's vertices");
}

} // namespace labelmesh
