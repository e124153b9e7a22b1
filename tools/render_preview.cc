// render_preview: renders DemoScene (sim/render/demo_scene.h) and writes PNGs
// to look at: rgb.png, depth.png (near = bright), ids.png (one colour per
// instance id) and normals.png (camera-frame normal mapped to [0, 255]).
//   build/tests/render_preview (source in tools/) OUT_DIR [WIDTH HEIGHT SPP [ao]]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "sim/render/demo_scene.h"
#include "sim/render/renderer.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR [WIDTH HEIGHT SPP]\n", argv[0]);
    return 2;
  }
  const std::filesystem::path out = argv[1];
  std::filesystem::create_directories(out);
  const int w = argc > 3 ? std::atoi(argv[2]) : 640;
  const int h = argc > 3 ? std::atoi(argv[3]) : 480;
  cpsim::sim::SceneInstance scene = cpsim::sim::DemoScene(w, h);
  if (argc > 4) scene.settings.samples_per_pixel = std::atoi(argv[4]);
  if (argc > 5 && std::string(argv[5]) == "ao") {
    scene.settings.ambient_occlusion = true;
    scene.settings.light_samples = 4;
  }
  scene.settings.write_normals = true;
  const cpsim::sim::RenderScene rs(scene);
  const cpsim::sim::RenderedFrame f = rs.Render();

  cv::Mat rgb(h, w, CV_8UC3), depth(h, w, CV_8UC1), ids(h, w, CV_8UC3), normals(h, w, CV_8UC3);
  float dmin = 1e30f, dmax = 0.0f;
  for (float d : f.depth) {
    if (std::isfinite(d)) {
      dmin = std::min(dmin, d);
      dmax = std::max(dmax, d);
    }
  }
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const size_t i = f.PixelIndex(x, y);
      rgb.at<cv::Vec3b>(y, x) = cv::Vec3b(f.rgb[3 * i + 2], f.rgb[3 * i + 1], f.rgb[3 * i]);
      const float d = f.depth[i];
      depth.at<uchar>(y, x) =
          std::isfinite(d) ? static_cast<uchar>(255.0f * (1.0f - 0.8f * (d - dmin) / (dmax - dmin + 1e-9f)))
                           : 0;
      const unsigned id = f.instance_id[i];
      ids.at<cv::Vec3b>(y, x) =
          id == 0 ? cv::Vec3b(40, 40, 40)
                  : cv::Vec3b((id * 97) % 200 + 55, (id * 57) % 200 + 55, (id * 151) % 200 + 55);
      cv::Vec3b n;
      for (int c = 0; c < 3; ++c) n[2 - c] = static_cast<uchar>(127.5f * (f.normals[3 * i + c] + 1.0f));
      normals.at<cv::Vec3b>(y, x) = n;
    }
  }
  cv::imwrite((out / "rgb.png").string(), rgb);
  cv::imwrite((out / "depth.png").string(), depth);
  cv::imwrite((out / "ids.png").string(), ids);
  cv::imwrite((out / "normals.png").string(), normals);
  std::printf("wrote %s/{rgb,depth,ids,normals}.png (%dx%d, %d spp, %lld triangles, %lld shadow rays)\n",
              out.string().c_str(), w, h, scene.settings.samples_per_pixel, rs.GeometryStats().triangles,
              f.stats.shadow_rays);
  for (size_t o = 0; o < f.visible_pixels.size(); ++o) {
    std::printf("object %zu (id %d): %lld visible pixels\n", o, scene.objects[o].instance_id,
                f.visible_pixels[o]);
  }
  return 0;
}
