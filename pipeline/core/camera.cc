#include "pipeline/core/camera.h"

#include <cmath>
#include <sstream>

#include "pipeline/core/error.h"

namespace cpsim {

Intrinsics Intrinsics::ObjectronPortrait() {
  Intrinsics k;
  k.fx = 663.03;
  k.fy = 663.03;
  k.cx = 300.28;
  k.cy = 395.00;
  k.width = 600;
  k.height = 800;
  return k;
}

Mat3 Intrinsics::K() const {
  Mat3 k;
  k << fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0;
  return k;
}

void Intrinsics::Check(const std::string& source, const std::string& key) const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(fx) || !positive(fy)) {
    throw InputError(source, "key '" + key + ".fx/fy'", "positive finite focal lengths, got " + ToString());
  }
  if (!std::isfinite(cx) || !std::isfinite(cy)) {
    throw InputError(source, "key '" + key + ".cx/cy'", "a finite principal point, got " + ToString());
  }
  if (width < 1 || height < 1 || width > kMaxImageSide || height > kMaxImageSide ||
      static_cast<long long>(width) * height > kMaxImagePixels) {
    throw InputError(source, "key '" + key + ".width/height'",
                     "an image size in [1, " + std::to_string(kMaxImageSide) + "] per side and at most " +
                         std::to_string(kMaxImagePixels) + " pixels, got " + std::to_string(width) + "x" +
                         std::to_string(height));
  }
}

std::string Intrinsics::ToString() const {
  std::ostringstream os;
  os.precision(9);
  os << "Intrinsics(fx=" << fx << ", fy=" << fy << ", cx=" << cx << ", cy=" << cy << ", " << width << "x"
     << height << ")";
  return os.str();
}

std::string Box2::ToString() const {
  std::ostringstream os;
  os.precision(9);
  os << "Box2([" << x_min << ", " << y_min << "] - [" << x_max << ", " << y_max << "])";
  return os.str();
}

}  // namespace cpsim
