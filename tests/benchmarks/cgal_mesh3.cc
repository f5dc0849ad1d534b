// Reference mesher for the side-by-side benchmark: CGAL Mesh_3 on a label map, as CGAL's own
// image examples do it (Labeled_mesh_domain_3 from the image, Mesh_criteria_3, refinement, then
// sliver perturbation and exudation), with the same figures the labelmesh report gives.
//
//   cgal_mesh3 IMAGE SIZE [--distance D] [--no-optimise]
//
// Prints one line of JSON on stdout: counts, phase times, peak RSS, quality figures (minimum and
// 1st percentile of the per-tet minimum dihedral angle and of the Liu-Joe mean ratio, largest edge
// ratio) and each material's volume against its voxel volume.
//
// Criteria at target size S: facet_angle 30, facet_size S, facet_distance D (default S/4),
// cell_radius_edge_ratio 3, cell_size S (or --cell-size C). Note that facet_size and cell_size
// bound circumradii (of surface Delaunay balls and of tets), not edge lengths: a regular tet of
// circumradius S has edges of 1.63 S, so CGAL's edges come out longer than labelmesh's at the same
// S.
//
// make_mesh_3 with its defaults runs refinement, then perturb_mesh_3 and exude_mesh_3, each
// with a time limit equal to the refinement time. This program does the same in three calls so
// that each phase can be timed.
//
// Not part of the labelmesh build or test run; see CMakeLists.txt beside it.

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/ImageIO.h>
#include <CGAL/Image_3.h>
#include <CGAL/Labeled_mesh_domain_3.h>
#include <CGAL/Mesh_complex_3_in_triangulation_3.h>
#include <CGAL/Mesh_criteria_3.h>
#include <CGAL/Mesh_triangulation_3.h>
#include <CGAL/exude_mesh_3.h>
#include <CGAL/make_mesh_3.h>
#include <CGAL/perturb_mesh_3.h>
#include <CGAL/version.h>

#include <itkImage.h>
#include <itkImageFileReader.h>

#include <sys/resource.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <unordered_set>
#include <vector>

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Mesh_domain = CGAL::Labeled_mesh_domain_3<K>;
using Tr = CGAL::Mesh_triangulation_3<Mesh_domain, CGAL::Default, CGAL::Sequential_tag>::type;
using C3t3 = CGAL::Mesh_complex_3_in_triangulation_3<Tr>;
using Mesh_criteria = CGAL::Mesh_criteria_3<Tr>;
using Point = K::Point_3;
using Vector = K::Vector_3;

#define LABELMESH_BENCH_STR2(x) #x
#define LABELMESH_BENCH_STR(x) LABELMESH_BENCH_STR2(x)

constexpr double degrees_per_radian = 57.295779513082320876798154814105;

double peak_rss_mib() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.; // ru_maxrss is in KiB on Linux
}

double cpu_seconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return double(usage.ru_utime.tv_sec) + double(usage.ru_stime.tv_sec) +
         1e-6 * (double(usage.ru_utime.tv_usec) + double(usage.ru_stime.tv_usec));
}

class Clock {
public:
  double lap() {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - last_).count();
    last_ = now;
    return s;
  }
  double since_start() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point last_ = start_;
};

struct Quality {
  double volume;       // signed
  double liu_joe;      // 12 (3|V|)^(2/3) / sum l^2, sign of V; 1 for a regular tet
  double edge_ratio;   // longest / shortest edge
  double min_dihedral; // degrees
};

