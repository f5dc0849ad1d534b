#include "mesher/cli/info_command.h"

#include "mesher/core/text_lists.h"

#include "mesher/report/json_text.h"
#include "mesher/report/mesh_report.h"
#include "mesher/volume/label_components.h"
#include "mesher/volume/read_label_volume.h"

#include <iostream>
#include <limits>
#include <sstream>

namespace labelmesh {

namespace {

struct InfoOptions {
  std::string input;
  std::vector<std::string> fraction_files;
  std::vector<Label> fraction_labels;
  Label background = 0;
  bool json = false;
};

Label label_value(const std::string& option, const std::string& text) {
  Label label = 0;
  if (!parse_label(text, label).empty())
    throw Error(option + " expects integer labels, got '" + text + "'");
  return label;
}

InfoOptions parse_info_options(int argc, char** argv) {
  InfoOptions o;
  for (int i = 2; i < argc; ++i) {
    std::string arg = argv[i], value;
    if (arg == "--json") {
      o.json = true;
      continue;
    }
    if (arg.rfind("--", 0) != 0) {
      if (!o.input.empty())
        throw Error("more than one input image given ('" + o.input + "', '" + arg + "')");
      o.input = arg;
      continue;
    }
    if (const auto eq = arg.find('='); eq != std::string::npos) {
      value = arg.substr(eq + 1);
      arg = arg.substr(0, eq);
    } else if (i + 1 < argc)
      value = argv[++i];
    else
      throw Error("option " + arg + " needs a value");
    if (arg == "--fractions")
      o.fraction_files = split_list(value);
    else if (arg == "--fraction-labels") {
      o.fraction_labels.clear();
      for (const auto& l : split_list(value))
        o.fraction_labels.push_back(label_value(arg, l));
    } else if (arg == "--background")
      o.background = label_value(arg, value);
    else
      throw Error("unknown option '" + arg +
                  "' for info (IMAGE, --fractions, --fraction-labels, --background, --json)");
  }
  if (o.input.empty() && o.fraction_files.empty())
    throw Error("no input image given (labelmesh info IMAGE)");
  if (!o.input.empty() && !o.fraction_files.empty())
    throw Error("give either an input image or --fractions, not both");
  if (!o.fraction_files.empty() && o.fraction_labels.empty())
    throw Error("--fractions needs --fraction-labels");
  return o;
}

template <int dim>
std::string info_text(const std::string& file, const LabelVolume<dim>& v, const InfoOptions& o) {
  const auto counts = count_voxels(v);
  const auto pieces = label_components(v);
  double voxel = 1;
  for (int d = 0; d < dim; ++d)
    voxel *= v.spacing[d];
  // The image box reaches half a voxel beyond the outermost centres.
  Point<dim> lo = Point<dim>::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (int corner = 0; corner < (1 << dim); ++corner) {
    Point<dim> index;
    for (int d = 0; d < dim; ++d)
      index[d] = (corner >> d & 1) ? double(v.size[d]) - 0.5 : -0.5;
    const Point<dim> x = v.to_world(index);
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  const std::size_t n_labels = counts.size() - counts.count(o.background);
  std::ostringstream s;
  s.imbue(std::locale::classic());
  s << std::setprecision(10);
  if (o.json) {
    const auto list = [&](const auto& values) {
      std::string t = "[";
      for (int d = 0; d < dim; ++d)
        t += (d ? ", " : "") + json_number(double(values[d]));
      return t + "]";
    };
    s << "{\n  \"file\": " << json_string(file) << ",\n  \"dimension\": " << dim
      << ",\n  \"size\": " << list(v.size) << ",\n  \"voxels\": " << v.n_points()
      << ",\n  \"spacing\": " << list(v.spacing) << ",\n  \"origin\": " << list(v.origin)
      << ",\n  \"direction\": [";
    for (int r = 0; r < dim; ++r)
      s << (r ? ", " : "") << list(v.direction.row(r));
    s << "],\n  \"extent\": [";
    for (int d = 0; d < dim; ++d)
      s << (d ? ", " : "") << "[" << json_number(lo[d]) << ", " << json_number(hi[d]) << "]";
    s << "],\n  \"fraction_channels\": " << v.fractions.size()
      << ",\n  \"background\": " << o.background << ",\n  \"labels\": " << n_labels
      << ",\n  \"per_label\": [";
    bool first = true;
    for (const auto& [label, n] : counts) {
      const auto& c = pieces.at(label);
      s << (first ? "\n" : ",\n") << "    {\"label\": " << label
        << ", \"background\": " << (label == o.background ? "true" : "false")
        << ", \"voxels\": " << n << ", \"volume\": " << json_number(double(n) * voxel)
        << ", \"components\": " << c.components << ", \"box\": [";
      for (int d = 0; d < dim; ++d)
        s << (d ? ", " : "") << "[" << c.lower[d] << ", " << c.upper[d] << "]";
      s << "]}";
      first = false;
    }
    s << "\n  ]\n}\n";
    return s.str();
  }
  s << "file        " << file << "\ndimension   " << dim << "\nsize        ";
  for (int d = 0; d < dim; ++d)
    s << (d ? " x " : "") << v.size[d];
  s << " voxels (" << v.n_points() << ")\nspacing    ";
  for (int d = 0; d < dim; ++d)
    s << ' ' << v.spacing[d];
  s << "\norigin     ";
  for (int d = 0; d < dim; ++d)
    s << ' ' << v.origin[d];
  s << "\ndirection   ";
  for (int r = 0; r < dim; ++r) {
    s << (r ? "; " : "[");
    for (int d = 0; d < dim; ++d)
      s << (d ? " " : "") << v.direction(r, d) + 0.0; // no "-0"
  }
  s << "]\nextent      ";
  for (int d = 0; d < dim; ++d)
    s << (d ? " x " : "") << "[" << lo[d] << ", " << hi[d] << "]";
  s << " (world units)\n";
  if (v.has_fractions())
    s << "fractions   " << v.fractions.size() << " channels (labels: their argmax)\n";
  s << "labels      " << n_labels << " (besides the background " << o.background << ")\n";
  s << "\n       label       voxels          volume  components  bounding box (voxels)\n";
  for (const auto& [label, n] : counts) {
    const auto& c = pieces.at(label);
    s << std::setw(12) << label << std::setw(13) << n << std::setw(16) << double(n) * voxel
      << std::setw(12) << c.components << "  ";
    for (int d = 0; d < dim; ++d)
      s << (d ? " x " : "") << c.lower[d] << ".." << c.upper[d];
    s << (label == o.background ? "  (background)" : "") << '\n';
  }
  return s.str();
}

template <int dim>
int run_info(const InfoOptions& o) {
  const bool fractions = !o.fraction_labels.empty();
  const std::string file = o.input.empty() ? o.fraction_files.front() : o.input;
  const LabelVolume<dim> volume =
      fractions
          ? read_fraction_volume<dim>(o.fraction_files.empty() ? std::vector<std::string>{o.input}
                                                               : o.fraction_files,
                                      o.fraction_labels)
          : read_label_volume<dim>(o.input);
  std::cout << info_text(file, volume, o);
  return 0;
}

} // namespace

int run_info_command(int argc, char** argv) {
  const InfoOptions o = parse_info_options(argc, argv);
  const int dim = image_dimension(o.input.empty() ? o.fraction_files.front() : o.input);
  return dim == 2 ? run_info<2>(o) : run_info<3>(o);
}

} // namespace labelmesh
