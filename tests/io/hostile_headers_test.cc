// Headers ITK 5.2 cannot be trusted with (issue 19): NIfTI is read and its geometry computed by
// labelmesh itself, which must agree with ITK wherever ITK is right, read the micrometre voxels
// ITK refuses, and refuse every field ITK crashes on, hangs on or silently misreads. MRC, NRRD
// and MetaImage headers are checked before ITK sees them.
#include "mesher/volume/read_label_volume.h"
#include "mesher/volume/read_nifti_header.h"
#include "tests/io/expect_error.h"

// System Eigen in full before ITK, whose bundled Eigen 3.3 shares its include guards.
#include <Eigen/Dense>

#include <itkNiftiImageIO.h>
#include <itk_zlib.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>

#include <sys/resource.h>
#include <unistd.h>

namespace labelmesh {
namespace {

namespace fs = std::filesystem;

fs::path scratch() {
  static const fs::path dir = [] {
    fs::path p = fs::temp_directory_path() / ("labelmesh_hostile_" + std::to_string(::getpid()));
    fs::create_directories(p);
    return p;
  }();
  return dir;
}
struct RemoveScratch : ::testing::Environment {
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(scratch(), ec);
  }
};
const auto* const remove_scratch = ::testing::AddGlobalTestEnvironment(new RemoveScratch);

std::string temp(const std::string& name) {
  return (scratch() / name).string();
}

using test::expect_error;

// A NIfTI-1 single-file header with every field labelmesh reads, little endian, uint8 voxels.
struct Nifti1 {
  unsigned char h[352] = {};
  std::vector<unsigned char> voxels;

  template <typename T>
  void set(std::size_t at, T value) {
    std::memcpy(h + at, &value, sizeof(T));
  }

  Nifti1(int nx, int ny, int nz, double spacing = 1.0) {
    set<std::int32_t>(0, 348);
    const std::int16_t dims[8] = {3, std::int16_t(nx), std::int16_t(ny), std::int16_t(nz), 1, 1, 1,
                                  1};
    std::memcpy(h + 40, dims, sizeof(dims));
    set<std::int16_t>(70, 2); // uint8
    set<std::int16_t>(72, 8);
    for (int i = 0; i < 8; ++i)
      set<float>(76 + 4 * i, i == 0 ? 1.0f : float(spacing));
    set<float>(108, 352);
    set<float>(112, 1);
    std::memcpy(h + 344, "n+1\0", 4);
    voxels.resize(std::size_t(nx) * ny * nz);
    // Two labels touching: x below the middle is 1, above it 2.
    for (std::size_t p = 0; p < voxels.size(); ++p)
      voxels[p] = (p % nx) < std::size_t(nx) / 2 ? 1 : 2;
  }

  void qform(int code, double b, double c, double d, Eigen::Vector3d offset, double qfac = 1) {
    set<std::int16_t>(252, std::int16_t(code));
    set<float>(256, float(b));
    set<float>(260, float(c));
    set<float>(264, float(d));
    for (int i = 0; i < 3; ++i)
      set<float>(268 + 4 * i, float(offset[i]));
    set<float>(76, float(qfac));
  }

  // The 3 x 4 affine, rows srow_x, srow_y, srow_z.
  void sform(int code, const Eigen::Matrix<double, 3, 4>& m) {
    set<std::int16_t>(254, std::int16_t(code));
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c)
        set<float>(280 + 16 * r + 4 * c, float(m(r, c)));
  }

  std::string write(const std::string& name) const {
    const std::string path = temp(name);
    std::string bytes(reinterpret_cast<const char*>(h), sizeof(h));
    bytes.append(voxels.begin(), voxels.end());
    if (name.size() > 3 && name.compare(name.size() - 3, 3, ".gz") == 0) {
      gzFile gz = gzopen(path.c_str(), "wb");
      gzwrite(gz, bytes.data(), unsigned(bytes.size()));
      gzclose(gz);
    } else {
      std::ofstream(path, std::ios::binary) << bytes;
    }
    return path;
  }
};

