// Reading label maps and fractions: the bundled real maps, small synthetic images written by ITK
// in every supported format, and bad input, which must surface as one-line labelmesh::Error.
#include "mesher/volume/read_label_volume.h"
#include "tests/io/expect_error.h"
#include "tests/io/scratch_dir.h"

// System Eigen in full before ITK, whose bundled Eigen 3.3 shares its include guards.
#include <Eigen/Dense>

#include <itkImage.h>
#include <itkImageFileWriter.h>
#include <itkImageRegionIteratorWithIndex.h>
#include <itkMRCImageIO.h>
#include <itkMetaImageIO.h>
#include <itkNiftiImageIO.h>
#include <itkNrrdImageIO.h>
#include <itkRGBPixel.h>
#include <itkTIFFImageIO.h>
#include <itkVTKImageIO.h>
#include <itkVectorImage.h>

#include <gtest/gtest.h>

#include <complex>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <unistd.h>

namespace labelmesh {
namespace {

namespace fs = std::filesystem;

const std::string data_dir = LABELMESH_DATA_DIR;

// ---------------------------------------------------------------------------------------------
// Writing test images with ITK.

itk::ImageIOBase::Pointer io_for(const std::string& filename) {
  auto ends = [&](const std::string& e) {
    return filename.size() >= e.size() &&
           filename.compare(filename.size() - e.size(), e.size(), e) == 0;
  };
  if (ends(".nii") || ends(".nii.gz"))
    return itk::NiftiImageIO::New().GetPointer();
  if (ends(".nrrd") || ends(".nhdr"))
    return itk::NrrdImageIO::New().GetPointer();
  if (ends(".mha") || ends(".mhd"))
    return itk::MetaImageIO::New().GetPointer();
  if (ends(".tif"))
    return itk::TIFFImageIO::New().GetPointer();
  if (ends(".mrc"))
    return itk::MRCImageIO::New().GetPointer();
  if (ends(".vtk"))
    return itk::VTKImageIO::New().GetPointer();
  throw std::logic_error("no writer for " + filename);
}

template <typename TImage>
void write(const TImage* image, const std::string& filename, bool compress = false) {
  auto writer = itk::ImageFileWriter<TImage>::New();
  writer->SetImageIO(io_for(filename));
  writer->SetFileName(filename);
  writer->SetInput(image);
  writer->SetUseCompression(compress);
  writer->Update();
}

template <int dim>
struct Grid {
  std::array<std::size_t, dim> size;
  std::array<double, dim> spacing;
  std::array<double, dim> origin;
  Matrix<dim> direction = Matrix<dim>::Identity();
};

// An ITK image on grid whose value at index i is value(i).
template <typename TImage, int dim>
typename TImage::Pointer make_image(
    const Grid<dim>& grid,
    const std::function<typename TImage::PixelType(const std::array<std::ptrdiff_t, dim>&)>& value,
    unsigned int components = 1) {
  auto image = TImage::New();
  typename TImage::RegionType region;
  typename TImage::SpacingType spacing;
  typename TImage::PointType origin;
  typename TImage::DirectionType direction;
  for (int d = 0; d < dim; ++d) {
    region.SetSize(d, grid.size[d]);
    spacing[d] = grid.spacing[d];
    origin[d] = grid.origin[d];
    for (int e = 0; e < dim; ++e)
      direction[e][d] = grid.direction(e, d);
  }
  image->SetRegions(region);
  image->SetSpacing(spacing);
  image->SetOrigin(origin);
  image->SetDirection(direction);
  if constexpr (std::is_same_v<TImage, itk::VectorImage<float, dim>>)
    image->SetNumberOfComponentsPerPixel(components);
  image->Allocate();
  for (itk::ImageRegionIteratorWithIndex<TImage> it(image, region); !it.IsAtEnd(); ++it) {
    std::array<std::ptrdiff_t, dim> i;
    for (int d = 0; d < dim; ++d)
      i[d] = it.GetIndex()[d];
    it.Set(value(i));
  }
  return image;
}

template <typename T, int dim>
void write_labels(const std::string& filename, const Grid<dim>& grid,
                  const std::function<T(const std::array<std::ptrdiff_t, dim>&)>& value,
                  bool compress = false) {
  using Image = itk::Image<T, dim>;
  write(make_image<Image, dim>(grid, value).GetPointer(), filename, compress);
}

// A pattern with every label at several places, distinct along each axis.
template <int dim>
Label pattern(const std::array<std::ptrdiff_t, dim>& i) {
  Label l = static_cast<Label>(7 * i[0] + 3 * i[1]);
  if constexpr (dim == 3)
    l += static_cast<Label>(5 * i[2]);
  return l % 6;
}

template <int dim>
std::vector<Label>
expected_labels(const Grid<dim>& grid,
                const std::function<Label(const std::array<std::ptrdiff_t, dim>&)>& value) {
  LabelVolume<dim> v;
  v.size = grid.size;
  std::vector<Label> labels(v.n_points());
  std::array<std::ptrdiff_t, dim> i{};
  for (std::size_t p = 0; p < labels.size(); ++p) {
    std::size_t q = p;
    for (int d = 0; d < dim; ++d) {
      i[d] = static_cast<std::ptrdiff_t>(q % grid.size[d]);
      q /= grid.size[d];
    }
    labels[p] = value(i);
  }
  return labels;
}

const Grid<3> grid3{{7, 5, 4}, {0.5, 0.75, 1.25}, {1.0, -2.0, 3.5}};
const Grid<2> grid2{{6, 9}, {0.25, 2.0}, {-1.5, 4.0}};

// A rotation about z by 30 degrees combined with a flip of the y axis.
Matrix<3> oblique_direction() {
  const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
  Matrix<3> r;
  r << c, s, 0, s, -c, 0, 0, 0, 1;
  return r;
}

std::map<Label, std::size_t> count_labels(const std::vector<Label>& labels) {
  std::map<Label, std::size_t> counts;
  Label last = 0;
  std::size_t* slot = nullptr;
  for (Label l : labels) {
    if (!slot || l != last) {
      slot = &counts[l];
      last = l;
    }
    ++*slot;
  }
  return counts;
}

std::map<Label, std::size_t> parse_counts(const std::string& text) {
  std::map<Label, std::size_t> counts;
  std::istringstream in(text);
  std::string item;
  while (in >> item) {
    const auto colon = item.find(':');
    counts[std::stoi(item.substr(0, colon))] = std::stoull(item.substr(colon + 1));
  }
  return counts;
}

using test::expect_error;

void write_text(const std::string& filename, const std::string& text) {
  std::ofstream(filename, std::ios::binary) << text;
}

// ---------------------------------------------------------------------------------------------
// The bundled real label maps (counts from examples/data/README.md).

TEST(ReadRealMaps, Brodmann) {
  const std::string file = data_dir + "/brodmann/brodmann.nii.gz";
  EXPECT_EQ(image_dimension(file), 3);
  const auto v = read_label_volume<3>(file);
  EXPECT_EQ(v.size, (std::array<std::size_t, 3>{181, 217, 181}));
  for (int d = 0; d < 3; ++d)
    EXPECT_NEAR(v.spacing[d], 1.0, 1e-6);
  // NIfTI's RAS axes read as LPS: x and y flip.
  EXPECT_NEAR(v.direction(0, 0), -1.0, 1e-6);
  EXPECT_NEAR(v.direction(1, 1), -1.0, 1e-6);
  EXPECT_NEAR(v.direction(2, 2), 1.0, 1e-6);
  EXPECT_EQ(count_labels(v.labels),
            parse_counts("0:5757018 1:3079 2:14491 3:24988 4:34133 5:15942 6:98011 7:49438 8:25307 "
                         "9:36227 10:37235 11:65959 17:30366 18:77215 19:82758 20:89799 21:46894 "
                         "22:22652 23:18943 24:10500 25:13692 26:1836 27:7536 28:4857 29:2725 "
                         "30:19575 32:32053 34:4901 35:6928 36:14783 37:81365 38:27141 39:28753 "
                         "40:32231 41:8073 42:6569 43:6683 44:18843 45:28499 46:28523 47:34452 "
                         "48:158164"));
}

TEST(ReadRealMaps, Mni152Pveseg) {
  const auto v = read_label_volume<3>(data_dir + "/mni152_pveseg/mni152_pveseg.nii.gz");
  EXPECT_EQ(v.size, (std::array<std::size_t, 3>{207, 256, 215}));
  for (int d = 0; d < 3; ++d)
    EXPECT_NEAR(v.spacing[d], 0.737463, 1e-6);
  EXPECT_EQ(count_labels(v.labels), parse_counts("0:5997681 1:908223 2:2262238 3:2225138"));
}

// Its header's CompressedDataSize is wrong; MetaIO alone would zero the last 2670 voxels.
TEST(ReadRealMaps, FrogTissue) {
  const std::string file = data_dir + "/frogtissue/frogtissue.mhd";
  EXPECT_EQ(image_dimension(file), 3);
  const auto v = read_label_volume<3>(file);
  EXPECT_EQ(v.size, (std::array<std::size_t, 3>{500, 470, 136}));
  EXPECT_EQ(v.spacing, (std::array<double, 3>{1.0, 1.0, 1.5}));
  EXPECT_EQ(count_labels(v.labels),
            parse_counts("0:30803043 1:35279 2:19172 3:38129 4:37146 5:16085 6:37030 7:27807 "
                         "8:39181 9:51297 10:204672 11:47626 12:24263 13:440722 14:3891 15:133880 "
                         "16:252 17:38 20:29 21:4 23:6 24:239 25:121 26:16 27:32 29:40"));
}

// ---------------------------------------------------------------------------------------------
// Every format round trip: labels exactly, and whatever geometry the format can store.

struct FormatCase {
  std::string file;
  bool compress;
  bool stores_spacing_z; // TIFF stores no slice spacing
  bool stores_origin;
  bool stores_direction;
  double tolerance; // NIfTI and MRC store single precision
};

void write_format_case(const FormatCase& c, const Grid<3>& grid) {
  const std::string f = temp(c.file);
  if (c.file.find(".tif") != std::string::npos)
    write_labels<std::uint16_t, 3>(f, grid, [](auto& i) { return std::uint16_t(pattern<3>(i)); });
  else if (c.file.find(".mrc") != std::string::npos)
    write_labels<std::uint8_t, 3>(f, grid, [](auto& i) { return std::uint8_t(pattern<3>(i)); });
  else if (c.file.find(".vtk") != std::string::npos)
    write_labels<float, 3>(f, grid, [](auto& i) { return float(pattern<3>(i)); });
  else
    write_labels<std::int16_t, 3>(
        f, grid, [](auto& i) { return std::int16_t(pattern<3>(i)); }, c.compress);
}

void PrintTo(const FormatCase& c, std::ostream* os) {
  *os << c.file;
}

class ReadFormat : public ::testing::TestWithParam<FormatCase> {};

TEST_P(ReadFormat, RoundTrip) {
  const FormatCase& c = GetParam();
  Grid<3> grid = grid3;
  if (c.stores_direction)
    grid.direction = oblique_direction();
  write_format_case(c, grid);
  const std::string f = temp(c.file);
  EXPECT_EQ(image_dimension(f), 3);
  const auto v = read_label_volume<3>(f);
  EXPECT_EQ(v.size, grid.size);
  EXPECT_EQ(v.labels, expected_labels<3>(grid, pattern<3>));
  EXPECT_NEAR(v.spacing[0], grid.spacing[0], c.tolerance);
  EXPECT_NEAR(v.spacing[1], grid.spacing[1], c.tolerance);
  if (c.stores_spacing_z) {
    EXPECT_NEAR(v.spacing[2], grid.spacing[2], c.tolerance);
  }
  if (c.stores_origin) {
    for (int d = 0; d < 3; ++d)
      EXPECT_NEAR(v.origin[d], grid.origin[d], c.tolerance) << "axis " << d;
  }
  if (c.stores_direction) {
    EXPECT_LT((v.direction - grid.direction).norm(), c.tolerance) << v.direction;
  } else {
    EXPECT_LT((v.direction - Matrix<3>::Identity()).norm(), 1e-12);
  }
}

INSTANTIATE_TEST_SUITE_P(Formats, ReadFormat,
                         ::testing::Values(FormatCase{"rt.nii.gz", false, true, true, true, 1e-6},
                                           FormatCase{"rt.nii", false, true, true, true, 1e-6},
                                           FormatCase{"rt.nrrd", false, true, true, true, 1e-12},
                                           FormatCase{"rt_gz.nrrd", true, true, true, true, 1e-12},
                                           FormatCase{"rt.nhdr", false, true, true, true, 1e-12},
                                           FormatCase{"rt.mha", false, true, true, true, 1e-12},
                                           FormatCase{"rt_z.mha", true, true, true, true, 1e-12},
                                           FormatCase{"rt_z.mhd", true, true, true, true, 1e-12},
                                           FormatCase{"rt.tif", false, false, false, false, 1e-4},
                                           FormatCase{"rt.mrc", false, true, true, false, 1e-6},
                                           FormatCase{"rt.vtk", false, true, true, false, 1e-6}),
                         [](const auto& info) {
                           std::string name = info.param.file;
                           for (char& ch : name)
                             if (!std::isalnum(static_cast<unsigned char>(ch)))
                               ch = '_';
                           return name;
                         });

// A .seg.nrrd as 3D Slicer writes it is a NRRD label map; the name must not confuse the reader.
TEST(ReadFormats, SegNrrd) {
  const std::string f = temp("segmentation.seg.nrrd");
  write_labels<std::uint8_t, 3>(
      f, grid3, [](auto& i) { return std::uint8_t(pattern<3>(i)); }, true);
  const auto v = read_label_volume<3>(f);
  EXPECT_EQ(v.labels, expected_labels<3>(grid3, pattern<3>));
}

// CCP4 maps are MRC files under another name.
TEST(ReadFormats, Ccp4Map) {
  write_labels<std::uint8_t, 3>(temp("ccp4.mrc"), grid3,
                                [](auto& i) { return std::uint8_t(pattern<3>(i)); });
  fs::copy_file(temp("ccp4.mrc"), temp("ccp4.map"), fs::copy_options::overwrite_existing);
  const auto v = read_label_volume<3>(temp("ccp4.map"));
  EXPECT_EQ(v.labels, expected_labels<3>(grid3, pattern<3>));
}

TEST(ReadFormats, VtiIsRejectedClearly) {
  write_text(temp("image.vti"),
             "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\"></VTKFile>\n");
  expect_error([] { read_label_volume<3>(temp("image.vti")); }, ".vti");
}

// Every component type, with values at the edges of what a Label holds.
template <typename T>
void check_component_type(const std::string& name) {
  SCOPED_TRACE(name);
  const std::string f = temp("type_" + name + ".mha");
  const T low =
      std::is_signed_v<T> ? std::max<double>(std::numeric_limits<T>::lowest(), -2147483648.0) : 0;
  // The largest label the type holds; float's nearest below 2^31 is 2^31 - 128.
  T high = static_cast<T>(std::min<double>(std::numeric_limits<T>::max(), 2147483647.0));
  if constexpr (std::is_same_v<T, float>)
    high = std::nextafter(2147483648.0f, 0.0f);
  const auto value = [&](const std::array<std::ptrdiff_t, 3>& i) -> T {
    if (i[0] == 0 && i[1] == 0 && i[2] == 0)
      return low;
    if (i[0] == 1 && i[1] == 0 && i[2] == 0)
      return high;
    return static_cast<T>(pattern<3>(i));
  };
  write_labels<T, 3>(f, grid3, value);
  const auto v = read_label_volume<3>(f);
  ASSERT_EQ(v.labels.size(), 140u);
  EXPECT_EQ(v.labels[0], static_cast<Label>(low));
  EXPECT_EQ(v.labels[1], static_cast<Label>(high));
  EXPECT_EQ(v.labels[2], pattern<3>({2, 0, 0}));
  EXPECT_EQ(v.labels[139], pattern<3>({6, 4, 3}));
}

TEST(ReadTypes, AllComponentTypes) {
  check_component_type<std::uint8_t>("u8");
  check_component_type<std::int8_t>("i8");
  check_component_type<std::uint16_t>("u16");
  check_component_type<std::int16_t>("i16");
  check_component_type<std::uint32_t>("u32");
  check_component_type<std::int32_t>("i32");
  check_component_type<std::uint64_t>("u64");
  check_component_type<std::int64_t>("i64");
  check_component_type<float>("f32");
  check_component_type<double>("f64");
}

TEST(ReadTypes, OutOfLabelRange) {
  write_labels<std::uint32_t, 3>(temp("big_u32.nrrd"), grid3,
                                 [](auto& i) { return i[2] == 3 ? 3000000000u : 1u; });
  expect_error([] { read_label_volume<3>(temp("big_u32.nrrd")); },
               "value 3000000000 at voxel (0,0,3), outside the 32-bit label range");
  write_labels<std::int64_t, 3>(temp("small_i64.nrrd"), grid3, [](auto& i) {
    return i[0] == 6 ? std::int64_t(-5000000000) : std::int64_t(2);
  });
  expect_error([] { read_label_volume<3>(temp("small_i64.nrrd")); },
               "-5000000000 at voxel (6,0,0)");
  write_labels<double, 3>(temp("big_f64.nrrd"), grid3,
                          [](auto& i) { return i[1] == 4 ? 1e12 : 0.0; });
  expect_error([] { read_label_volume<3>(temp("big_f64.nrrd")); },
               "outside the 32-bit label range");
  write_labels<float, 3>(temp("big_f32.mha"), grid3, [](auto& i) {
    return i[0] == 0 ? 2147483648.0f : 0.0f; // 2^31 - 1 rounds up to this in float
  });
  expect_error([] { read_label_volume<3>(temp("big_f32.mha")); },
               "value 2147483648 at voxel (0,0,0), outside the 32-bit label range");
}

// ---------------------------------------------------------------------------------------------
// Geometry and options.

TEST(ReadGeometry, DirectionPreserved) {
  Grid<3> grid = grid3;
  grid.direction = oblique_direction();
  for (const std::string name : {"dir.nii.gz", "dir.nrrd", "dir.mha"}) {
    write_labels<std::uint8_t, 3>(temp(name), grid,
                                  [](auto& i) { return std::uint8_t(pattern<3>(i)); });
    const auto v = read_label_volume<3>(temp(name));
    EXPECT_LT((v.direction - grid.direction).norm(), 1e-6) << name << "\n" << v.direction;
    // World position of the last voxel, as ITK computes it.
    const Point<3> last = v.to_world(Point<3>(6, 4, 3));
    Point<3> expected = Point<3>(1.0, -2.0, 3.5) + grid.direction * Point<3>(3.0, 3.0, 3.75);
    EXPECT_LT((last - expected).norm(), 1e-5) << name;
  }
}

TEST(ReadOptionsTest, SpacingOverride) {
  write_labels<std::uint8_t, 3>(temp("override.mha"), grid3,
                                [](auto& i) { return std::uint8_t(pattern<3>(i)); });
  ReadOptions options;
  options.spacing = std::vector<double>{2.0, 3.0, 4.5};
  const auto v = read_label_volume<3>(temp("override.mha"), options);
  EXPECT_EQ(v.spacing, (std::array<double, 3>{2.0, 3.0, 4.5}));
  EXPECT_NEAR(v.origin[1], -2.0, 1e-12); // origin stays the file's
  EXPECT_EQ(v.labels, expected_labels<3>(grid3, pattern<3>));
}

TEST(ReadOptionsTest, BadSpacingOverride) {
  write_labels<std::uint8_t, 3>(temp("badspacing.mha"), grid3,
                                [](auto& i) { return std::uint8_t(pattern<3>(i)); });
  const auto read_with = [](std::vector<double> spacing) {
    ReadOptions options;
    options.spacing = spacing;
    read_label_volume<3>(temp("badspacing.mha"), options);
  };
  expect_error([&] { read_with({1.0, -1.0, 1.0}); }, "not a positive number");
  expect_error([&] { read_with({1.0, 0.0, 1.0}); }, "not a positive number");
  expect_error([&] { read_with({1.0, 1.0, std::nan("")}); }, "not a positive number");
  expect_error([&] { read_with({1.0, 1.0}); }, "2 value(s) given, but the image is 3D");
  expect_error([&] { read_with({1.0, 1.0, 1.0, 1.0}); }, "4 value(s) given");
  expect_error([&] { read_with({}); }, "0 value(s) given");
}

TEST(ReadOptionsTest, Merge) {
  write_labels<std::uint8_t, 3>(temp("merge.nrrd"), grid3,
                                [](auto& i) { return std::uint8_t(pattern<3>(i)); });
  ReadOptions options;
  options.merge = {{1, 2}, {2, 3}, {5, 0}}; // not chained: 1 becomes 2, not 3
  const auto v = read_label_volume<3>(temp("merge.nrrd"), options);
  const auto merged = [](const std::array<std::ptrdiff_t, 3>& i) {
    const Label l = pattern<3>(i);
    return l == 1 ? 2 : l == 2 ? 3 : l == 5 ? 0 : l;
  };
  EXPECT_EQ(v.labels, expected_labels<3>(grid3, merged));
  const auto counts = count_labels(v.labels);
  EXPECT_EQ(counts.count(1), 0u);
  EXPECT_EQ(counts.count(5), 0u);
}

// ---------------------------------------------------------------------------------------------
// 2D.

TEST(Read2D, TwoDimensionalImages) {
  for (const std::string name : {"flat.mha", "flat.nii.gz", "flat.nrrd", "flat.tif", "flat.vtk"}) {
    SCOPED_TRACE(name);
    const bool tif = name.find(".tif") != std::string::npos;
    write_labels<std::uint8_t, 2>(temp(name), grid2,
                                  [](auto& i) { return std::uint8_t(pattern<2>(i)); });
    EXPECT_EQ(image_dimension(temp(name)), 2);
    const auto v = read_label_volume<2>(temp(name));
    EXPECT_EQ(v.size, grid2.size);
    EXPECT_EQ(v.labels, expected_labels<2>(grid2, pattern<2>));
    if (!tif) {
      EXPECT_NEAR(v.spacing[0], 0.25, 1e-6);
      EXPECT_NEAR(v.spacing[1], 2.0, 1e-6);
      EXPECT_NEAR(v.origin[0], -1.5, 1e-6);
      EXPECT_NEAR(v.origin[1], 4.0, 1e-6);
    }
    expect_error([&] { read_label_volume<3>(temp(name)); }, "is a 2D image, but a 3D image");
  }
}

TEST(Read2D, OneSlice3DImage) {
  const Grid<3> slab{{6, 9, 1}, {0.25, 2.0, 5.0}, {-1.5, 4.0, 7.0}};
  write_labels<std::uint8_t, 3>(temp("slab.nrrd"), slab, [](auto& i) {
    return std::uint8_t(pattern<2>({i[0], i[1]}));
  });
  EXPECT_EQ(image_dimension(temp("slab.nrrd")), 2);
  const auto v = read_label_volume<2>(temp("slab.nrrd"));
  EXPECT_EQ(v.size, grid2.size);
  EXPECT_EQ(v.spacing, grid2.spacing);
  EXPECT_NEAR(v.origin[1], 4.0, 1e-12);
  EXPECT_EQ(v.labels, expected_labels<2>(grid2, pattern<2>));
  // As 3D it is a slab one voxel thick.
  const auto v3 = read_label_volume<3>(temp("slab.nrrd"));
  EXPECT_EQ(v3.size[2], 1u);
  EXPECT_EQ(v3.spacing[2], 5.0);
  // A stack with several slices is no 2D image.
  write_labels<std::uint8_t, 3>(temp("stack.nrrd"), grid3, [](auto&) { return std::uint8_t(1); });
  expect_error([] { read_label_volume<2>(temp("stack.nrrd")); }, "3D image with 4 slices");
}

// ---------------------------------------------------------------------------------------------
// Fractions.

// Three materials 10, 20, 30 whose fractions peak at different places, with exact ties on the
// plane i == 3 between the first two; normalised to sum to 1, as volume fractions do.
float fraction(int m, const std::array<std::ptrdiff_t, 3>& i) {
  const double x = static_cast<double>(i[0]);
  const double raw[3] = {i[0] == 3 ? 0.5 : std::max(0.0, 1.0 - x / 6.0),
                         i[0] == 3 ? 0.5 : x / 6.0 * (i[2] < 2 ? 1.0 : 0.4),
                         i[2] >= 2 ? 0.45 : 0.1};
  return static_cast<float>(raw[m] / (raw[0] + raw[1] + raw[2]));
}

std::vector<Label> fraction_argmax(const std::vector<Label>& labels) {
  return expected_labels<3>(grid3, [&](const std::array<std::ptrdiff_t, 3>& i) {
    std::size_t best = 0;
    for (std::size_t m = 1; m < 3; ++m)
      if (fraction(static_cast<int>(m), i) > fraction(static_cast<int>(best), i))
        best = m;
    return labels[best];
  });
}

TEST(ReadFractions, SeveralFiles) {
  std::vector<std::string> files;
  for (int m = 0; m < 3; ++m) {
    files.push_back(temp("frac" + std::to_string(m) + ".nii.gz"));
    write_labels<float, 3>(files.back(), grid3, [m](auto& i) { return fraction(m, i); });
  }
  const std::vector<Label> labels{10, 20, 30};
  const auto v = read_fraction_volume<3>(files, labels);
  EXPECT_EQ(v.size, grid3.size);
  EXPECT_NEAR(v.spacing[2], 1.25, 1e-6);
  EXPECT_EQ(v.fraction_labels, labels);
  ASSERT_EQ(v.fractions.size(), 3u);
  EXPECT_EQ(v.fractions[2][0], fraction(2, {0, 0, 0}));
  EXPECT_EQ(v.labels, fraction_argmax(labels));
  // The tie plane i == 3 goes to the first material, where 30 does not beat 0.5.
  EXPECT_EQ(v({3, 0, 0}), 10);
  const auto counts = count_labels(v.labels);
  EXPECT_GT(counts.at(10), 0u);
  EXPECT_GT(counts.at(20), 0u);
  EXPECT_GT(counts.at(30), 0u);

  // Merging 20 into 30 pools their fractions before the argmax.
  ReadOptions options;
  options.merge = {{20, 30}};
  const auto merged = read_fraction_volume<3>(files, labels, options);
  EXPECT_EQ(merged.fraction_labels, (std::vector<Label>{10, 30}));
  const std::size_t p = merged.linear_index({4, 0, 0});
  EXPECT_FLOAT_EQ(merged.fractions[1][p], fraction(1, {4, 0, 0}) + fraction(2, {4, 0, 0}));
  for (std::size_t q = 0; q < merged.n_points(); ++q)
    EXPECT_EQ(merged.labels[q], merged.fractions[0][q] >= merged.fractions[1][q] ? 10 : 30);
}

TEST(ReadFractions, FourDimensionalImage) {
  // x, y, z, channel: the channel axis is last.
  using Image4 = itk::Image<float, 4>;
  Grid<4> grid;
  grid.size = {7, 5, 4, 3};
  grid.spacing = {0.5, 0.75, 1.25, 1.0};
  grid.origin = {1.0, -2.0, 3.5, 0.0};
  write(make_image<Image4, 4>(grid,
                              [](const std::array<std::ptrdiff_t, 4>& i) {
                                return fraction(static_cast<int>(i[3]), {i[0], i[1], i[2]});
                              })
            .GetPointer(),
        temp("frac4d.nii.gz"));
  EXPECT_EQ(image_dimension(temp("frac4d.nii.gz")), 3);
  const std::vector<Label> labels{4, 5, 6};
  const auto v = read_fraction_volume<3>({temp("frac4d.nii.gz")}, labels);
  EXPECT_EQ(v.size, grid3.size);
  EXPECT_NEAR(v.origin[0], 1.0, 1e-6);
  EXPECT_EQ(v.labels, fraction_argmax(labels));
  expect_error([] { read_label_volume<3>(temp("frac4d.nii.gz")); }, "pass it as fractions");
  expect_error(
      [] {
        read_fraction_volume<3>({temp("frac4d.nii.gz")}, {1, 2});
      },
      "holds 3 channels, but 2 labels were given");
}

TEST(ReadFractions, VectorImage) {
  using VectorImage = itk::VectorImage<float, 3>;
  const auto image = make_image<VectorImage, 3>(
      grid3,
      [](const std::array<std::ptrdiff_t, 3>& i) {
        itk::VariableLengthVector<float> v(3);
        for (int m = 0; m < 3; ++m)
          v[m] = fraction(m, i);
        return v;
      },
      3);
  write(image.GetPointer(), temp("fracvec.mha"));
  write(image.GetPointer(), temp("fracvec.nrrd"));
  for (const std::string name : {"fracvec.mha", "fracvec.nrrd"}) {
    const auto v = read_fraction_volume<3>({temp(name)}, {1, 2, 3});
    EXPECT_EQ(v.labels, fraction_argmax({1, 2, 3})) << name;
    expect_error([&] { read_label_volume<3>(temp(name)); }, "3-component pixels: not a label map");
  }
}

TEST(ReadFractions, TwoDimensional) {
  std::vector<std::string> files;
  for (int m = 0; m < 2; ++m) {
    files.push_back(temp("frac2d_" + std::to_string(m) + ".mha"));
    write_labels<float, 2>(files.back(), grid2, [m](auto& i) {
      // material 1 wins for i < 3, ties at 2.5: none
      return m == 0 ? 0.2f * float(i[0]) : 1.0f - 0.2f * float(i[0]);
    });
  }
  const auto v = read_fraction_volume<2>(files, {7, 8});
  EXPECT_EQ(v.size, grid2.size);
  EXPECT_EQ(v.labels, expected_labels<2>(grid2, [](auto& i) { return i[0] < 3 ? 8 : 7; }));
}

// Volume fractions lie in [0, 1] and sum to 1 at every voxel, within the tolerance.
TEST(ReadFractions, SumsAndRangeAreChecked) {
  write_labels<float, 3>(temp("f05.mha"), grid3, [](auto&) { return 0.5f; });
  write_labels<float, 3>(temp("f03.mha"), grid3, [](auto& i) { return i[1] == 2 ? 0.3f : 0.5f; });
  write_labels<float, 3>(temp("fneg.mha"), grid3, [](auto& i) { return i[0] == 4 ? -0.2f : 0.5f; });
  write_labels<float, 3>(temp("f15.mha"), grid3, [](auto& i) { return i[0] == 4 ? 1.5f : 0.5f; });
  EXPECT_NO_THROW(read_fraction_volume<3>({temp("f05.mha"), temp("f05.mha")}, {1, 2}));
  expect_error(
      [] {
        read_fraction_volume<3>({temp("f05.mha"), temp("f03.mha")}, {1, 2});
      },
      "at voxel (0,2,0) they sum to 0.8");
  expect_error(
      [] {
        read_fraction_volume<3>({temp("f05.mha"), temp("fneg.mha")}, {1, 2});
      },
      "outside [0, 1]");
  expect_error(
      [] {
        read_fraction_volume<3>({temp("f05.mha"), temp("f15.mha")}, {1, 2});
      },
      "outside [0, 1]");
  // Three channels that sum to 1.5: only a soft segmentation with a part missing does that.
  expect_error(
      [] {
        read_fraction_volume<3>({temp("f05.mha"), temp("f05.mha"), temp("f05.mha")}, {1, 2, 3});
      },
      "sum to 1.5");
  ReadOptions loose;
  loose.fraction_sum_tolerance = 0.25;
  EXPECT_NO_THROW(read_fraction_volume<3>({temp("f05.mha"), temp("f03.mha")}, {1, 2}, loose));
}

TEST(ReadFractions, BadInput) {
  write_labels<float, 3>(temp("fa.mha"), grid3, [](auto&) { return 0.5f; });
  Grid<3> shifted = grid3;
  shifted.origin[2] += 1.0;
  write_labels<float, 3>(temp("fb.mha"), shifted, [](auto&) { return 0.5f; });
  Grid<3> bigger = grid3;
  bigger.size[0] = 8;
  write_labels<float, 3>(temp("fc.mha"), bigger, [](auto&) { return 0.5f; });
  Grid<3> finer = grid3;
  finer.spacing[1] = 0.7;
  write_labels<float, 3>(temp("fd.mha"), finer, [](auto&) { return 0.5f; });
  write_labels<float, 3>(temp("fnan.mha"), grid3,
                         [](auto& i) { return i[0] == 2 ? std::nanf("") : 0.5f; });

  expect_error(
      [] {
        read_fraction_volume<3>({temp("fa.mha"), temp("fb.mha")}, {1, 2});
      },
      "differ in origin on axis 2");
  expect_error(
      [] {
        read_fraction_volume<3>({temp("fa.mha"), temp("fc.mha")}, {1, 2});
      },
      "differ in size (7 x 5 x 4 vs 8 x 5 x 4)");
  expect_error(
      [] {
        read_fraction_volume<3>({temp("fa.mha"), temp("fd.mha")}, {1, 2});
      },
      "differ in spacing on axis 1");
  // With a spacing override the files' own spacings do not matter.
  ReadOptions options;
  options.spacing = std::vector<double>{1, 1, 1};
  EXPECT_NO_THROW(read_fraction_volume<3>({temp("fa.mha"), temp("fd.mha")}, {1, 2}, options));
  expect_error(
      [] {
        read_fraction_volume<3>({temp("fa.mha"), temp("fnan.mha")}, {1, 2});
      },
      "holds NaN at voxel (2,0,0)");
  expect_error(
      [] {
        read_fraction_volume<3>({temp("fa.mha"), temp("fa.mha")}, {1, 1});
      },
      "label 1 is given twice");
  expect_error(
      [] {
        read_fraction_volume<3>({temp("fa.mha"), temp("fb.mha")}, {1, 2, 3});
      },
      "2 files for 3 labels");
  expect_error([] { read_fraction_volume<3>({}, {1}); }, "no files");
  expect_error([] { read_fraction_volume<3>({temp("fa.mha")}, {}); }, "no material labels");
  expect_error(
      [] {
        read_fraction_volume<3>({temp("fa.mha"), temp("missing.mha")}, {1, 2});
      },
      "no such file");
}

// ---------------------------------------------------------------------------------------------
// Bad input: always a one-line Error naming the problem.

TEST(ReadErrors, MissingFile) {
  expect_error([] { read_label_volume<3>(temp("does_not_exist.nii.gz")); },
               "does_not_exist.nii.gz': no such file");
  expect_error([] { image_dimension(temp("does_not_exist.nii.gz")); }, "no such file");
  expect_error([] { read_label_volume<3>(""); }, "no such file");
  expect_error([] { read_label_volume<3>(ScratchDir::path().string()); }, "is a directory");
}

// Noise does not compress, so a cut lands deep in the voxel data.
void write_noise(const std::string& filename, bool compress) {
  std::uint32_t state = 12345;
  write_labels<std::uint16_t, 3>(
      filename, Grid<3>{{40, 40, 20}, {1, 1, 1}, {0, 0, 0}},
      [&](auto&) {
        state = state * 1664525u + 1013904223u;
        return std::uint16_t(state >> 16);
      },
      compress);
}

TEST(ReadErrors, TruncatedNiftiGz) {
  write_noise(temp("whole.nii.gz"), false);
  fs::copy_file(temp("whole.nii.gz"), temp("half.nii.gz"), fs::copy_options::overwrite_existing);
  fs::resize_file(temp("half.nii.gz"), fs::file_size(temp("whole.nii.gz")) / 2);
  EXPECT_NO_THROW(read_label_volume<3>(temp("whole.nii.gz")));
  expect_error([] { read_label_volume<3>(temp("half.nii.gz")); },
               "half.nii.gz': file is truncated or corrupt");
}

// ITK 5.2 itself only notices for NRRD; every other format is checked by the reader. Cut by half,
// and by a few bytes (the last voxels, or a TIFF's last directory).
struct TruncationCase {
  std::string file;
  std::string data_file; // the file that gets cut, if not `file`
  bool compress;
};

void PrintTo(const TruncationCase& c, std::ostream* os) {
  *os << c.file;
}

class ReadTruncated : public ::testing::TestWithParam<TruncationCase> {};

TEST_P(ReadTruncated, IsAnError) {
  const TruncationCase& c = GetParam();
  write_noise(temp(c.file), c.compress);
  const std::string cut = temp(c.data_file.empty() ? c.file : c.data_file);
  ASSERT_TRUE(fs::exists(cut));
  EXPECT_NO_THROW(read_label_volume<3>(temp(c.file)));
  const auto size = fs::file_size(cut);
  fs::resize_file(cut, size - 7);
  expect_error([&] { read_label_volume<3>(temp(c.file)); }, "file is truncated or corrupt");
  fs::resize_file(cut, size / 2);
  expect_error([&] { read_label_volume<3>(temp(c.file)); }, "file is truncated or corrupt");
}

INSTANTIATE_TEST_SUITE_P(
    Formats, ReadTruncated,
    ::testing::Values(
        TruncationCase{"cut.nii", "", false}, TruncationCase{"cut.nii.gz", "", false},
        TruncationCase{"cut.nrrd", "", false}, TruncationCase{"cut_gz.nrrd", "", true},
        TruncationCase{"cut.nhdr", "cut.raw", false}, TruncationCase{"cut.mha", "", false},
        TruncationCase{"cut_z.mha", "", true}, TruncationCase{"cut.mhd", "cut.raw", false},
        TruncationCase{"cut_z.mhd", "cut_z.zraw", true}, TruncationCase{"cut.tif", "", false},
        TruncationCase{"cut.mrc", "", false}, TruncationCase{"cut.vtk", "", false}),
    [](const auto& info) {
      std::string name = info.param.file;
      for (char& ch : name)
        if (!std::isalnum(static_cast<unsigned char>(ch)))
          ch = '_';
      return name;
    });

TEST(ReadErrors, GarbageAndUnknownFormats) {
  std::string garbage;
  for (int i = 0; i < 4096; ++i)
    garbage += static_cast<char>((i * 131 + 7) % 251);
  write_text(temp("garbage.nii"), garbage);
  expect_error([] { read_label_volume<3>(temp("garbage.nii")); }, "not a valid NIfTI file");
  for (const std::string ext :
       {"nii.gz", "hdr", "nrrd", "nhdr", "mha", "mhd", "mrc", "map", "tif", "tiff", "vtk"}) {
    const std::string f = temp("garbage." + ext);
    write_text(f, garbage);
    expect_error([&] { read_label_volume<3>(f); }, "garbage." + ext + "': ");
    expect_error([&] { image_dimension(f); }, "garbage." + ext + "': ");
  }
  write_text(temp("garbage.xyz"), garbage);
  expect_error([] { read_label_volume<3>(temp("garbage.xyz")); }, "unknown image format");
  write_text(temp("empty.nrrd"), "");
  expect_error([] { read_label_volume<3>(temp("empty.nrrd")); }, "file is empty");
}

TEST(ReadErrors, PixelTypesThatAreNoLabels) {
  using RGBImage = itk::Image<itk::RGBPixel<unsigned char>, 3>;
  write(make_image<RGBImage, 3>(grid3,
                                [](auto&) {
                                  itk::RGBPixel<unsigned char> c;
                                  c.Set(1, 2, 3);
                                  return c;
                                })
            .GetPointer(),
        temp("rgb.nii.gz"));
  expect_error([] { read_label_volume<3>(temp("rgb.nii.gz")); }, "RGB colour pixels");
  write(make_image<RGBImage, 3>(grid3, [](auto&) { return itk::RGBPixel<unsigned char>(); })
            .GetPointer(),
        temp("rgb.mha"));
  // MetaImage knows no colour, only three channels.
  expect_error([] { read_label_volume<3>(temp("rgb.mha")); }, "3-component pixels");

  using ComplexImage = itk::Image<std::complex<float>, 3>;
  write(make_image<ComplexImage, 3>(grid3, [](auto&) { return std::complex<float>(1, 2); })
            .GetPointer(),
        temp("complex.nii.gz"));
  expect_error([] { read_label_volume<3>(temp("complex.nii.gz")); }, "complex values");

  write_labels<float, 3>(temp("half_values.nii.gz"), grid3, [](auto& i) {
    return (i[0] == 1 && i[1] == 2 && i[2] == 3) ? 2.5f : 1.0f;
  });
  expect_error(
      [] { read_label_volume<3>(temp("half_values.nii.gz")); },
      "holds non-integer value 2.5 at voxel (1,2,3): not a label map; pass it as fractions");
  write_labels<double, 3>(temp("nan.nrrd"), grid3,
                          [](auto& i) { return i[2] == 1 ? std::nan("") : 0.0; });
  expect_error([] { read_label_volume<3>(temp("nan.nrrd")); },
               "non-integer value NaN at voxel (0,0,1)");
}

TEST(ReadErrors, BadHeaders) {
  // Written by hand: ITK's writers refuse these.
  write_text(temp("zero.mha"), "ObjectType = Image\nNDims = 3\nDimSize = 4 0 4\n"
                               "ElementType = MET_UCHAR\nElementDataFile = LOCAL\n");
  expect_error([] { read_label_volume<3>(temp("zero.mha")); }, "image is empty (size 4 x 0 x 4)");
  write_text(temp("huge.mhd"), "ObjectType = Image\nNDims = 3\nDimSize = 100000 100000 100000\n"
                               "ElementType = MET_UCHAR\nElementDataFile = huge.raw\n");
  expect_error([] { read_label_volume<3>(temp("huge.mhd")); }, "image is too large");
  write_text(temp("nodata.mhd"), "ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\n"
                                 "ElementType = MET_UCHAR\nElementDataFile = nodata.raw\n");
  expect_error([] { read_label_volume<3>(temp("nodata.mhd")); },
               "its data file 'nodata.raw' does not exist");
  write_text(temp("short.mhd"), "ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\n"
                                "ElementType = MET_UCHAR\nElementDataFile = short.raw\n");
  write_text(temp("short.raw"), std::string(20, '\1'));
  expect_error([] { read_label_volume<3>(temp("short.mhd")); }, "truncated or corrupt");
  write_text(temp("badtype.mha"), "ObjectType = Image\nNDims = 2\nDimSize = 2 2\n"
                                  "ElementType = MET_FOO\nElementDataFile = LOCAL\n1234");
  expect_error([] { read_label_volume<2>(temp("badtype.mha")); },
               "unsupported pixel component type");
  write_labels<std::uint8_t, 3>(temp("detached.nhdr"), grid3,
                                [](auto&) { return std::uint8_t(1); });
  fs::remove(temp("detached.raw"));
  expect_error([] { read_label_volume<3>(temp("detached.nhdr")); },
               "its data file 'detached.raw' does not exist");
  write_text(temp("oned.mha"), "ObjectType = Image\nNDims = 1\nDimSize = 4\n"
                               "ElementType = MET_UCHAR\nElementDataFile = LOCAL\n1234");
  expect_error([] { read_label_volume<3>(temp("oned.mha")); }, "1D image");
  expect_error([] { image_dimension(temp("oned.mha")); }, "1D image");
  write_text(temp("badspacing.mha"), "ObjectType = Image\nNDims = 2\nDimSize = 2 2\n"
                                     "ElementSpacing = 1 0\nElementType = MET_UCHAR\n"
                                     "ElementDataFile = LOCAL\n1234");
  expect_error([] { read_label_volume<2>(temp("badspacing.mha")); },
               "invalid voxel spacing 0 on axis 1");
}

} // namespace
} // namespace labelmesh
