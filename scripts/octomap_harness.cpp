// OctoMap reference harness for scripts/bench-vs-octomap.sh.
//
//   octomap_harness RES MINX MINY MINZ NX NY NZ VIS.npy PTS1.bin [PTS2.bin ...]
//
// Builds one octomap::OcTree(RES) with OctoMap's default sensor model (hit 0.7, miss 0.4,
// clamping 0.1192 / 0.971, occupancy threshold 0.5) and inserts every frame with
// insertPointCloud(cloud, origin, maxrange), timing each insert with std::chrono. maxrange is
// 2.0 m unless the environment variable OCTOMAP_MAXRANGE says otherwise.
//
// Each PTS file (written by `fusebot export-points`) is little-endian float32: the camera centre
// (x, y, z), then every valid pixel's world point (x, y, z), metres.
//
// Then it classifies every voxel of fusebot's grid (voxel (ix, iy, iz) has centre
// min + (i + 0.5) * RES): search() null -> 0 (unknown), isNodeOccupied -> 2 (occupied),
// else 1 (free); and compares with fusebot's map VIS.npy (uint8, shape (NX, NY, NZ), C order).
//
// Output: human-readable lines plus machine-readable "key value" lines prefixed with "@ ",
// parsed by the bench script. Environment: HARNESS_SHOW=N prints up to N disagreeing voxels
// (default 12).

#include <octomap/octomap.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace {

[[noreturn]] void die(const std::string& msg) {
  std::cerr << "octomap_harness: " << msg << std::endl;
  std::exit(1);
}

std::vector<char> read_all(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) die(path + ": cannot open");
  std::vector<char> buf((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  return buf;
}

double parse_double(const char* s, const char* what) {
  char* end = nullptr;
  double v = std::strtod(s, &end);
  if (end == s || *end != '\0' || !std::isfinite(v)) die(std::string("bad ") + what + ": " + s);
  return v;
}

long parse_long(const char* s, const char* what) {
  char* end = nullptr;
  long v = std::strtol(s, &end, 10);
  if (end == s || *end != '\0' || v <= 0) die(std::string("bad ") + what + ": " + s);
  return v;
}

// Reads a uint8 .npy (v1: u16 header length at bytes 8-9; v2/v3: u32 at bytes 8-11) and checks
// its dtype, order and shape.
std::vector<uint8_t> read_npy_u8(const std::string& path, long nx, long ny, long nz) {
  std::vector<char> b = read_all(path);
  if (b.size() < 10 || std::memcmp(b.data(), "\x93NUMPY", 6) != 0) die(path + ": not a .npy file");
  unsigned major = static_cast<unsigned char>(b[6]);
  size_t header_len, data_off;
  if (major == 1) {
    header_len = static_cast<unsigned char>(b[8]) | (static_cast<unsigned char>(b[9]) << 8);
    data_off = 10 + header_len;
  } else if (major == 2 || major == 3) {
    if (b.size() < 12) die(path + ": truncated header");
    header_len = 0;
    for (int i = 0; i < 4; ++i) header_len |= size_t(static_cast<unsigned char>(b[8 + i])) << (8 * i);
    data_off = 12 + header_len;
  } else {
    die(path + ": unsupported .npy version " + std::to_string(major));
  }
  if (data_off > b.size()) die(path + ": truncated header");
  std::string header(b.data() + (data_off - header_len), header_len);
  if (header.find("'|u1'") == std::string::npos && header.find("'u1'") == std::string::npos &&
      header.find("'<u1'") == std::string::npos)
    die(path + ": dtype is not uint8 (header " + header + ")");
  if (header.find("'fortran_order': False") == std::string::npos)
    die(path + ": not C order (header " + header + ")");
  std::ostringstream want;
  want << "(" << nx << ", " << ny << ", " << nz << ")";
  if (header.find(want.str()) == std::string::npos)
    die(path + ": shape is not " + want.str() + " (header " + header + ")");
  size_t n = size_t(nx) * ny * nz;
  if (b.size() - data_off != n)
    die(path + ": " + std::to_string(b.size() - data_off) + " data bytes, expected " + std::to_string(n));
  return std::vector<uint8_t>(b.begin() + data_off, b.end());
}

struct Frame {
  octomap::point3d origin;
  octomap::Pointcloud cloud;
};

Frame read_points(const std::string& path) {
  std::vector<char> b = read_all(path);
  if (b.size() < 12 || b.size() % 12 != 0)
    die(path + ": size " + std::to_string(b.size()) + " is not a positive multiple of 12 bytes");
  size_t n = b.size() / 4;
  std::vector<float> v(n);
  // The file is little-endian; so is every machine this runs on (checked below).
  std::memcpy(v.data(), b.data(), b.size());
  Frame f;
  f.origin = octomap::point3d(v[0], v[1], v[2]);
  f.cloud.reserve((n - 3) / 3);
  for (size_t i = 3; i + 2 < n; i += 3) f.cloud.push_back(v[i], v[i + 1], v[i + 2]);
  return f;
}

const char* kClass[3] = {"unknown", "free", "occupied"};

}  // namespace