// The same definitions as labelmesh's mesher/quality/tet_quality.cc.
Quality tet_quality(const Point& a, const Point& b, const Point& c, const Point& d) {
  const Vector ab = b - a, ac = c - a, ad = d - a, bc = c - b, bd = d - b, cd = d - c;
  const double det = ab * CGAL::cross_product(ac, ad);
  Quality q;
  q.volume = det / 6.;
  const std::array<double, 6> l2 = {ab.squared_length(), ac.squared_length(), ad.squared_length(),
                                    bc.squared_length(), bd.squared_length(), cd.squared_length()};
  double sum_l2 = 0.;
  for (const double x : l2)
    sum_l2 += x;
  const auto [min_l2, max_l2] = std::minmax_element(l2.begin(), l2.end());
  q.liu_joe = sum_l2 > 0.
                  ? std::copysign(12. * std::cbrt(9. * q.volume * q.volume) / sum_l2, q.volume)
                  : 0.;
  q.edge_ratio =
      *min_l2 > 0. ? std::sqrt(*max_l2 / *min_l2) : std::numeric_limits<double>::infinity();

  // Face normals opposite a, b, c, d; the interior dihedral angle at the edge shared by faces i
  // and j is pi minus the angle between their normals.
  std::array<Vector, 4> n;
  n[1] = CGAL::cross_product(ac, ad);
  n[2] = CGAL::cross_product(ad, ab);
  n[3] = CGAL::cross_product(ab, ac);
  n[0] = -(n[1] + n[2] + n[3]);
  constexpr int pairs[6][2] = {{2, 3}, {1, 3}, {1, 2}, {0, 3}, {0, 2}, {0, 1}};
  q.min_dihedral = 180.;
  for (const auto& p : pairs) {
    const Vector& m = n[p[0]];
    const Vector& k = n[p[1]];
    const double angle =
        std::atan2(std::sqrt(CGAL::cross_product(m, k).squared_length()), -(m * k)) *
        degrees_per_radian;
    q.min_dihedral = std::min(q.min_dihedral, angle);
  }
  return q;
}

double percentile(std::vector<double> values, double fraction) {
  if (values.empty())
    return std::nan("");
  const std::size_t k =
      std::min(values.size() - 1, static_cast<std::size_t>(fraction * double(values.size())));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

std::string number(double x) {
  if (!std::isfinite(x))
    return "null";
  std::ostringstream s;
  s.precision(10);
  s << x;
  return s.str();
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\')
      out += '\\';
    out += c;
  }
  return out + "\"";
}

[[noreturn]] void usage(const char* message = nullptr) {
  if (message)
    std::cerr << "cgal_mesh3: " << message << "\n";
  std::cerr << "usage: cgal_mesh3 IMAGE SIZE [--distance D] [--cell-size C] [--no-optimise]\n"
               "  meshes every nonzero label of IMAGE with CGAL Mesh_3 at target size SIZE\n"
               "  (facet_size = SIZE, cell_size = C, default SIZE: CGAL's own sizing with\n"
               "  C > SIZE; facet_distance = D, default SIZE/4) and prints one line of JSON\n";
  std::exit(2);
}

} // namespace

