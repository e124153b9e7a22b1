// make_assets: regenerates every file in assets/ (docs/scene-format.md "Assets").
//
//   <build>/make_assets [--out DIR]      (default DIR: <source>/assets)
//
// Deterministic: no clock, no global RNG; every pseudo-random value comes from a
// hash of (purpose, coordinates) through cpsim::Mix64, so the same binary writes
// the same bytes. Outputs:
//   shoe.obj    parametric shoe (groups sole, heel, upper, toe), metres, +y up,
//               +z toward the toe, with per-vertex normals and uvs;
//   wood.png    256x256 tileable wood grain (sRGB);
//   fabric.png  256x256 tileable woven fabric (sRGB);
//   label.png   512x256 label art: bands, a logo disc, pseudo-text, a barcode (sRGB);
//   sky.exr     512x256 equirectangular sky (linear, half): zenith-to-horizon
//               gradient, a sun disc with a glow, a darker ground below the horizon;
//   studio.exr  256x128 equirectangular studio: grey walls, two soft boxes, a floor.
// Equirectangular convention (the renderer's, scene_instance.h): +y up,
// u = atan2(x, -z) / (2 pi) + 1/2, v = (pi/2 - elevation) / pi, row 0 at the zenith.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <Imath/half.h>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>

#include "pipeline/core/random.h"
#include "pipeline/core/types.h"

