// Hard label maps unlike the bundled ones, for tests/benchmarks/unseen_maps.sh: a Voronoi atlas
// of 400 labels, two families of thin layers crossing, thousands of small islands, and seven
// sectors cut by three slabs (seven labels along lines, fourteen at points), each in a ball, as
// uint16 NIfTI-1 files with 1 mm voxels. Standalone (no labelmesh, no ITK):
//
//   c++ -O2 -std=c++17 hard_label_maps.cc -o hard_label_maps && ./hard_label_maps 96 OUT_DIR
//
// For the speed and memory benchmarks (speed_memory.sh, run_benchmarks.sh) it also writes the
// nested spheres of the convergence studies at any size, OUT_DIR/spheres_N.nii (label 2 inside
// radius 0.25 of the box, 1 inside 0.4, 0 outside):
//
//   ./hard_label_maps spheres N OUT_DIR
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

static void write_nifti(const std::string& path, int n, const std::vector<uint16_t>& v) {
  unsigned char h[352] = {};
  auto i32 = [&](int o, int32_t x) { std::memcpy(h + o, &x, 4); };
  auto i16 = [&](int o, int16_t x) { std::memcpy(h + o, &x, 2); };
  auto f32 = [&](int o, float x) { std::memcpy(h + o, &x, 4); };
  i32(0, 348);
  int16_t dims[8] = {3, (int16_t)n, (int16_t)n, (int16_t)n, 1, 1, 1, 1};
  std::memcpy(h + 40, dims, 16);
  i16(70, 512); i16(72, 16);
  for (int k = 0; k < 8; ++k) f32(76 + 4 * k, 1);
  f32(108, 352); f32(112, 1);
  h[123] = 10;
  i16(252, 0); i16(254, 1);
  float s[12] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
  std::memcpy(h + 280, s, 48);
  std::memcpy(h + 344, "n+1\0", 4);
  FILE* f = std::fopen(path.c_str(), "wb");
  std::fwrite(h, 1, 352, f);
  std::fwrite(v.data(), 2, v.size(), f);
  std::fclose(f);
}

static int write_spheres(const int n, const std::string& dir) {
  std::vector<uint16_t> v(std::size_t(n) * n * n);
  std::size_t i = 0;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int x = 0; x < n; ++x) {
        const double a = (x + 0.5) / n - 0.5, b = (j + 0.5) / n - 0.5, c = (k + 0.5) / n - 0.5;
        const double r2 = a * a + b * b + c * c;
        v[i++] = r2 < 0.0625 ? 2 : r2 < 0.16 ? 1 : 0;
      }
  write_nifti(dir + "/spheres_" + std::to_string(n) + ".nii", n, v);
  return 0;
}

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "spheres")
    return write_spheres(argc > 2 ? std::atoi(argv[2]) : 128, argc > 3 ? argv[3] : ".");
  const int n = argc > 1 ? std::atoi(argv[1]) : 96;
  const std::string dir = argc > 2 ? argv[2] : ".";
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(0, 1);
  auto idx = [&](int i, int j, int k) { return (std::size_t(k) * n + j) * n + i; };
  auto radius = [&](int i, int j, int k) {
    return std::sqrt(std::pow(i - n / 2.0, 2) + std::pow(j - n / 2.0, 2) + std::pow(k - n / 2.0, 2));
  };
  std::vector<uint16_t> v(std::size_t(n) * n * n);
  // 1. Voronoi atlas of 400 labels in a ball.
  {
    std::vector<std::array<double, 3>> seeds(400);
    for (auto& s : seeds) s = {U(rng) * n, U(rng) * n, U(rng) * n};
    for (int k = 0; k < n; ++k) for (int j = 0; j < n; ++j) for (int i = 0; i < n; ++i) {
      double best = 1e30; int lab = 0;
      for (std::size_t s = 0; s < seeds.size(); ++s) {
        const double d = std::pow(i - seeds[s][0], 2) + std::pow(j - seeds[s][1], 2) + std::pow(k - seeds[s][2], 2);
        if (d < best) { best = d; lab = int(s) + 1; }
      }
      v[idx(i, j, k)] = radius(i, j, k) > 0.45 * n ? 0 : lab;
    }
    write_nifti(dir + "/voronoi400.nii", n, v);
  }
  // 2. Thin sheets: two families of tilted layers (1.5 and 2 voxels thick) crossing.
  for (int k = 0; k < n; ++k) for (int j = 0; j < n; ++j) for (int i = 0; i < n; ++i) {
    const double a = (0.8 * i + 0.6 * k) / 1.5, b = (0.6 * j - 0.8 * k + 0.3 * i) / 2.0;
    const int la = ((int(std::floor(a)) % 4) + 4) % 4, lb = ((int(std::floor(b)) % 3) + 3) % 3;
    v[idx(i, j, k)] = radius(i, j, k) > 0.45 * n ? 0 : 1 + la + 4 * lb;
  }
  write_nifti(dir + "/sheets.nii", n, v);
  // 3. Islands of 1 to 8 voxels of 5 labels in a ball of label 1.
  for (int k = 0; k < n; ++k) for (int j = 0; j < n; ++j) for (int i = 0; i < n; ++i)
    v[idx(i, j, k)] = radius(i, j, k) > 0.45 * n ? 0 : 1;
  for (int m = 0; m < 4000; ++m) {
    const int c[3] = {4 + int(U(rng) * (n - 8)), 4 + int(U(rng) * (n - 8)), 4 + int(U(rng) * (n - 8))};
    const int s[3] = {1 + int(U(rng) * 2), 1 + int(U(rng) * 2), 1 + int(U(rng) * 2)};
    if (radius(c[0], c[1], c[2]) > 0.42 * n) continue;
    const int l = 2 + int(U(rng) * 5);
    for (int k = c[2]; k < c[2] + s[2]; ++k) for (int j = c[1]; j < c[1] + s[1]; ++j)
      for (int i = c[0]; i < c[0] + s[0]; ++i) v[idx(i, j, k)] = l;
  }
  write_nifti(dir + "/islands.nii", n, v);
  // 4. Junctions: 7 sectors around a tilted axis, cut by tilted slabs: 7 labels along lines,
  // 14 at points.
  for (int k = 0; k < n; ++k) for (int j = 0; j < n; ++j) for (int i = 0; i < n; ++i) {
    const double th = std::atan2(j - n / 2.0 + 0.3 * (k - n / 2.0), i - n / 2.0 + 0.2 * (k - n / 2.0));
    const int sector = int(std::floor((th + M_PI) / (2 * M_PI) * 7)) % 7;
    const int slab = ((int(std::floor((k + 0.3 * i) / (n / 3.0))) % 3) + 3) % 3;
    v[idx(i, j, k)] = radius(i, j, k) > 0.45 * n ? 0 : 1 + sector + 7 * slab;
  }
  write_nifti(dir + "/junctions.nii", n, v);
  std::printf("written %d^3 maps to %s\n", n, dir.c_str());
}