int main(int argc, char* argv[]) {
  std::string input;
  double size = 0., distance = 0., cell_size = 0.;
  bool optimise = true;
  std::vector<std::string> positional;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h")
      usage();
    else if (arg == "--distance" && i + 1 < argc)
      distance = std::atof(argv[++i]);
    else if (arg == "--cell-size" && i + 1 < argc)
      cell_size = std::atof(argv[++i]);
    else if (arg == "--no-optimise")
      optimise = false;
    else if (!arg.empty() && arg[0] == '-' && arg.size() > 1 && !std::isdigit(arg[1]))
      usage(("unknown option " + arg).c_str());
    else
      positional.push_back(arg);
  }
  if (positional.size() != 2)
    usage();
  input = positional[0];
  size = std::atof(positional[1].c_str());
  if (!(size > 0.))
    usage("SIZE must be positive");
  if (distance <= 0.)
    distance = size / 4.;
  if (cell_size <= 0.)
    cell_size = size;

  Clock clock;
  std::vector<std::pair<std::string, double>> seconds;
  std::vector<std::pair<std::string, double>> peaks;
  std::vector<double> cpu;
  double cpu_last = cpu_seconds();
  const auto phase = [&](const char* name) {
    seconds.emplace_back(name, clock.lap());
    peaks.emplace_back(name, peak_rss_mib());
    const double now = cpu_seconds();
    cpu.push_back(now - cpu_last);
    cpu_last = now;
    std::cerr << "cgal_mesh3: " << name << " done in " << seconds.back().second << " s (peak "
              << peaks.back().second << " MiB)\n";
  };

  // Read with ITK and copy the voxels into a CGAL image (both store x fastest).
  using ItkImage = itk::Image<int, 3>;
  ItkImage::Pointer itk_image;
  try {
    auto reader = itk::ImageFileReader<ItkImage>::New();
    reader->SetFileName(input);
    reader->Update();
    itk_image = reader->GetOutput();
  } catch (const std::exception& e) {
    std::cerr << "cgal_mesh3: cannot read " << input << ": " << e.what() << "\n";
    return 1;
  }
  const auto region = itk_image->GetLargestPossibleRegion();
  const auto dims = region.GetSize();
  const auto spacing = itk_image->GetSpacing();
  const auto origin = itk_image->GetOrigin();
  const std::size_t n_voxels = std::size_t(dims[0]) * dims[1] * dims[2];

  _image* raw = _createImage(dims[0], dims[1], dims[2], 1, spacing[0], spacing[1], spacing[2],
                             sizeof(int), WK_FIXED, SGN_SIGNED);
  if (!raw || !raw->data) {
    std::cerr << "cgal_mesh3: cannot allocate the CGAL image\n";
    return 1;
  }
  std::memcpy(raw->data, itk_image->GetBufferPointer(), n_voxels * sizeof(int));
  raw->tx = static_cast<float>(origin[0]);
  raw->ty = static_cast<float>(origin[1]);
  raw->tz = static_cast<float>(origin[2]);
  std::map<int, std::size_t> voxels;
  {
    const int* v = static_cast<const int*>(raw->data);
    for (std::size_t i = 0; i < n_voxels; ++i)
      ++voxels[v[i]];
  }
  itk_image = nullptr;
  CGAL::Image_3 image(raw);
  phase("read");

  Mesh_domain domain = Mesh_domain::create_labeled_image_mesh_domain(image);
  namespace params = CGAL::parameters;
  Mesh_criteria criteria(params::facet_angle = 30, params::facet_size = size,
                         params::facet_distance = distance, params::cell_radius_edge_ratio = 3,
                         params::cell_size = cell_size);
  phase("domain");

  C3t3 c3t3 = CGAL::make_mesh_3<C3t3>(domain, criteria, params::no_perturb(), params::no_exude());
  phase("refine");
  const double refine_seconds = seconds.back().second;
  if (optimise) {
    // What make_mesh_3's defaults do: both with the refinement time as their time limit.
    CGAL::perturb_mesh_3(c3t3, domain, params::time_limit = refine_seconds);
    phase("perturb");
    CGAL::exude_mesh_3(c3t3, params::time_limit = refine_seconds);
    phase("exude");
  }

  // Figures over the cells of the complex.
  std::vector<double> min_dihedral, liu_joe;
  min_dihedral.reserve(c3t3.number_of_cells_in_complex());
  liu_joe.reserve(c3t3.number_of_cells_in_complex());
  double max_edge_ratio = 0., total_volume = 0.;
  std::size_t n_inverted = 0;
  std::map<int, std::pair<std::size_t, double>> material; // subdomain -> (cells, volume)
  std::unordered_set<const void*> used;
  for (auto c = c3t3.cells_in_complex_begin(); c != c3t3.cells_in_complex_end(); ++c) {
    std::array<Point, 4> p;
    for (int i = 0; i < 4; ++i) {
      p[i] = c3t3.triangulation().point(c, i).point();
      used.insert(&*c->vertex(i));
    }
    const Quality q = tet_quality(p[0], p[1], p[2], p[3]);
    min_dihedral.push_back(q.min_dihedral);
    liu_joe.push_back(q.liu_joe);
    max_edge_ratio = std::max(max_edge_ratio, q.edge_ratio);
    n_inverted += q.volume <= 0.;
    total_volume += std::abs(q.volume);
    auto& m = material[static_cast<int>(c3t3.subdomain_index(c))];
    ++m.first;
    m.second += std::abs(q.volume);
  }
  const std::size_t n_tets = min_dihedral.size();
  const double min_dih =
      n_tets ? *std::min_element(min_dihedral.begin(), min_dihedral.end()) : std::nan("");
  const double min_lj = n_tets ? *std::min_element(liu_joe.begin(), liu_joe.end()) : std::nan("");
  const double p01_dih = percentile(min_dihedral, 0.01);
  const double p01_lj = percentile(liu_joe, 0.01);
  phase("quality");

  // Volumes against the voxels: every nonzero label; the headline figure is the largest
  // |relative difference| over regions of more than 1000 voxels (as in labelmesh's report).
  const double voxel_volume = spacing[0] * spacing[1] * spacing[2];
  double max_rel = 0.;
  int max_rel_label = 0;
  std::size_t missing = 0;
  std::ostringstream materials;
  bool first = true;
  for (const auto& [label, count] : voxels) {
    if (label == 0)
      continue;
    const auto it = material.find(label);
    const std::size_t cells = it == material.end() ? 0 : it->second.first;
    const double volume = it == material.end() ? 0. : it->second.second;
    const double reference = double(count) * voxel_volume;
    const double rel = (volume - reference) / reference;
    if (count > 1000 && std::abs(rel) > std::abs(max_rel)) {
      max_rel = rel;
      max_rel_label = label;
    }
    missing += cells == 0;
    materials << (first ? "" : ",") << "{\"label\":" << label << ",\"voxels\":" << count
              << ",\"cells\":" << cells << ",\"volume\":" << number(volume)
              << ",\"relative_volume_difference\":" << number(rel) << "}";
    first = false;
  }

  double mesh_seconds = 0.;
  for (const auto& [name, s] : seconds)
    if (name == "refine" || name == "perturb" || name == "exude")
      mesh_seconds += s;

  std::ostringstream out;
  out << "{\"mesher\":\"cgal_mesh3\",\"cgal_version\":\"" LABELMESH_BENCH_STR(CGAL_VERSION) "\""
      << ",\"input\":" << json_string(input) << ",\"size\":" << number(size)
      << ",\"criteria\":{\"facet_angle\":30,\"facet_size\":" << number(size)
      << ",\"facet_distance\":" << number(distance)
      << ",\"cell_radius_edge_ratio\":3,\"cell_size\":" << number(cell_size)
      << ",\"perturb_exude\":" << (optimise ? "true" : "false") << "}"
      << ",\"image\":{\"size\":[" << dims[0] << "," << dims[1] << "," << dims[2]
      << "],\"spacing\":[" << number(spacing[0]) << "," << number(spacing[1]) << ","
      << number(spacing[2]) << "]}"
      << ",\"tets\":" << n_tets << ",\"vertices\":" << used.size()
      << ",\"vertices_in_triangulation\":" << c3t3.triangulation().number_of_vertices()
      << ",\"total_volume\":" << number(total_volume) << ",\"phases\":[";
  for (std::size_t i = 0; i < seconds.size(); ++i)
    out << (i ? "," : "") << "{\"name\":\"" << seconds[i].first
        << "\",\"seconds\":" << number(seconds[i].second) << ",\"cpu_seconds\":" << number(cpu[i])
        << ",\"peak_memory_mib\":" << number(peaks[i].second) << "}";
  out << "],\"mesh_seconds\":" << number(mesh_seconds)
      << ",\"total_seconds\":" << number(clock.since_start())
      << ",\"cpu_seconds\":" << number(cpu_seconds())
      << ",\"peak_memory_mib\":" << number(peak_rss_mib())
      << ",\"quality\":{\"min_dihedral\":" << number(min_dih)
      << ",\"p01_dihedral\":" << number(p01_dih) << ",\"min_liu_joe\":" << number(min_lj)
      << ",\"p01_liu_joe\":" << number(p01_lj) << ",\"max_edge_ratio\":" << number(max_edge_ratio)
      << ",\"n_inverted\":" << n_inverted
      << "},\"max_relative_volume_difference\":" << number(max_rel)
      << ",\"max_relative_volume_difference_label\":" << max_rel_label
      << ",\"materials_without_cells\":" << missing << ",\"materials\":[" << materials.str()
      << "]}";
  std::cout << out.str() << std::endl;
  return 0;
}