namespace {

using cpsim::Vec3;
constexpr double kPi = std::numbers::pi;

// ---------- deterministic noise ----------

double Hash01(std::uint64_t purpose, long long x, long long y) {
  const std::uint64_t h =
      cpsim::Mix64(purpose ^ cpsim::Mix64(static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ULL ^
                                          cpsim::Mix64(static_cast<std::uint64_t>(y))));
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

// Value noise with period (px, py) lattice cells, smooth interpolation.
double PeriodicNoise(std::uint64_t purpose, double x, double y, int px, int py) {
  const double fx = std::floor(x), fy = std::floor(y);
  const double tx = x - fx, ty = y - fy;
  const double sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
  auto lattice = [&](long long i, long long j) {
    return Hash01(purpose, ((i % px) + px) % px, ((j % py) + py) % py);
  };
  const auto ix = static_cast<long long>(fx), iy = static_cast<long long>(fy);
  const double a = lattice(ix, iy), b = lattice(ix + 1, iy), c = lattice(ix, iy + 1),
               d = lattice(ix + 1, iy + 1);
  return (a + (b - a) * sx) + ((c + (d - c) * sx) - (a + (b - a) * sx)) * sy;
}

// Fractal sum of periodic noise; (u, v) in [0, 1) tiles.
double Fbm(std::uint64_t purpose, double u, double v, int base_period, int octaves) {
  double sum = 0.0, amp = 0.5, norm = 0.0;
  int period = base_period;
  for (int o = 0; o < octaves; ++o) {
    sum +=
        amp * PeriodicNoise(purpose + static_cast<std::uint64_t>(o), u * period, v * period, period, period);
    norm += amp;
    amp *= 0.5;
    period *= 2;
  }
  return sum / norm;
}

double Smoothstep(double a, double b, double x) {
  const double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

Vec3 Mix(const Vec3& a, const Vec3& b, double t) { return a + (b - a) * t; }

// ---------- PNG textures (colours given in sRGB [0, 1]) ----------

void WritePng(const std::filesystem::path& file, int w, int h, const std::function<Vec3(double, double)>& f) {
  cv::Mat img(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const Vec3 c = f((x + 0.5) / w, (y + 0.5) / h);
      auto& px = img.at<cv::Vec3b>(y, x);
      for (int k = 0; k < 3; ++k) {
        px[2 - k] = static_cast<unsigned char>(std::lround(std::clamp(c[k], 0.0, 1.0) * 255.0));
      }
    }
  }
  if (!cv::imwrite(file.string(), img, {cv::IMWRITE_PNG_COMPRESSION, 9})) {
    throw std::runtime_error("cannot write " + file.string());
  }
}

Vec3 Wood(double u, double v) {
  const double warp = Fbm(11, u, v, 4, 4);
  const double grain = 0.5 + 0.5 * std::sin(2 * kPi * (v * 9.0 + 1.6 * warp));
  const double fine = Fbm(12, u, v, 32, 2);
  const double t = std::pow(grain, 3.0) * 0.75 + 0.25 * fine;
  return Mix(Vec3(0.72, 0.52, 0.33), Vec3(0.42, 0.25, 0.13), t);
}

Vec3 Fabric(double u, double v) {
  constexpr int kThreads = 32;  // threads per tile along each axis
  const double x = u * kThreads, y = v * kThreads;
  const int cx = static_cast<int>(std::floor(x)), cy = static_cast<int>(std::floor(y));
  const bool warp_over = ((cx + cy) & 1) == 0;  // plain weave: warp over weft on a checkerboard
  const double across = warp_over ? x - cx : y - cy;
  const double profile = std::sin(kPi * across);  // thread cross-section shading
  const double fuzz = Fbm(21, u, v, 64, 2);
  const Vec3 warp(0.30, 0.36, 0.52), weft(0.24, 0.30, 0.44);
  const Vec3 base = warp_over ? warp : weft;
  return base * (0.55 + 0.45 * profile) * (0.85 + 0.3 * fuzz);
}

Vec3 Label(double u, double v) {
  const Vec3 paper(0.95, 0.93, 0.86), band(0.78, 0.12, 0.10), dark(0.12, 0.12, 0.16), gold(0.93, 0.72, 0.18);
  Vec3 c = paper;
  if (v < 0.12 || v > 0.88) c = band;                              // top and bottom bands
  if ((v > 0.14 && v < 0.16) || (v > 0.84 && v < 0.86)) c = gold;  // pin stripes
  // Logo disc with a ring on the left.
  const double du = (u - 0.22) * 2.0, dv = v - 0.5;  // image is 2:1
  const double r = std::hypot(du, dv);
  if (r < 0.26) c = r > 0.22 ? gold : band * 0.9;
  if (r < 0.12) c = paper;
  // Pseudo-text: rows of word blocks on the right.
  for (int row = 0; row < 6; ++row) {
    const double y0 = 0.24 + row * 0.085, y1 = y0 + (row == 0 ? 0.06 : 0.035);
    if (v > y0 && v < y1 && u > 0.45 && u < 0.93) {
      const double w = (u - 0.45) * 40.0;
      const int word = static_cast<int>(w / 2.5);
      const double in_word = std::fmod(w, 2.5);
      const double len = 1.2 + 1.2 * Hash01(31, row, word);
      if (in_word < len) c = row == 0 ? band : dark;
    }
  }
  // Barcode at the bottom right.
  if (v > 0.76 && v < 0.83 && u > 0.72 && u < 0.92) {
    const int bar = static_cast<int>((u - 0.72) * 300.0);
    if (Hash01(41, bar, 0) < 0.5) c = dark;
  }
  return c;
}

// ---------- EXR environment maps (linear radiance) ----------

void WriteExrHalf(const std::filesystem::path& file, int w, int h,
                  const std::function<Vec3(const Vec3&)>& radiance) {
  std::vector<Imath::half> r(static_cast<std::size_t>(w) * h), g(r.size()), b(r.size());
  for (int y = 0; y < h; ++y) {
    const double elevation = kPi / 2 - kPi * (y + 0.5) / h;
    for (int x = 0; x < w; ++x) {
      const double phi = 2 * kPi * ((x + 0.5) / w - 0.5);  // u = atan2(x, -z) / 2pi + 1/2
      const Vec3 d(std::cos(elevation) * std::sin(phi), std::sin(elevation),
                   -std::cos(elevation) * std::cos(phi));
      const Vec3 c = radiance(d);
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      r[i] = static_cast<float>(c.x());
      g[i] = static_cast<float>(c.y());
      b[i] = static_cast<float>(c.z());
    }
  }
  Imf::Header header(w, h);
  header.compression() = Imf::ZIP_COMPRESSION;
  for (const char* c : {"R", "G", "B"}) header.channels().insert(c, Imf::Channel(Imf::HALF));
  Imf::OutputFile out(file.string().c_str(), header);
  Imf::FrameBuffer fb;
  const std::size_t xs = sizeof(Imath::half), ys = xs * static_cast<std::size_t>(w);
  fb.insert("R", Imf::Slice(Imf::HALF, reinterpret_cast<char*>(r.data()), xs, ys));
  fb.insert("G", Imf::Slice(Imf::HALF, reinterpret_cast<char*>(g.data()), xs, ys));
  fb.insert("B", Imf::Slice(Imf::HALF, reinterpret_cast<char*>(b.data()), xs, ys));
  out.setFrameBuffer(fb);
  out.writePixels(h);
}

Vec3 Sky(const Vec3& d) {
  const Vec3 sun_dir = Vec3(0.55, 0.62, -0.56).normalized();
  const double el = std::asin(std::clamp(d.y(), -1.0, 1.0));
  if (el < 0.0) {
    // Ground: dull brown-grey, a little brighter near the horizon.
    return Mix(Vec3(0.16, 0.14, 0.12), Vec3(0.07, 0.065, 0.06), Smoothstep(0.0, 0.5, -el));
  }
  const double t = Smoothstep(0.0, 1.2, el);
  Vec3 c = Mix(Vec3(0.85, 0.9, 1.0), Vec3(0.18, 0.32, 0.65), t);
  const double cos_sun = std::clamp(d.dot(sun_dir), -1.0, 1.0);
  const double angle = std::acos(cos_sun);
  c += Vec3(1.0, 0.85, 0.6) * (0.8 * std::exp(-angle / 0.12));  // glow
  if (angle < 3.0 * kPi / 180.0) c = Vec3(40.0, 37.0, 32.0);    // sun disc (3 degrees)
  return c;
}

Vec3 Studio(const Vec3& d) {
  Vec3 c = d.y() < 0.0 ? Vec3(0.12, 0.1, 0.08) : Vec3(0.22, 0.22, 0.24);
  // Two soft boxes: key (front right, high) and fill (left, lower).
  const std::array<std::pair<Vec3, Vec3>, 2> boxes = {
      {{Vec3(0.6, 0.65, -0.45).normalized(), Vec3(6, 6, 5.6)},
       {Vec3(-0.8, 0.3, 0.5).normalized(), Vec3(2.2, 2.3, 2.5)}}};
  for (const auto& [dir, radiance] : boxes) {
    if (d.dot(dir) > std::cos(14.0 * kPi / 180.0)) c = radiance;
  }
  return c;
}

// ---------- shoe mesh ----------

struct Group {
  std::string name;
  std::vector<Vec3> v;
  std::vector<std::array<double, 2>> uv;
  std::vector<std::array<int, 3>> f;
  int Add(const Vec3& p, double a, double b) {
    v.push_back(p);
    uv.push_back({a, b});
    return static_cast<int>(v.size()) - 1;
  }
  void Quad(int a, int b, int c, int d) {  // counter-clockwise seen from outside
    f.push_back({a, b, c});
    f.push_back({a, c, d});
  }
};

constexpr double kLength = 0.28;  // m (rescaled by the shoe model anyway)

// Footprint half-width at t in [0, 1] (heel to toe): superellipse ends, ball and waist.
double HalfWidth(double t) {
  const double env = std::cbrt(std::max(0.0, 1.0 - std::pow(std::abs(2 * t - 1), 3.0)));
  const double profile = 0.15 + 0.035 * std::exp(-std::pow((t - 0.7) / 0.2, 2)) -
                         0.008 * std::exp(-std::pow((t - 0.42) / 0.12, 2));
  return kLength * env * profile;
}
// Bottom of the sole (the heel raises the rear, the toe springs up).
double SoleBottom(double t, double heel_h) {
  const double rear = heel_h * (1.0 - Smoothstep(0.28, 0.5, t));
  const double spring = 0.025 * kLength * std::pow(Smoothstep(0.85, 1.0, t), 2.0);
  return rear + spring;
}
// Top of the upper (collar at the back, instep, toe box): a monotone cubic
// Hermite interpolation (Fritsch-Carlson) of a few profile heights.
double UpperTop(double t) {
  static const std::vector<std::pair<double, double>> pts = {
      {0.0, 0.385}, {0.15, 0.375}, {0.35, 0.34}, {0.55, 0.27}, {0.8, 0.175}, {0.95, 0.13}, {1.0, 0.12}};
  const std::size_t n = pts.size();
  std::vector<double> secant(n - 1), slope(n);
  for (std::size_t i = 0; i + 1 < n; ++i) {
    secant[i] = (pts[i + 1].second - pts[i].second) / (pts[i + 1].first - pts[i].first);
  }
  slope[0] = secant[0];
  slope[n - 1] = secant[n - 2];
  for (std::size_t i = 1; i + 1 < n; ++i) {
    slope[i] = secant[i - 1] * secant[i] <= 0 ? 0.0 : 0.5 * (secant[i - 1] + secant[i]);
  }
  for (std::size_t i = 0; i + 1 < n; ++i) {  // limit the slopes so the curve stays monotone
    if (secant[i] == 0) continue;
    const double a = slope[i] / secant[i], b = slope[i + 1] / secant[i];
    const double r = a * a + b * b;
    if (r > 9) {
      slope[i] *= 3 / std::sqrt(r);
      slope[i + 1] *= 3 / std::sqrt(r);
    }
  }
  t = std::clamp(t, 0.0, 1.0);
  std::size_t i = 0;
  while (i + 2 < n && t > pts[i + 1].first) ++i;
  const double h = pts[i + 1].first - pts[i].first, s = (t - pts[i].first) / h;
  const double h00 = 2 * s * s * s - 3 * s * s + 1, h10 = s * s * s - 2 * s * s + s;
  const double h01 = -2 * s * s * s + 3 * s * s, h11 = s * s * s - s * s;
  return kLength *
         (h00 * pts[i].second + h10 * h * slope[i] + h01 * pts[i + 1].second + h11 * h * slope[i + 1]);
}

// A closed slab over the footprint t in [t0, t1]: bottom(t) .. bottom(t) + thick(t).
Group Slab(const std::string& name, double t0, double t1, int sections, double inset,
           const std::function<double(double)>& bottom, const std::function<double(double)>& thick) {
  Group g{name, {}, {}, {}};
  std::vector<std::array<int, 4>> ring;  // per section: bottom-left, bottom-right, top-right, top-left
  for (int i = 0; i < sections; ++i) {
    const double s = static_cast<double>(i) / (sections - 1);
    const double t = t0 + (t1 - t0) * (1 - std::cos(kPi * s)) / 2;
    const double hw = std::max(HalfWidth(t) * inset, 1e-4);
    const double z = t * kLength, y0 = bottom(t), y1 = y0 + thick(t);
    ring.push_back(
        {g.Add(Vec3(-hw, y0, z), 0.5 - hw / kLength, t), g.Add(Vec3(hw, y0, z), 0.5 + hw / kLength, t),
         g.Add(Vec3(hw, y1, z), 0.5 + hw / kLength, t), g.Add(Vec3(-hw, y1, z), 0.5 - hw / kLength, t)});
  }
  for (int i = 0; i + 1 < sections; ++i) {
    const auto& a = ring[i];
    const auto& b = ring[i + 1];
    g.Quad(a[0], a[1], b[1], b[0]);  // bottom (normal -y)
    g.Quad(a[3], b[3], b[2], a[2]);  // top (+y)
    g.Quad(a[1], a[2], b[2], b[1]);  // right side (+x)
    g.Quad(a[0], b[0], b[3], a[3]);  // left side (-x)
  }
  g.Quad(ring.front()[0], ring.front()[3], ring.front()[2], ring.front()[1]);  // back end (-z)
  g.Quad(ring.back()[0], ring.back()[1], ring.back()[2], ring.back()[3]);      // front end (+z)
  return g;
}

// The upper: a superelliptic dome over the sole top, split at t_split into
// "upper" (rear) and "toe" (front). Open at the bottom, where the sole covers it.
std::array<Group, 2> Upper(int sections, int around, double t_split,
                           const std::function<double(double)>& base) {
  std::array<Group, 2> groups{Group{"upper", {}, {}, {}}, Group{"toe", {}, {}, {}}};
  auto section = [&](Group& g, double t) {
    std::vector<int> ids;
    const double hw = HalfWidth(t) * 0.97, y0 = base(t), h = std::max(UpperTop(t) - y0, 1e-4);
    for (int k = 0; k < around; ++k) {
      const double phi = kPi * k / (around - 1);  // 0 = +x side, pi = -x side
      const double c = std::cos(phi), s = std::sin(phi);
      const double x = hw * std::copysign(std::pow(std::abs(c), 0.8), c);
      const double y = y0 + h * std::pow(std::abs(s), 0.8);
      ids.push_back(g.Add(Vec3(x, y, t * kLength), static_cast<double>(k) / (around - 1), t));
    }
    return ids;
  };
  std::vector<double> ts;
  for (int i = 0; i < sections; ++i) {
    const double s = static_cast<double>(i) / (sections - 1);
    ts.push_back((1 - std::cos(kPi * s)) / 2);
  }
  std::vector<int> prev;
  int prev_group = -1;
  for (int i = 0; i < sections; ++i) {
    const int gi = ts[i] <= t_split ? 0 : 1;
    if (gi != prev_group && i > 0) prev = section(groups[gi], ts[i - 1]);  // duplicate the seam
    std::vector<int> cur = section(groups[gi], ts[i]);
    if (!prev.empty()) {
      for (int k = 0; k + 1 < around; ++k) groups[gi].Quad(prev[k], prev[k + 1], cur[k + 1], cur[k]);
    }
    prev = cur;
    prev_group = gi;
  }
  return groups;
}

std::vector<Vec3> VertexNormals(const Group& g) {
  std::vector<Vec3> n(g.v.size(), Vec3::Zero());
  for (const auto& f : g.f) {
    const Vec3 fn = (g.v[f[1]] - g.v[f[0]]).cross(g.v[f[2]] - g.v[f[0]]);  // area-weighted
    for (int i : f) n[i] += fn;
  }
  for (Vec3& x : n) x = x.norm() > 0 ? Vec3(x.normalized()) : Vec3(Vec3::UnitY());
  return n;
}

void WriteObj(const std::filesystem::path& file, const std::vector<Group>& groups) {
  std::ostringstream os;
  os << "# cpsim parametric shoe (tools/make_assets.cc). Metres; +y up, +z toward the toe.\n"
     << "# Groups: sole, heel, upper, toe. Regenerate with <build>/make_assets.\n";
  int base = 1;
  char line[160];
  for (const Group& g : groups) {
    const std::vector<Vec3> n = VertexNormals(g);
    os << "g " << g.name << "\n";
    for (const Vec3& p : g.v) {
      std::snprintf(line, sizeof(line), "v %.5f %.5f %.5f\n", p.x(), p.y(), p.z());
      os << line;
    }
    for (const auto& t : g.uv) {
      std::snprintf(line, sizeof(line), "vt %.4f %.4f\n", t[0], t[1]);
      os << line;
    }
    for (const Vec3& x : n) {
      std::snprintf(line, sizeof(line), "vn %.4f %.4f %.4f\n", x.x(), x.y(), x.z());
      os << line;
    }
    for (const auto& f : g.f) {
      os << "f";
      for (int i : f) os << " " << base + i << "/" << base + i << "/" << base + i;
      os << "\n";
    }
    base += static_cast<int>(g.v.size());
  }
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out << os.str();
  if (!out) throw std::runtime_error("cannot write " + file.string());
}

void MakeShoe(const std::filesystem::path& file) {
  const double heel_h = 0.06 * kLength, sole_t = 0.035 * kLength, heel_end = 0.3;
  const auto bottom = [&](double t) { return SoleBottom(t, heel_h); };
  const Group sole = Slab("sole", 0.0, 1.0, 40, 1.0, bottom, [&](double) { return sole_t; });
  const Group heel = Slab(
      "heel", 0.0, heel_end, 12, 0.96, [](double) { return 0.0; },
      [&](double t) { return std::max(bottom(t), 1e-4) + 1e-4; });
  const auto upper = Upper(44, 24, 0.8, [&](double t) { return bottom(t) + sole_t; });
  WriteObj(file, {sole, heel, upper[0], upper[1]});
}

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path out = std::filesystem::path(CPSIM_SOURCE_DIR) / "assets";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) {
      out = argv[++i];
    } else {
      std::fprintf(stderr, "usage: %s [--out DIR]\n", argv[0]);
      return 2;
    }
  }
  try {
    std::filesystem::create_directories(out);
    MakeShoe(out / "shoe.obj");
    WritePng(out / "wood.png", 256, 256, Wood);
    WritePng(out / "fabric.png", 256, 256, Fabric);
    WritePng(out / "label.png", 512, 256, Label);
    WriteExrHalf(out / "sky.exr", 512, 256, Sky);
    WriteExrHalf(out / "studio.exr", 256, 128, Studio);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_assets: %s\n", e.what());
    return 1;
  }
  std::printf("make_assets: wrote shoe.obj, wood.png, fabric.png, label.png, sky.exr, studio.exr to %s\n",
              out.string().c_str());
  return 0;
}