int main(int argc, char** argv) {
  {
    uint16_t one = 1;
    uint8_t lo;
    std::memcpy(&lo, &one, 1);
    if (lo != 1) die("big-endian machines are not supported");
  }
  if (argc < 10) {
    std::cerr << "usage: " << argv[0]
              << " RES MINX MINY MINZ NX NY NZ VIS.npy PTS1.bin [PTS2.bin ...]" << std::endl;
    return 2;
  }
  const double res = parse_double(argv[1], "RES");
  const double mn[3] = {parse_double(argv[2], "MINX"), parse_double(argv[3], "MINY"),
                        parse_double(argv[4], "MINZ")};
  const long nx = parse_long(argv[5], "NX"), ny = parse_long(argv[6], "NY"),
             nz = parse_long(argv[7], "NZ");
  const std::string vis_path = argv[8];
  double maxrange = 2.0;
  if (const char* e = std::getenv("OCTOMAP_MAXRANGE")) maxrange = parse_double(e, "OCTOMAP_MAXRANGE");
  long show = 12;
  if (const char* e = std::getenv("HARNESS_SHOW")) show = std::strtol(e, nullptr, 10);

  // OctoMap's key grid has voxel faces at integer multiples of RES; ours must coincide.
  for (int a = 0; a < 3; ++a) {
    double k = mn[a] / res;
    if (std::fabs(k - std::round(k)) > 1e-6)
      std::cerr << "octomap_harness: warning: min[" << a << "] = " << mn[a]
                << " is not a multiple of RES; voxels do not coincide with OctoMap's" << std::endl;
  }

  std::vector<uint8_t> ours = read_npy_u8(vis_path, nx, ny, nz);

  octomap::OcTree tree(res);  // default parameters
  std::cout << "octomap: resolution " << tree.getResolution()
            << " m, prob hit " << tree.getProbHit() << ", miss " << tree.getProbMiss()
            << ", clamping " << tree.getClampingThresMin() << "/" << tree.getClampingThresMax()
            << ", threshold " << tree.getOccupancyThres() << ", maxrange " << maxrange << " m"
            << std::endl;

  double total_ms = 0.0;
  size_t total_points = 0;
  int frames = 0;
  for (int i = 9; i < argc; ++i) {
    Frame f = read_points(argv[i]);
    auto t0 = std::chrono::steady_clock::now();
    tree.insertPointCloud(f.cloud, f.origin, maxrange);
    auto t1 = std::chrono::steady_clock::now();
    double ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
    total_ms += ms;
    total_points += f.cloud.size();
    ++frames;
    std::cout << "  frame " << (i - 9) << ": " << f.cloud.size() << " points from ("
              << f.origin.x() << ", " << f.origin.y() << ", " << f.origin.z() << "), insert "
              << ms << " ms" << std::endl;
  }
  std::printf("octomap insert: %d frames, %zu points, total %.1f ms, per frame %.1f ms; %zu tree nodes\n",
              frames, total_points, total_ms, total_ms / frames, tree.size());

  // Classify our grid's voxels and compare.
  long long conf[3][3] = {{0}};
  long long n_all = 0, agree_all = 0, n_z = 0, agree_z = 0, bad_ours = 0;
  std::map<long, std::array<long long, 2>> by_iz;  // iz -> (voxels, disagreements)
  long shown = 0;
  // Per (ours, octomap) class pair: the index bounding box of its disagreeing voxels.
  long bb[3][3][6];
  for (auto& r : bb)
    for (auto& c : r) {
      c[0] = c[2] = c[4] = 1L << 40;
      c[1] = c[3] = c[5] = -1;
    }
  for (long ix = 0; ix < nx; ++ix) {
    for (long iy = 0; iy < ny; ++iy) {
      for (long iz = 0; iz < nz; ++iz) {
        const double c[3] = {mn[0] + (ix + 0.5) * res, mn[1] + (iy + 0.5) * res,
                             mn[2] + (iz + 0.5) * res};
        const octomap::OcTreeNode* node = tree.search(c[0], c[1], c[2]);
        int om = node == nullptr ? 0 : (tree.isNodeOccupied(node) ? 2 : 1);
        int us = ours[size_t((ix * ny + iy) * nz + iz)];
        if (us > 2) {
          ++bad_ours;
          continue;
        }
        ++conf[us][om];
        ++n_all;
        bool ok = us == om;
        agree_all += ok;
        if (c[2] >= 0.0) {
          ++n_z;
          agree_z += ok;
        }
        auto& layer = by_iz[iz];
        ++layer[0];
        layer[1] += !ok;
        if (!ok) {
          long* b = bb[us][om];
          const long i3[3] = {ix, iy, iz};
          for (int a = 0; a < 3; ++a) {
            b[2 * a] = std::min(b[2 * a], i3[a]);
            b[2 * a + 1] = std::max(b[2 * a + 1], i3[a]);
          }
        }
        if (!ok && shown < show) {
          ++shown;
          std::printf("  disagree (%ld, %ld, %ld) centre (%.4f, %.4f, %.4f): ours %s, octomap %s",
                      ix, iy, iz, c[0], c[1], c[2], kClass[us], kClass[om]);
          if (node) std::printf(" (log-odds %.4f)", node->getLogOdds());
          std::printf("\n");
        }
      }
    }
  }
  if (bad_ours) die(vis_path + ": " + std::to_string(bad_ours) + " voxels with a class other than 0/1/2");

  std::printf("voxels: %lld\n", n_all);
  std::printf("confusion (rows ours, columns octomap):\n");
  std::printf("  %-10s %10s %10s %10s\n", "", "unknown", "free", "occupied");
  for (int r = 0; r < 3; ++r)
    std::printf("  %-10s %10lld %10lld %10lld\n", kClass[r], conf[r][0], conf[r][1], conf[r][2]);
  const double agree = n_all ? double(agree_all) / n_all : 0.0;
  const double agree_zf = n_z ? double(agree_z) / n_z : 0.0;
  std::printf("agreement: %.5f%% overall (%lld of %lld), %.5f%% with centre z >= 0 (%lld of %lld)\n",
              100.0 * agree, agree_all, n_all, 100.0 * agree_zf, agree_z, n_z);
  if (agree_all != n_all) {
    std::printf("disagreements by z layer (iz: voxels, disagreeing):");
    for (auto& kv : by_iz)
      if (kv.second[1]) std::printf(" %ld: %lld/%lld;", kv.first, kv.second[1], kv.second[0]);
    std::printf("\n");
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        if (r == c || conf[r][c] == 0) continue;
        const long* b = bb[r][c];
        std::printf("  ours %s / octomap %s: %lld voxels in ix %ld..%ld, iy %ld..%ld, iz %ld..%ld"
                    " (faces x %.4f..%.4f, y %.4f..%.4f, z %.4f..%.4f m)\n",
                    kClass[r], kClass[c], conf[r][c], b[0], b[1], b[2], b[3], b[4], b[5],
                    mn[0] + b[0] * res, mn[0] + (b[1] + 1) * res, mn[1] + b[2] * res,
                    mn[1] + (b[3] + 1) * res, mn[2] + b[4] * res, mn[2] + (b[5] + 1) * res);
      }
  }

  std::printf("@ frames %d\n", frames);
  std::printf("@ points %zu\n", total_points);
  std::printf("@ insert_total_ms %.3f\n", total_ms);
  std::printf("@ insert_mean_ms %.3f\n", total_ms / frames);
  std::printf("@ voxels %lld\n", n_all);
  std::printf("@ agreement %.7f\n", agree);
  std::printf("@ agreement_z_ge_0 %.7f\n", agree_zf);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) std::printf("@ conf_%d_%d %lld\n", r, c, conf[r][c]);
  return 0;
}