Eigen::Matrix3d rotation(double angle_z, double angle_x) {
  return (Eigen::AngleAxisd(angle_z, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(angle_x, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Matrix<double, 3, 4> affine(const Eigen::Matrix3d& r, const Eigen::Vector3d& spacing,
                                   const Eigen::Vector3d& offset) {
  Eigen::Matrix<double, 3, 4> m;
  m.leftCols<3>() = r * spacing.asDiagonal();
  m.col(3) = offset;
  return m;
}

// What ITK's own NIfTI reader says of a header it can read.
struct ItkGeometry {
  Eigen::Vector3d spacing, origin;
  Eigen::Matrix3d direction;
};
ItkGeometry itk_geometry(const std::string& file) {
  auto io = itk::NiftiImageIO::New();
  io->SetFileName(file);
  io->ReadImageInformation();
  ItkGeometry g;
  for (int d = 0; d < 3; ++d) {
    g.spacing[d] = io->GetSpacing(d);
    g.origin[d] = io->GetOrigin(d);
    const std::vector<double> column = io->GetDirection(d);
    for (int e = 0; e < 3; ++e)
      g.direction(e, d) = column[e];
  }
  return g;
}

void expect_same_geometry(const std::string& file) {
  SCOPED_TRACE(file);
  const ItkGeometry itk = itk_geometry(file);
  const LabelVolume<3> v = read_label_volume<3>(file);
  for (int d = 0; d < 3; ++d) {
    EXPECT_NEAR(v.spacing[d], itk.spacing[d], 1e-6 * itk.spacing[d]);
    EXPECT_NEAR(v.origin[d], itk.origin[d], 1e-4);
  }
  EXPECT_LT((v.direction - itk.direction).cwiseAbs().maxCoeff(), 1e-5) << "labelmesh\n"
                                                                       << v.direction << "\nITK\n"
                                                                       << itk.direction;
}

// ---------------------------------------------------------------------------------------------
// Geometry: as ITK wherever ITK reads the header.

TEST(NiftiGeometry, AgreesWithItkOnOrdinaryHeaders) {
  const Eigen::Vector3d spacing(0.8, 1.0, 1.5), offset(-90.5, 102.25, -72);
  {
    Nifti1 n(10, 8, 6, 1.0); // no orientation at all
    expect_same_geometry(n.write("codes_zero.nii"));
  }
  {
    Nifti1 n(10, 8, 6);
    for (int d = 0; d < 3; ++d)
      n.set<float>(80 + 4 * d, float(spacing[d]));
    n.qform(1, 0.1, -0.2, 0.3, offset); // an oblique qform
    expect_same_geometry(n.write("qform.nii"));
    n.qform(1, 0.1, -0.2, 0.3, offset, -1); // qfac -1: a left-handed frame
    expect_same_geometry(n.write("qform_qfac.nii.gz"));
  }
  {
    Nifti1 n(10, 8, 6);
    for (int d = 0; d < 3; ++d)
      n.set<float>(80 + 4 * d, float(spacing[d]));
    n.sform(1, affine(rotation(0.4, -0.3), spacing, offset)); // an oblique sform alone
    expect_same_geometry(n.write("sform.nii"));
    n.qform(1, 0, 0, 0, Eigen::Vector3d(1, 2, 3)); // and a different qform: sform code 1 wins
    expect_same_geometry(n.write("sform_and_qform.nii"));
    n.sform(2, affine(rotation(0.4, -0.3), spacing, offset)); // code 2 and different: the qform
    expect_same_geometry(n.write("sform2_and_qform.nii"));
  }
  {
    Nifti1 n(10, 8, 6);
    n.sform(4, affine(Eigen::Vector3d(-1, 1, 1).asDiagonal(), Eigen::Vector3d(1, 1, 1), offset));
    expect_same_geometry(n.write("sform_mni.nii"));
  }
}

// The bundled maps: the same frame as ITK (Brodmann: sform and qform; MNI152: FSL's).
TEST(NiftiGeometry, AgreesWithItkOnTheBundledMaps) {
  const std::string data = LABELMESH_DATA_DIR;
  expect_same_geometry(data + "/brodmann/brodmann.nii.gz");
  expect_same_geometry(data + "/mni152_pveseg/mni152_pveseg.nii.gz");
}

// ITK refuses these ("ITK only supports orthonormal direction cosines"); their voxels are
// micrometres or a 64th of the unit cube, and they must read as any other.
TEST(NiftiGeometry, SmallVoxelsReadExactly) {
  for (const double h : {1.0 / 64, 0.01, 0.002}) {
    SCOPED_TRACE(h);
    Nifti1 n(16, 12, 8, h);
    const Eigen::Vector3d spacing(h, h, h), offset(-0.5 + h / 2, -0.5 + h / 2, 0.25);
    const Eigen::Matrix3d r = rotation(0.25, 0.0);
    n.sform(1, affine(r, spacing, offset));
    n.qform(1, 0, 0, std::sin(0.125), offset);
    const LabelVolume<3> v = read_label_volume<3>(n.write("small.nii.gz"));
    for (int d = 0; d < 3; ++d)
      EXPECT_NEAR(v.spacing[d], h, 1e-6 * h);
    const Eigen::Matrix3d lps = Eigen::Vector3d(-1, -1, 1).asDiagonal() * r;
    EXPECT_LT((v.direction - lps).cwiseAbs().maxCoeff(), 1e-6);
    // The last voxel where the sform puts it (in LPS).
    const Point<3> last = v.to_world(Point<3>(15, 11, 7));
    const Eigen::Vector3d expected =
        Eigen::Vector3d(-1, -1, 1).asDiagonal() *
        (r * (spacing.asDiagonal() * Eigen::Vector3d(15, 11, 7)) + offset);
    EXPECT_LT((last - expected).norm(), 1e-6);
    EXPECT_EQ(v.labels[15], 2);
    EXPECT_EQ(v.labels[0], 1);
  }
}

// A 64^3 map of the unit cube, the way image tools write it (both forms set, float precision).
TEST(NiftiGeometry, UnitCubeAt64) {
  Nifti1 n(64, 64, 64, 1.0 / 64);
  const Eigen::Vector3d spacing = Eigen::Vector3d::Constant(1.0 / 64);
  const Eigen::Vector3d offset = Eigen::Vector3d::Constant(0.5 / 64);
  n.sform(1, affine(Eigen::Matrix3d::Identity(), spacing, offset));
  n.qform(1, 0, 0, 0, offset);
  const LabelVolume<3> v = read_label_volume<3>(n.write("unit_cube.nii"));
  EXPECT_EQ(v.size, (std::array<std::size_t, 3>{64, 64, 64}));
  EXPECT_NEAR(v.spacing[0], 1.0 / 64, 1e-9);
  EXPECT_NEAR(v.origin[2], 0.5 / 64, 1e-7);
  EXPECT_NEAR(v.origin[0], -0.5 / 64, 1e-7); // RAS to LPS
}

// ---------------------------------------------------------------------------------------------
// Hostile NIfTI headers: one clear line each, nothing ITK would crash or hang on.

TEST(NiftiHostile, NonFiniteAndHugeOrientation) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const double bad : {nan, inf, 1.7e38}) {
    SCOPED_TRACE(bad);
    Nifti1 n(8, 8, 8);
    Eigen::Matrix<double, 3, 4> m =
        affine(Eigen::Matrix3d::Identity(), Eigen::Vector3d::Ones(), Eigen::Vector3d::Zero());
    m(1, 2) = bad;
    n.sform(1, m);
    expect_error([&] { read_label_volume<3>(n.write("bad_sform.nii")); }, "srow_y[2]");
    Nifti1 q(8, 8, 8);
    q.qform(1, bad, 0, 0, Eigen::Vector3d::Zero());
    expect_error([&] { read_label_volume<3>(q.write("bad_quatern.nii")); }, "quatern_b");
    Nifti1 o(8, 8, 8);
    o.qform(1, 0, 0, 0, Eigen::Vector3d(0, bad, 0));
    expect_error([&] { read_label_volume<3>(o.write("bad_qoffset.nii")); }, "qoffset_y");
    Nifti1 p(8, 8, 8);
    p.set<float>(84, float(bad));
    expect_error([&] { read_label_volume<3>(p.write("bad_pixdim.nii")); }, "pixdim[2]");
  }
  // An unused form may hold anything: its code says it is not there.
  Nifti1 n(8, 8, 8);
  Eigen::Matrix<double, 3, 4> m = Eigen::Matrix<double, 3, 4>::Constant(nan);
  n.sform(0, m);
  EXPECT_NO_THROW(read_label_volume<3>(n.write("unused_sform.nii")));
}

TEST(NiftiHostile, VoxelOffsetAndMagic) {
  for (const float offset :
       {0.0f, -352.0f, 348.0f, std::numeric_limits<float>::quiet_NaN(), 352.5f}) {
    SCOPED_TRACE(offset);
    Nifti1 n(8, 8, 8);
    n.set<float>(108, offset);
    expect_error([&] { read_label_volume<3>(n.write("bad_offset.nii")); }, "vox_offset");
  }
  Nifti1 n(8, 8, 8);
  std::memcpy(n.h + 344, "xyz\0", 4);
  expect_error([&] { read_label_volume<3>(n.write("bad_magic.nii")); }, "magic");
  std::memcpy(n.h + 344, "ni1\0", 4); // a pair's magic in a single file
  expect_error([&] { read_label_volume<3>(n.write("pair_magic.nii")); }, "magic");
}

TEST(NiftiHostile, TypesSizesAndTruncation) {
  {
    Nifti1 n(8, 8, 8);
    n.set<std::int16_t>(72, 16); // bitpix of another type
    expect_error([&] { read_label_volume<3>(n.write("bitpix.nii")); }, "bitpix");
    n.set<std::int16_t>(70, 1536); // float128
    n.set<std::int16_t>(72, 128);
    expect_error([&] { read_label_volume<3>(n.write("float128.nii")); }, "datatype");
  }
  for (const std::int16_t dim0 : {0, -1, 8}) {
    Nifti1 n(8, 8, 8);
    n.set<std::int16_t>(40, dim0);
    expect_error([&] { read_label_volume<3>(n.write("dim0.nii")); }, "dim[0]");
  }
  {
    Nifti1 n(8, 8, 8);
    n.set<std::int16_t>(44, -3);
    expect_error([&] { read_label_volume<3>(n.write("negative_extent.nii")); }, "empty");
  }
  // A 4 KB file that claims 1200^3 int32 (6.9 GB): refused before anything is allocated.
  for (const std::string name : {"claims.nii", "claims.nii.gz"}) {
    Nifti1 n(8, 8, 8);
    const std::int16_t dims[4] = {3, 1200, 1200, 1200};
    std::memcpy(n.h + 40, dims, sizeof(dims));
    n.set<std::int16_t>(70, 8);
    n.set<std::int16_t>(72, 32);
    n.voxels.resize(3700);
    rusage before{};
    getrusage(RUSAGE_SELF, &before);
    expect_error([&] { read_label_volume<3>(n.write(name)); }, "truncated");
    rusage after{};
    getrusage(RUSAGE_SELF, &after);
    EXPECT_LT(after.ru_maxrss - before.ru_maxrss, 200 * 1024) << "KiB more peak memory";
  }
  // Cut voxels, cut gzip stream.
  Nifti1 n(16, 16, 16);
  const std::string whole = n.write("whole.nii.gz");
  std::string bytes;
  {
    std::ifstream in(whole, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  std::ofstream(temp("cut.nii.gz"), std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  expect_error([&] { read_label_volume<3>(temp("cut.nii.gz")); }, "truncated");
  n.voxels.resize(100);
  expect_error([&] { read_label_volume<3>(n.write("short.nii")); }, "truncated");
}

TEST(NiftiHostile, ScalingIsApplied) {
  Nifti1 n(8, 8, 8);
  n.set<float>(112, 2.0f);
  n.set<float>(116, 3.0f);
  const LabelVolume<3> v = read_label_volume<3>(n.write("scaled.nii"));
  EXPECT_EQ(v.labels[0], 5); // 2 * 1 + 3
  EXPECT_EQ(v.labels[7], 7); // 2 * 2 + 3
  n.set<float>(112, 0.5f);
  n.set<float>(116, 0.0f);
  expect_error([&] { read_label_volume<3>(n.write("half.nii")); }, "non-integer");
}

// ---------------------------------------------------------------------------------------------
// Other formats: the fields ITK crashes on or silently replaces.

// An MRC/CCP4 header (1024 bytes, little endian, mode 0 = int8) and its voxels.
std::string write_mrc(const std::string& name, std::int32_t nsymbt, float cell_x,
                      std::int32_t mx = 8) {
  unsigned char h[1024] = {};
  const std::int32_t n[3] = {8, 8, 8};
  std::memcpy(h, n, 12);
  const std::int32_t m[3] = {mx, 8, 8};
  std::memcpy(h + 28, m, 12);
  const float cell[3] = {cell_x, 8, 8};
  std::memcpy(h + 40, cell, 12);
  const float angles[3] = {90, 90, 90};
  std::memcpy(h + 52, angles, 12);
  const std::int32_t axes[3] = {1, 2, 3};
  std::memcpy(h + 64, axes, 12);
  std::memcpy(h + 92, &nsymbt, 4);
  std::memcpy(h + 208, "MAP ", 4);
  h[212] = 0x44;
  h[213] = 0x41;
  std::string bytes(reinterpret_cast<const char*>(h), sizeof(h));
  bytes += std::string(512, '\1');
  const std::string path = temp(name);
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

TEST(HeaderChecks, Mrc) {
  EXPECT_NO_THROW(read_label_volume<3>(write_mrc("good.mrc", 0, 8)));
  expect_error([] { read_label_volume<3>(write_mrc("nsymbt.mrc", -4, 8)); }, "NSYMBT");
  expect_error([] { read_label_volume<3>(write_mrc("nsymbt_huge.mrc", 1 << 30, 8)); }, "NSYMBT");
  // ITK reads MRC whatever the name: the check goes by content.
  expect_error([] { read_label_volume<3>(write_mrc("looks_like.vtu", -4, 8)); }, "NSYMBT");
  expect_error([] { read_label_volume<3>(write_mrc("zero_cell.mrc", 0, 0)); }, "spacing");
  expect_error([] { read_label_volume<3>(write_mrc("zero_grid.mrc", 0, 8, 0)); }, "spacing");
  ReadOptions override;
  override.spacing = std::vector<double>{1, 1, 1};
  EXPECT_NO_THROW(read_label_volume<3>(write_mrc("zero_cell2.mrc", 0, 0), override));
}

std::string write_nrrd(const std::string& name, const std::string& fields) {
  std::string text = "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: raw\n" + fields +
                     "\n" + std::string(64, '\1');
  const std::string path = temp(name);
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

TEST(HeaderChecks, NrrdAndMetaImage) {
  EXPECT_NO_THROW(read_label_volume<3>(write_nrrd("good.nrrd", "spacings: 1 2 3\n")));
  expect_error([] { read_label_volume<3>(write_nrrd("nan.nrrd", "spacings: nan 1 1\n")); },
               "spacing");
  expect_error(
      [] {
        read_label_volume<3>(write_nrrd(
            "dirs.nrrd",
            "space: left-posterior-superior\nspace directions: (1,0,0) (0,inf,0) (0,0,1)\n"));
      },
      "space direction");
  expect_error(
      [] {
        read_label_volume<3>(write_nrrd("origin.nrrd",
                                        "space: left-posterior-superior\nspace directions: "
                                        "(1,0,0) (0,1,0) (0,0,1)\nspace origin: (0,nan,0)\n"));
      },
      "origin");
  ReadOptions override;
  override.spacing = std::vector<double>{1, 1, 1};
  EXPECT_NO_THROW(read_label_volume<3>(write_nrrd("nan2.nrrd", "spacings: nan 1 1\n"), override));

  const auto meta = [](const std::string& name, const std::string& fields) {
    const std::string path = temp(name);
    std::ofstream(path, std::ios::binary)
        << "ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\nElementType = MET_UCHAR\n"
        << fields << "ElementDataFile = LOCAL\n"
        << std::string(64, '\1');
    return path;
  };
  EXPECT_NO_THROW(read_label_volume<3>(meta("good.mha", "ElementSpacing = 1 1 1\n")));
  expect_error([&] { read_label_volume<3>(meta("nan.mha", "ElementSpacing = 1 nan 1\n")); },
               "spacing");
  expect_error([&] { read_label_volume<3>(meta("origin.mha", "Offset = 0 0 inf\n")); }, "Offset");
}

// Reading is refused before the voxels are allocated when they cannot fit (the limit stands in
// for a smaller machine).
TEST(HeaderChecks, ReadingThatCannotFitIsRefused) {
  Nifti1 n(64, 64, 64);
  const std::string file = n.write("fits.nii");
  ::setenv("LABELMESH_MEMORY_LIMIT", "1K", 1); // below what this process already holds
  expect_error([&] { read_label_volume<3>(file); }, "reading '" + file + "' needs about");
  ::unsetenv("LABELMESH_MEMORY_LIMIT");
  EXPECT_NO_THROW(read_label_volume<3>(file));
}

TEST(HeaderChecks, AbsurdSpacingOverride) {
  Nifti1 n(8, 8, 8);
  ReadOptions override;
  override.spacing = std::vector<double>{1e300, 1, 1};
  expect_error([&] { read_label_volume<3>(n.write("absurd.nii"), override); }, "voxel size");
  override.spacing = std::vector<double>{1e-300, 1, 1};
  expect_error([&] { read_label_volume<3>(n.write("absurd.nii"), override); }, "voxel size");
}

} // namespace
} // namespace labelmesh
