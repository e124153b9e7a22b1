// Surface textures and the environment (docs/rendering.md, "Textures",
// "Environment"). All colours are linear RGB.
//
// Procedural patterns are functions of the primitive-local position p (metres);
// their cells are offset by kPatternOffset periods so that cell boundaries do
// not fall on round dimensions (a face at x = 0.05 with scale 0.05 would
// otherwise flicker between two cells):
//   kChecker:    color_a where floor(x/s + o) + floor(y/s + o) + floor(z/s + o) is even, else color_b;
//   kStripes:    color_a where floor(p.axis/s + o) is even, else color_b;
//   kNoise:      lerp(color_a, color_b, f(p / s)), f a 4-octave fractal value noise in
//                [0, 1] (lacunarity 2, gain 1/2) with lattice values drawn from
//                Rng(SeedFor(noise_seed, "texture_noise"));
//   kLabelBands: color_a where the fraction of the primitive's extent along `axis`,
//                (p.axis - lo) / (hi - lo), lies in [band_low, band_high]; elsewhere the
//                material albedo (a printed label on a bottle);
//   kImage:      the image, bilinear, u wrapping and v clamped, at (u, v) from ImageUv().
// kNone and the outside of a label band use Material::albedo.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "sim/render/tessellate.h"
#include "sim/scene/scene_instance.h"

namespace cpsim::sim {

// Offset of the pattern cells, in periods (1/pi: never a round number).
inline constexpr double kPatternOffset = 0.318309886183790671538;

// Fractal value noise (lattice values and permutation from one seeded Rng).
class ValueNoise {
 public:
  explicit ValueNoise(std::uint64_t seed = 0);
  // Single octave, trilinear with smoothstep weights, in [0, 1].
  float Octave(const Eigen::Vector3f& p) const;
  // 4 octaves, normalised to [0, 1].
  float Fractal(const Eigen::Vector3f& p) const;

 private:
  std::array<std::uint8_t, 512> perm_;
  std::array<float, 256> values_;
};

// Texture coordinate (u, v) in [0, 1]^2 of primitive-local position p for the
// image texture: u runs along image columns (left to right), v along rows (top
// to bottom). Projection by surface part (SurfacePart):
//   kCurved:   cylindrical about local y: u = 1/2 + atan2(x, z) / (2 pi) (the image
//              centre faces local +z), v = (y_max - y) / (y_max - y_min);
//   kCapTop:   top view (and the quad): u = (x - x_min)/dx, v = (z - z_min)/dz;
//   kCapBottom: u = (x - x_min)/dx, v = (z_max - z)/dz;
//   box faces: planar on the face, upright as seen from outside with +y up
//              (+z: u along +x; -z: along -x; +x: along -z; -x: along +z; top +y:
//              u along +x, v along +z; bottom -y: u along +x, v along -z);
//   kMesh:     the interpolated mesh uv if the mesh has uvs, else the top view.
// `bounds` is the primitive's analytic local bounding box.
Eigen::Vector2f ImageUv(SurfacePart part, const Eigen::Vector3f& p, const Eigen::AlignedBox3f& bounds,
                        const Eigen::Vector2f* mesh_uv);

// Bilinear lookup of a linear-RGB image at (u, v) with texel (i, j) centred at
// ((i + 1/2)/W, (j + 1/2)/H); u wraps, v clamps.
Eigen::Vector3f SampleImage(const ImageRgb& image, float u, float v);

// A material prepared for shading (its noise table built once per scene).
class MaterialSampler {
 public:
  explicit MaterialSampler(const Material& material);
  // Diffuse albedo at a surface point: primitive-local position p, surface
  // part, primitive bounds, optional mesh uv.
  Eigen::Vector3f Albedo(const Eigen::Vector3f& p, SurfacePart part, const Eigen::AlignedBox3f& bounds,
                         const Eigen::Vector2f* mesh_uv) const;
  const Material& material() const { return material_; }
  // True when Albedo() depends on the position (any texture).
  bool textured() const { return material_.texture.type != Texture::Type::kNone; }
  const Eigen::Vector3f& albedo() const { return albedo_; }
  float specular() const { return specular_; }
  float shininess() const { return shininess_; }
  // cos(theta_h) below which the normalised Blinn-Phong lobe is under 1e-6 of
  // its peak; the renderer skips the lobe there (a relative change < 1e-6).
  float specular_cutoff() const { return specular_cutoff_; }

 private:
  Material material_;
  Eigen::Vector3f albedo_;
  std::array<Eigen::Vector3f, 2> colors_;  // color_a, color_b (indexed by cell parity: no branch)
  Eigen::Vector3f axis_;
  float inv_scale_ = 1.0f;
  float specular_ = 0.0f;
  float shininess_ = 1.0f;
  float specular_cutoff_ = 0.0f;
  ValueNoise noise_;
};

// The environment: radiance seen along a world direction, and its diffuse
// irradiance from a 9-coefficient spherical-harmonic projection (Ramamoorthi
// and Hanrahan, "An Efficient Representation for Irradiance Environment Maps",
// SIGGRAPH 2001), used when environment shadows are off.
//
// Map convention: equirectangular, +y up; a world direction d is first rotated
// by -rotation_y about +y (so the map turns by +rotation_y, counter-clockwise
// seen from above), then u = 1/2 + atan2(d.x, -d.z) / (2 pi) (the image centre
// looks along -z), v = acos(d.y) / pi (top row = straight up). The radiance is
// color * map(u, v) for kMap, color for kUniform.
class EnvironmentSampler {
 public:
  explicit EnvironmentSampler(const Environment& environment);
  // Radiance arriving from unit world direction d (looking along -d's source).
  Eigen::Vector3f Radiance(const Eigen::Vector3f& d) const;
  // Unoccluded irradiance on a surface with unit world normal n (SH, clamped >= 0).
  // Exact for a uniform environment (pi L) and for radiance linear in the direction.
  Eigen::Vector3f Irradiance(const Eigen::Vector3f& n) const;
  const Environment& environment() const { return env_; }
  // True for a uniform environment (Radiance() is constant).
  bool uniform() const { return env_.type == Environment::Type::kUniform || !env_.map; }
  // Projected radiance coefficients L_lm, in the order of Irradiance():
  // (0,0), (1,-1) y, (1,0) z, (1,1) x, (2,-2) xy, (2,-1) yz, (2,0) 3z^2-1, (2,1) xz, (2,2) x^2-y^2.
  const std::array<Eigen::Vector3f, 9>& sh() const { return sh_; }

 private:
  Environment env_;
  Eigen::Vector3f color_;
  float cos_rot_ = 1.0f, sin_rot_ = 0.0f;
  std::array<Eigen::Vector3f, 9> sh_;  // projected radiance coefficients L_lm
};

}  // namespace cpsim::sim
