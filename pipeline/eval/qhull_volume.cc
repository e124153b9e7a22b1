// Qhull is isolated in this file: its headers define macros (True, False, trace...)
// that must not leak into the rest of the module.
#include <cmath>
#include <cstdio>
#include <vector>

#include "pipeline/eval/iou3d.h"

#include <libqhull_r/qhull_ra.h>

namespace cpsim {
namespace {

// Qhull reports rejected inputs (flat point sets) on its error stream; those are
// expected results here, so the messages go to a null sink.
FILE* NullSink() {
  static FILE* sink = std::fopen("/dev/null", "w");
  return sink ? sink : stderr;
}

}  // namespace

bool QhullVolume(const std::vector<Vec3>& points, double* volume) {
  *volume = 0.0;
  if (points.size() < 4) return false;
  std::vector<coordT> coords;
  coords.reserve(3 * points.size());
  for (const Vec3& p : points) {
    if (!p.allFinite()) return false;
    coords.push_back(p.x());
    coords.push_back(p.y());
    coords.push_back(p.z());
  }
  qhT qh_storage;
  qhT* qh = &qh_storage;
  FILE* err = NullSink();
  qh_zero(qh, err);
  char flags[] = "qhull Qt";
  const int exitcode =
      qh_new_qhull(qh, 3, static_cast<int>(points.size()), coords.data(), False, flags, nullptr, err);
  bool ok = exitcode == 0;
  if (ok) {
    qh_getarea(qh, qh->facet_list);
    *volume = qh->totvol;
    ok = std::isfinite(*volume) && *volume >= 0.0;
    if (!ok) *volume = 0.0;
  }
  qh_freeqhull(qh, !qh_ALL);
  int curlong = 0, totlong = 0;
  qh_memfreeshort(qh, &curlong, &totlong);
  return ok;
}

}  // namespace cpsim
