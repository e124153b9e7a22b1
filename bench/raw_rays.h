// The rays of a frame traced with bare Embree calls and nothing else (no
// shading, no outputs): the floor a renderer of the same rays cannot beat.
// Shared by bench_render (the demo scene) and bench_dataset (the scene
// matched to Blender, bench/peer_matched.yaml).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <embree3/rtcore.h>
#include <Eigen/Core>

#include "pipeline/core/parallel.h"
#include "sim/render/renderer.h"
#include "sim/scene/scene_instance.h"

namespace cpsim::bench {

using cpsim::sim::RenderScene;
using cpsim::sim::SceneInstance;

// The camera rays of one 4x4 pixel block as a 16-ray packet (lanes outside
// the image invalid), offset by (jx, jy) pixels from the pixel centres.
struct PinholeRays {
  explicit PinholeRays(const SceneInstance& s)
      : r(s.cam_from_world.Inverse().RotationMatrix().cast<float>()),
        o(s.cam_from_world.Inverse().translation.cast<float>()),
        fx(static_cast<float>(s.intrinsics.fx)),
        fy(static_cast<float>(s.intrinsics.fy)),
        cx(static_cast<float>(s.intrinsics.cx)),
        cy(static_cast<float>(s.intrinsics.cy)),
        w(s.intrinsics.width),
        h(s.intrinsics.height) {}
  void Fill(int bx, int by, float jx, float jy, int* valid, RTCRayHit16& rh) const {
    for (int l = 0; l < 16; ++l) {
      const int px = bx + (l & 3), py = by + (l >> 2);
      valid[l] = (px < w && py < h) ? -1 : 0;
      const float x = (static_cast<float>(px) + jx - cx) / fx, y = (static_cast<float>(py) + jy - cy) / fy;
      const Eigen::Vector3f d = r.col(0) * x + r.col(1) * y + r.col(2);
      rh.ray.org_x[l] = o.x();
      rh.ray.org_y[l] = o.y();
      rh.ray.org_z[l] = o.z();
      rh.ray.dir_x[l] = d.x();
      rh.ray.dir_y[l] = d.y();
      rh.ray.dir_z[l] = d.z();
      rh.ray.tnear[l] = 0.0f;
      rh.ray.tfar[l] = INFINITY;
      rh.ray.time[l] = 0.0f;
      rh.ray.mask[l] = 0xFFFFFFFFu;
      rh.ray.id[l] = static_cast<unsigned>(l);
      rh.ray.flags[l] = 0;
      rh.hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0][l] = RTC_INVALID_GEOMETRY_ID;
    }
  }
  Eigen::Matrix3f r;
  Eigen::Vector3f o;
  float fx, fy, cx, cy;
  int w, h;
};

// The Embree work of a 4 spp frame lit by lights[0] (a directional light) and
// nothing else: per 4x4 packet
// the pixel-centre rays, then per sample a jittered camera packet
// (rtcIntersect16) and, for every lane that hit, one occlusion ray toward the
// light (rtcOccluded16) - as many rays of each kind as Render() traces for
// such a scene or more (Render skips lanes facing away from the light), no
// shading, no random numbers, no outputs. The floor that Render() cannot beat
// on this machine.
inline double RawFramePass(const RenderScene& rs, int threads, long long* rays_out) {
  const SceneInstance& s = rs.scene();
  const int w = s.intrinsics.width, h = s.intrinsics.height;
  const int spp = s.settings.samples_per_pixel;
  const int tiles_x = (w + 15) / 16, tiles_y = (h + 15) / 16;
  const PinholeRays camera(s);
  const Eigen::Vector3f to_light = (-s.lights.at(0).direction).normalized().cast<float>();
  RTCScene scene = rs.EmbreeTopLevelScene();
  std::vector<double> sums(static_cast<size_t>(tiles_x) * tiles_y, 0.0);
  std::vector<long long> rays(sums.size(), 0);
  cpsim::ParallelFor(tiles_x * tiles_y, threads, [&](long long t) {
    const int tx0 = static_cast<int>(t % tiles_x) * 16, ty0 = static_cast<int>(t / tiles_x) * 16;
    double sum = 0.0;
    long long n = 0;
    for (int by = ty0; by < std::min(h, ty0 + 16); by += 4) {
      for (int bx = tx0; bx < std::min(w, tx0 + 16); bx += 4) {
        alignas(64) int valid[16];
        alignas(64) int shadow_valid[16];
        alignas(64) RTCRayHit16 rh;
        alignas(64) RTCRay16 sr;
        for (int pass = 0; pass <= spp; ++pass) {
          // pass 0: pixel centres; pass 1..spp: a fixed stratified jitter.
          const float jx = pass == 0 ? 0.0f : ((pass - 1) % 2 - 0.5f) * 0.5f;
          const float jy = pass == 0 ? 0.0f : (((pass - 1) / 2) % 2 - 0.5f) * 0.5f;
          camera.Fill(bx, by, jx, jy, valid, rh);
          for (int l = 0; l < 16; ++l) n += valid[l] ? 1 : 0;
          RTCIntersectContext ctx;
          rtcInitIntersectContext(&ctx);
          ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
          rtcIntersect16(valid, scene, &ctx, &rh);
          if (pass == 0) {
            for (int l = 0; l < 16; ++l) {
              if (valid[l] && rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID) sum += rh.ray.tfar[l];
            }
            continue;
          }
          int any = 0;
          for (int l = 0; l < 16; ++l) {
            const bool hit = valid[l] && rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID;
            shadow_valid[l] = hit ? -1 : 0;
            any += hit ? 1 : 0;
            const float tf = hit ? rh.ray.tfar[l] : 0.0f;
            sr.org_x[l] = rh.ray.org_x[l] + tf * rh.ray.dir_x[l] + 1e-4f * to_light.x();
            sr.org_y[l] = rh.ray.org_y[l] + tf * rh.ray.dir_y[l] + 1e-4f * to_light.y();
            sr.org_z[l] = rh.ray.org_z[l] + tf * rh.ray.dir_z[l] + 1e-4f * to_light.z();
            sr.dir_x[l] = to_light.x();
            sr.dir_y[l] = to_light.y();
            sr.dir_z[l] = to_light.z();
            sr.tnear[l] = 0.0f;
            sr.tfar[l] = INFINITY;
            sr.time[l] = 0.0f;
            sr.mask[l] = 0xFFFFFFFFu;
            sr.id[l] = static_cast<unsigned>(l);
            sr.flags[l] = 0;
          }
          if (any == 0) continue;
          n += any;
          RTCIntersectContext sctx;
          rtcInitIntersectContext(&sctx);
          rtcOccluded16(shadow_valid, scene, &sctx, &sr);
          for (int l = 0; l < 16; ++l) {
            if (shadow_valid[l] && sr.tfar[l] >= 0.0f) sum += 1.0;
          }
        }
      }
    }
    sums[t] = sum;
    rays[t] = n;
  });
  double total = 0.0;
  long long total_rays = 0;
  for (size_t i = 0; i < sums.size(); ++i) {
    total += sums[i];
    total_rays += rays[i];
  }
  if (rays_out) *rays_out = total_rays;
  return total;
}

}  // namespace cpsim::bench
