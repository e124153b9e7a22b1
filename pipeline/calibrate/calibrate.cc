#include "pipeline/calibrate/calibrate.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <functional>
#include <map>
#include <sstream>

#include <Eigen/Dense>

#include "pipeline/core/cuboid.h"
#include "pipeline/core/error.h"
#include "pipeline/core/parallel.h"
#include "pipeline/core/random.h"
#include "pipeline/core/text.h"
#include "pipeline/decode/peaks.h"

namespace cpsim {

void CalibrationOptions::Check() const {
  const std::string src = "calibration options";
  auto bad = [&](const char* key, const std::string& what) {
    throw InputError(src, std::string("key '") + key + "'", "expected " + what);
  };
  if (!(centre_threshold > 0.0 && centre_threshold < 1.0)) bad("centre_threshold", "a value in (0, 1)");
  if (!(vertex_threshold > 0.0 && vertex_threshold < 1.0)) bad("vertex_threshold", "a value in (0, 1)");
  if (centre_radius < 0 || centre_radius > 16) bad("centre_radius", "an integer in [0, 16]");
  if (vertex_radius < 0 || vertex_radius > 16) bad("vertex_radius", "an integer in [0, 16]");
  if (refine_rounds < 0 || refine_rounds > 10) bad("refine_rounds", "an integer in [0, 10]");
  if (simulation_repeats < 1 || simulation_repeats > 64) bad("simulation_repeats", "an integer in [1, 64]");
  const auto& names = SyntheticPresetNames();
  if (std::find(names.begin(), names.end(), base) == names.end())
    bad("base", "one of oracle, clean, typical, hard");
  if (threads < 0 || threads > 1024) bad("threads", "a thread count in [0, 1024]");
  try {
    oracle.Check();
  } catch (const InputError& e) {
    throw InputError(src, e.location(), e.expectation());
  }
}

void CalibrationSamples::Append(const CalibrationSamples& o) {
  frames += o.frames;
  centres.insert(centres.end(), o.centres.begin(), o.centres.end());
  vertices.insert(vertices.end(), o.vertices.begin(), o.vertices.end());
  outside.insert(outside.end(), o.outside.begin(), o.outside.end());
  vertex_peaks += o.vertex_peaks;
  vertex_peaks_free += o.vertex_peaks_free;
  fp_per_frame.insert(fp_per_frame.end(), o.fp_per_frame.begin(), o.fp_per_frame.end());
  fp_scores.insert(fp_scores.end(), o.fp_scores.begin(), o.fp_scores.end());
  fp_near += o.fp_near;
  near_area_sum += o.near_area_sum;
  bg_hm_sum += o.bg_hm_sum;
  bg_hm_hp_sum += o.bg_hm_hp_sum;
  bg_hm_cells += o.bg_hm_cells;
  bg_hm_hp_cells += o.bg_hm_hp_cells;
}

bool DiagnosticStatistic::Differs() const {
  if (!defined) return false;
  const double se = std::sqrt(real_se * real_se + model_se * model_se);
  return std::abs(real - model) > 3.0 * se;
}

// ---------------------------------------------------------------------------
// Measurement.

namespace {

Vec2 FloorVec(const Vec2& p) { return {std::floor(p.x()), std::floor(p.y())}; }

// The index of the peak of `peaks` (sorted by value, descending) nearest to
// `cell` (Euclidean; ties: the higher) within `radius` cells (Chebyshev) and
// not taken; -1 if none. Nearest, not highest: a false peak beside an object
// must not stand in for the object's own.
int NearestPeak(const std::vector<Peak>& peaks, const std::vector<bool>& taken, const Vec2& cell,
                int radius) {
  int best = -1;
  double best_d = 1e300;
  for (size_t i = 0; i < peaks.size(); ++i) {
    if (!taken.empty() && taken[i]) continue;
    const double dx = peaks[i].x - cell.x(), dy = peaks[i].y - cell.y();
    if (std::abs(dx) > radius || std::abs(dy) > radius) continue;
    const double d = dx * dx + dy * dy;
    if (d < best_d) {
      best_d = d;
      best = static_cast<int>(i);
    }
  }
  return best;
}

// The frame's vertex peaks per channel, and where the nearest one to a position lies.
struct VertexPeakFinder {
  const Heads& heads;
  int radius = 0;
  std::array<std::vector<Peak>, kNumVertices> peaks;

  // The peak of channel j nearest pos within the radius: its position (cell +
  // hp_offset) and height; false if there is none.
  bool At(int j, const Vec2& pos, Vec2* found_pos, double* height) const {
    const auto& ps = peaks[static_cast<size_t>(j)];
    const int k = NearestPeak(ps, {}, FloorVec(pos), radius);
    if (k < 0) return false;
    const Peak& p = ps[static_cast<size_t>(k)];
    *found_pos = Vec2(p.x + heads.hp_offset.at(0, p.y, p.x), p.y + heads.hp_offset.at(1, p.y, p.x));
    *height = p.score;
    return true;
  }
};

// The object's sample before its centre peak is looked at: size, visibility,
// truncation, smallness, yaw qualification and corner flags.
CentreSample CentreShape(const ObjectTarget& t, const ObjectAnnotation& ann,
                         const SyntheticNetworkOptions& model) {
  CentreSample c;
  const double w = t.box.Width(), h = t.box.Height();
  c.size = std::max(w, h);
  c.visible = std::clamp(ann.visible_fraction, 0.0, 1.0);
  c.truncation = std::clamp(ann.truncation_fraction, 0.0, 1.0);
  c.smallness = std::clamp(1.0 - std::sqrt(w * h) / model.small_size, 0.0, 1.0);
  const double dx = ann.dims.x(), dz = ann.dims.z();
  c.yaw_qualifies = std::abs(dx - dz) < model.yaw_flip_tolerance * std::max(dx, dz);
  for (int j = 0; j < kNumVertices; ++j) {
    const KeypointFlags& f = ann.keypoint_flags[static_cast<size_t>(j + 1)];
    c.corner_flagged[static_cast<size_t>(j)] = f.occluded || f.self_occluded || !f.supported;
  }
  return c;
}

// The errors of the heads at the object's centre peak p: centre, box size,
// displacement (against the nearer of the identity and the yaw-flipped
// assignment) and relative dims.
void MeasureCentrePeak(const Peak& p, const ObjectTarget& t, const ObjectAnnotation& ann, const Heads& heads,
                       const SyntheticNetworkOptions& model, CentreSample* c) {
  const double w = t.box.Width(), h = t.box.Height();
  c->found = true;
  c->score = p.score;
  c->centre_error = Vec2(p.x + heads.reg.at(0, p.y, p.x), p.y + heads.reg.at(1, p.y, p.x)) - t.center;
  const double pw = heads.wh.at(0, p.y, p.x), ph = heads.wh.at(1, p.y, p.x);
  if (pw > 0.0 && ph > 0.0 && w > 0.0 && h > 0.0) {
    c->wh_valid = true;
    c->log_wh_error = Vec2(std::log(pw / w), std::log(ph / h));
  }
  // Displacement, against the identity and the yaw-flipped assignment.
  std::array<Vec2, kNumVertices> id{}, fl{};
  double sid = 0.0, sfl = 0.0;
  for (int j = 0; j < kNumVertices; ++j) {
    const Vec2 d(heads.hps.at(2 * j, p.y, p.x), heads.hps.at(2 * j + 1, p.y, p.x));
    id[static_cast<size_t>(j)] = (d - (t.displacement[static_cast<size_t>(j)] - t.hps_origin)) / c->size;
    fl[static_cast<size_t>(j)] = (d - (t.displacement[static_cast<size_t>(j ^ 5)] - t.hps_origin)) / c->size;
    sid += id[static_cast<size_t>(j)].squaredNorm();
    sfl += fl[static_cast<size_t>(j)].squaredNorm();
  }
  c->yaw_flipped = sfl < sid;
  c->disp_error = c->yaw_flipped ? fl : id;
  // Relative dims.
  const double sx = heads.scale.at(0, p.y, p.x), sz = heads.scale.at(2, p.y, p.x);
  const Vec3 rel = RelativeDims(ann.dims);
  if (sx > 0.0 && sz > 0.0 && ann.dims.minCoeff() > 0.0) {
    c->dims_valid = true;
    c->dims_log_error = Vec2(std::log(sx / rel.x()), std::log(sz / rel.z()));
    const double dmax = ann.dims.maxCoeff();
    for (int a = 0; a < 3; ++a)
      c->dims_thin[a] = std::min(4.0, std::pow(dmax / ann.dims[a], model.dims_thin_power));
  }
}

// The object's vertex peaks (flipped objects: only which assignment the peaks follow).
void MeasureVertices(const ObjectTarget& t, const ObjectAnnotation& ann, const VertexPeakFinder& finder,
                     CentreSample* c, CalibrationSamples* s) {
  for (int j = 0; j < kNumVertices; ++j) {
    const size_t js = static_cast<size_t>(j);
    const VertexTarget& v = t.vertices[js];
    if (c->yaw_flipped) {
      const VertexTarget& other = t.vertices[static_cast<size_t>(j ^ 5)];
      Vec2 pos;
      double height = 0.0;
      const bool near_own = v.has_peak && finder.At(j, v.position, &pos, &height);
      const bool near_flip = other.has_peak && finder.At(j, other.position, &pos, &height);
      c->heatmap_flip_votes += (near_flip ? 1 : 0) - (near_own ? 1 : 0);
      continue;
    }
    if (v.has_peak) {
      const KeypointFlags& f = ann.keypoint_flags[js + 1];
      VertexSample vs;
      vs.occluded = f.occluded;
      vs.self_occluded = f.self_occluded;
      vs.unsupported = !f.supported;
      Vec2 pos;
      vs.found = finder.At(j, v.position, &pos, &vs.height);
      if (vs.found) vs.error = pos - v.position;
      s->vertices.push_back(vs);
    } else if (!t.vertex_in_image[js] && t.vertex_in_grid[js]) {
      Vec2 pos;
      double height = 0.0;
      s->outside.push_back(finder.At(j, v.position, &pos, &height));
    }
  }
}

// Vertex peaks near no corner of their channel (spurious peaks Heatmap may pick).
void CountFreeVertexPeaks(const VertexPeakFinder& finder, const std::vector<ObjectTarget>& targets,
                          CalibrationSamples* s) {
  const int radius = finder.radius;
  for (int j = 0; j < kNumVertices; ++j) {
    for (const Peak& p : finder.peaks[static_cast<size_t>(j)]) {
      ++s->vertex_peaks;
      bool near = false;
      for (const ObjectTarget& t : targets) {
        for (int k : {j, j ^ 5}) {
          const Vec2 c = FloorVec(t.vertices[static_cast<size_t>(k)].position);
          near = near || (std::abs(p.x - c.x()) <= radius && std::abs(p.y - c.y()) <= radius);
        }
      }
      s->vertex_peaks_free += near ? 0 : 1;
    }
  }
}

// False positives: centre peaks no object took, their heights, and how many lie
// within 1.5 sizes of an object (against the area those cells cover).
void CountFalsePositives(const std::vector<Peak>& centre_peaks, const std::vector<bool>& taken,
                         const std::vector<ObjectTarget>& targets, int gw, int gh, CalibrationSamples* s) {
  int fps = 0;
  std::vector<bool> near_cell(static_cast<size_t>(gw) * static_cast<size_t>(gh), false);
  for (const ObjectTarget& t : targets) {
    const double r = 1.5 * std::max(t.box.Width(), t.box.Height());
    for (int y = 0; y < gh; ++y) {
      for (int x = 0; x < gw; ++x) {
        if ((Vec2(x + 0.5, y + 0.5) - t.center).norm() <= r)
          near_cell[static_cast<size_t>(y) * gw + x] = true;
      }
    }
  }
  const double near_area = static_cast<double>(std::count(near_cell.begin(), near_cell.end(), true)) /
                           static_cast<double>(near_cell.size());
  for (size_t i = 0; i < centre_peaks.size(); ++i) {
    if (taken[i]) continue;
    ++fps;
    s->fp_scores.push_back(centre_peaks[i].score);
    if (near_cell[static_cast<size_t>(centre_peaks[i].y) * gw + centre_peaks[i].x]) ++s->fp_near;
    s->near_area_sum += near_area;
  }
  s->fp_per_frame.push_back(fps);
}

// Background: cells outside every target box dilated by 3 cells (and away from
// the false-positive peaks).
void MeasureBackground(const Heads& heads, const std::vector<Peak>& centre_peaks,
                       const std::vector<bool>& taken, const std::vector<ObjectTarget>& targets, int gw,
                       int gh, CalibrationSamples* s) {
  std::vector<bool> object_cell(static_cast<size_t>(gw) * static_cast<size_t>(gh), false);
  for (const ObjectTarget& t : targets) {
    const int x0 = std::max(0, static_cast<int>(std::floor(t.box.x_min)) - 3);
    const int x1 = std::min(gw - 1, static_cast<int>(std::ceil(t.box.x_max)) + 3);
    const int y0 = std::max(0, static_cast<int>(std::floor(t.box.y_min)) - 3);
    const int y1 = std::min(gh - 1, static_cast<int>(std::ceil(t.box.y_max)) + 3);
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) object_cell[static_cast<size_t>(y) * gw + x] = true;
    }
  }
  for (size_t i = 0; i < centre_peaks.size(); ++i) {  // and around false-positive peaks
    if (taken[i]) continue;
    for (int y = std::max(0, centre_peaks[i].y - 3); y <= std::min(gh - 1, centre_peaks[i].y + 3); ++y) {
      for (int x = std::max(0, centre_peaks[i].x - 3); x <= std::min(gw - 1, centre_peaks[i].x + 3); ++x) {
        object_cell[static_cast<size_t>(y) * gw + x] = true;
      }
    }
  }
  for (size_t cidx = 0; cidx < object_cell.size(); ++cidx) {
    if (object_cell[cidx]) continue;
    for (int ch = 0; ch < heads.hm.channels(); ++ch) {
      s->bg_hm_sum += heads.hm.channel(ch)[cidx];
      ++s->bg_hm_cells;
    }
    for (int ch = 0; ch < heads.hm_hp.channels(); ++ch) {
      s->bg_hm_hp_sum += heads.hm_hp.channel(ch)[cidx];
      ++s->bg_hm_hp_cells;
    }
  }
}

}  // namespace

CalibrationSamples MeasureFrame(const FrameAnnotation& frame, const Heads& heads,
                                const SyntheticNetworkOptions& model, const CalibrationOptions& o) {
  const LetterboxTransform& tr = heads.transform;
  const std::vector<ObjectTarget> targets = OracleTargets(frame, tr, o.oracle);
  const int gw = tr.grid_width(), gh = tr.grid_height();
  CalibrationSamples s;
  s.frames = 1;
  std::vector<Peak> centre_peaks;
  FindPeaks(heads.hm, 0, heads.hm.channels() - 1, static_cast<float>(o.centre_threshold), 1000,
            &centre_peaks);
  std::vector<bool> taken(centre_peaks.size(), false);
  VertexPeakFinder finder{heads, o.vertex_radius, {}};
  for (int j = 0; j < kNumVertices; ++j) {
    FindPeaks(heads.hm_hp, j, j, static_cast<float>(o.vertex_threshold), 1000,
              &finder.peaks[static_cast<size_t>(j)]);
  }
  for (const ObjectTarget& t : targets) {
    const ObjectAnnotation& ann = frame.objects[static_cast<size_t>(t.object_index)];
    CentreSample c = CentreShape(t, ann, model);
    const int k = NearestPeak(centre_peaks, taken, FloorVec(t.center), o.centre_radius);
    if (k >= 0) {
      taken[static_cast<size_t>(k)] = true;
      MeasureCentrePeak(centre_peaks[static_cast<size_t>(k)], t, ann, heads, model, &c);
    }
    MeasureVertices(t, ann, finder, &c, &s);
    s.centres.push_back(c);
  }
  CountFreeVertexPeaks(finder, targets, &s);
  CountFalsePositives(centre_peaks, taken, targets, gw, gh, &s);
  MeasureBackground(heads, centre_peaks, taken, targets, gw, gh, &s);
  return s;
}

// ---------------------------------------------------------------------------
// Fitting.

namespace {

constexpr double kNormalTail3 = 0.011108996538242306;  // P(|2D standard normal| > 3) = exp(-4.5)

struct MeanSe {
  double mean = 0.0, se = 0.0, sd = 0.0;
  long long n = 0;
};

MeanSe Moments(const std::vector<double>& x) {
  MeanSe m;
  m.n = static_cast<long long>(x.size());
  if (x.empty()) return m;
  double sum = 0.0;
  for (double v : x) sum += v;
  m.mean = sum / static_cast<double>(x.size());
  double ss = 0.0;
  for (double v : x) ss += (v - m.mean) * (v - m.mean);
  m.sd = x.size() > 1 ? std::sqrt(ss / static_cast<double>(x.size() - 1)) : 0.0;
  m.se = m.sd / std::sqrt(static_cast<double>(x.size()));
  return m;
}

// RMS of zero-mean samples, sigma = sqrt(mean x^2) (the normal MLE), with a
// standard error that holds without normality and for samples correlated in
// consecutive groups of `group` (the coordinates of one object): the squares'
// group means y_b give se(sigma^2) = sd(y_b) / sqrt(B), se(sigma) = se(sigma^2) / (2 sigma)
// (for normal, independent samples this is sigma / sqrt(2n)).
MeanSe Rms(const std::vector<double>& x, size_t group = 1) {
  MeanSe m;
  m.n = static_cast<long long>(x.size());
  if (x.empty()) return m;
  double ss = 0.0;
  for (double v : x) ss += v * v;
  const double var = ss / static_cast<double>(x.size());
  m.mean = std::sqrt(var);
  std::vector<double> y;
  for (size_t b = 0; b + group <= x.size(); b += group) {
    double s = 0.0;
    for (size_t k = 0; k < group; ++k) s += x[b + k] * x[b + k];
    y.push_back(s / static_cast<double>(group));
  }
  if (y.size() < 2 || m.mean <= 0.0) {
    m.se = m.mean / std::sqrt(2.0 * static_cast<double>(x.size()));
    return m;
  }
  double sy = 0.0;
  for (double v : y) sy += (v - var) * (v - var);
  const double se_var = std::sqrt(sy / static_cast<double>(y.size() - 1) / static_cast<double>(y.size()));
  m.se = se_var / (2.0 * m.mean);
  return m;
}

// Robust scale of zero-mean samples: sigma = median |x| / 0.6745 (equal to the
// normal sigma for normal samples, and set by the bulk, not by the tail, which
// is what detection metrics at an IoU threshold depend on). Standard error by a
// bootstrap over the groups of `group` consecutive samples (one object's
// coordinates are not independent), 200 resamples, fixed seed.
MeanSe RobustSigma(const std::vector<double>& x, size_t group) {
  MeanSe m;
  m.n = static_cast<long long>(x.size());
  if (x.empty()) return m;
  auto sigma_of = [](std::vector<double> a) {
    for (double& v : a) v = std::abs(v);
    const size_t mid = a.size() / 2;
    std::nth_element(a.begin(), a.begin() + static_cast<long>(mid), a.end());
    return a[mid] / 0.6744897501960817;
  };
  m.mean = sigma_of(x);
  const size_t groups = x.size() / group;
  if (groups < 2) {
    m.se = 1.166 * m.mean / std::sqrt(static_cast<double>(x.size()));
    return m;
  }
  Rng rng(SeedFor(0, "calibrate.bootstrap", {static_cast<std::uint64_t>(x.size())}));
  std::vector<double> est;
  std::vector<double> sample;
  for (int b = 0; b < 200; ++b) {
    sample.clear();
    for (size_t g = 0; g < groups; ++g) {
      const size_t pick = rng.UniformInt(static_cast<std::uint32_t>(groups));
      sample.insert(sample.end(), x.begin() + static_cast<long>(pick * group),
                    x.begin() + static_cast<long>((pick + 1) * group));
    }
    est.push_back(sigma_of(sample));
  }
  m.se = Moments(est).sd;
  return m;
}

// MLE of the product model P(keep | x) = prod_k (1 - theta_k x_k), x_k in [0, 1],
// theta_k in [0, 1), by cyclic golden-section maximisation (the log-likelihood is
// concave in each theta_k); standard errors from the observed information
// (numerical Hessian) over the parameters with evidence.
struct ProductFit {
  std::vector<double> theta, se;
  std::vector<long long> n;  // samples with x_k > 0
};

// The log-likelihood of theta under the product model.
double ProductLogLik(const std::vector<std::vector<double>>& x, const std::vector<bool>& miss, int K,
                     const std::vector<double>& th) {
  double ll = 0.0;
  for (size_t i = 0; i < x.size(); ++i) {
    double keep = 1.0;
    for (int k = 0; k < K; ++k) keep *= 1.0 - th[static_cast<size_t>(k)] * x[i][static_cast<size_t>(k)];
    keep = std::clamp(keep, 1e-12, 1.0 - 1e-12);
    ll += miss[i] ? std::log(1.0 - keep) : std::log(keep);
  }
  return ll;
}

constexpr double kProductThetaMax = 1.0 - 1e-6;

// The maximiser of f over [0, kProductThetaMax] by 50 golden-section steps, or
// the boundary 0 where f is at least as high there.
template <typename F>
double GoldenSectionMax(const F& f) {
  double a = 0.0, b = kProductThetaMax;
  const double g = (std::sqrt(5.0) - 1.0) / 2.0;
  double c = b - g * (b - a), d = a + g * (b - a);
  double fc = f(c), fd = f(d);
  for (int it = 0; it < 50; ++it) {
    if (fc > fd) {
      b = d;
      d = c;
      fd = fc;
      c = b - g * (b - a);
      fc = f(c);
    } else {
      a = c;
      c = d;
      fc = fd;
      d = a + g * (b - a);
      fd = f(d);
    }
  }
  double best = 0.5 * (a + b);
  if (f(0.0) >= f(best)) best = 0.0;  // the boundary
  return best;
}

// Standard errors of f.theta from the observed information over the parameters
// with evidence (pseudo-inverse of the numerical Hessian).
void ProductStandardErrors(const std::vector<std::vector<double>>& x, const std::vector<bool>& miss, int K,
                           ProductFit* f) {
  const double hi = kProductThetaMax;
  std::vector<int> free;
  for (int k = 0; k < K; ++k) {
    if (f->n[static_cast<size_t>(k)] > 0) free.push_back(k);
  }
  const int m = static_cast<int>(free.size());
  if (m == 0) return;
  Eigen::MatrixXd H(m, m);
  for (int a = 0; a < m; ++a) {
    for (int b = 0; b < m; ++b) {
      const int ka = free[static_cast<size_t>(a)], kb = free[static_cast<size_t>(b)];
      auto eval = [&](double da, double db) {
        std::vector<double> th = f->theta;
        th[static_cast<size_t>(ka)] = std::clamp(th[static_cast<size_t>(ka)] + da, 0.0, hi);
        th[static_cast<size_t>(kb)] = std::clamp(th[static_cast<size_t>(kb)] + db, 0.0, hi);
        return ProductLogLik(x, miss, K, th);
      };
      const double e = 1e-4;
      H(a, b) = -(eval(e, e) - eval(e, -e) - eval(-e, e) + eval(-e, -e)) / (4.0 * e * e);
    }
  }
  // Pseudo-inverse: a direction without information gets no finite error.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H);
  Eigen::MatrixXd inv = Eigen::MatrixXd::Zero(m, m);
  const double top = es.eigenvalues().cwiseAbs().maxCoeff();
  for (int i = 0; i < m; ++i) {
    const double ev = es.eigenvalues()(i);
    if (ev > 1e-9 * std::max(1.0, top))
      inv += es.eigenvectors().col(i) * es.eigenvectors().col(i).transpose() / ev;
  }
  for (int a = 0; a < m; ++a) {
    f->se[static_cast<size_t>(free[static_cast<size_t>(a)])] = std::sqrt(std::max(0.0, inv(a, a)));
  }
}

ProductFit FitProductModel(const std::vector<std::vector<double>>& x, const std::vector<bool>& miss, int K) {
  ProductFit f;
  f.theta.assign(static_cast<size_t>(K), 0.0);
  f.se.assign(static_cast<size_t>(K), 0.0);
  f.n.assign(static_cast<size_t>(K), 0);
  for (const auto& xi : x) {
    for (int k = 0; k < K; ++k) f.n[static_cast<size_t>(k)] += xi[static_cast<size_t>(k)] > 0.0 ? 1 : 0;
  }
  if (x.empty()) return f;
  // Cyclic coordinate ascent.
  for (int sweep = 0; sweep < 30; ++sweep) {
    double moved = 0.0;
    for (int k = 0; k < K; ++k) {
      if (f.n[static_cast<size_t>(k)] == 0) continue;
      std::vector<double> th = f.theta;
      auto at = [&](double v) {
        th[static_cast<size_t>(k)] = v;
        return ProductLogLik(x, miss, K, th);
      };
      const double best = GoldenSectionMax(at);
      moved = std::max(moved, std::abs(best - f.theta[static_cast<size_t>(k)]));
      f.theta[static_cast<size_t>(k)] = best;
    }
    if (moved < 1e-7) break;
  }
  ProductStandardErrors(x, miss, K, &f);
  return f;
}

std::string Count(long long n, const char* what) { return "n = " + std::to_string(n) + " " + what; }

// The parameters FitSamples has fitted so far, by name.
struct FittedSet {
  std::map<std::string, FittedParameter> got;

  // Records a measured parameter (clamped to its range, noted if it was).
  void Set(const std::string& name, double value, double se, long long n, const std::string& method,
           const std::string& note = "") {
    const auto [lo, hi] = SyntheticParameterRange(name);
    FittedParameter p;
    p.name = name;
    p.value = p.closed_form = std::clamp(value, lo, hi);
    p.se = se;
    p.n = n;
    p.measured = true;
    p.method = method;
    p.note = note;
    if (value < lo || value > hi)
      p.note += (p.note.empty() ? "" : "; ") + std::string("clamped to the range");
    got[name] = p;
  }
};

// Centre misses: product-model MLE on (1, 1 - v, trunc, smallness).
void FitCentreMisses(const CalibrationSamples& s, FittedSet* fits) {
  std::vector<std::vector<double>> x;
  std::vector<bool> miss;
  for (const auto& c : s.centres) {
    x.push_back({1.0, 1.0 - c.visible, c.truncation, c.smallness});
    miss.push_back(!c.found);
  }
  const ProductFit f = FitProductModel(x, miss, 4);
  const char* names[4] = {"miss_base", "miss_occluded", "miss_truncated", "miss_small"};
  const char* what[4] = {"objects", "objects with v < 1", "truncated objects", "small objects"};
  for (int k = 0; k < 4; ++k) {
    if (f.n[static_cast<size_t>(k)] >= 5) {
      fits->Set(names[k], f.theta[static_cast<size_t>(k)], f.se[static_cast<size_t>(k)],
                f.n[static_cast<size_t>(k)],
                "Bernoulli MLE of the miss formula (" + Count(f.n[static_cast<size_t>(k)], what[k]) + ")");
    }
  }
}

// Confidence: least squares of the found peaks' height on (1, 1 - v).
void FitConfidence(const CalibrationSamples& s, FittedSet* fits) {
  std::vector<const CentreSample*> found;
  for (const auto& c : s.centres) {
    if (c.found) found.push_back(&c);
  }
  const long long n = static_cast<long long>(found.size());
  long long occluded = 0;
  for (const auto* c : found) occluded += (1.0 - c->visible) > 0.05 ? 1 : 0;
  if (n >= 5) {
    const bool with_occ = occluded >= 5;
    const int p = with_occ ? 2 : 1;
    Eigen::MatrixXd X(n, p);
    Eigen::VectorXd y(n);
    for (long long i = 0; i < n; ++i) {
      X(i, 0) = 1.0;
      if (with_occ) X(i, 1) = -(1.0 - found[static_cast<size_t>(i)]->visible);
      y(i) = found[static_cast<size_t>(i)]->score;
    }
    const Eigen::MatrixXd XtX = X.transpose() * X;
    const Eigen::VectorXd beta = XtX.ldlt().solve(X.transpose() * y);
    const Eigen::VectorXd r = y - X * beta;
    const double dof = static_cast<double>(std::max<long long>(1, n - p));
    const double sigma = std::sqrt(r.squaredNorm() / dof);
    const Eigen::MatrixXd cov = sigma * sigma * XtX.inverse();
    std::vector<double> resid(r.data(), r.data() + r.size());
    const double sigma_se = Rms(resid).se;  // without assuming normal residuals
    fits->Set(
        "score_mean", beta(0), std::sqrt(cov(0, 0)), n,
        "least squares of the found centre peaks' height on (1, 1 - v) (" + Count(n, "found objects") + ")");
    if (with_occ) {
      fits->Set("score_occluded", beta(1), std::sqrt(cov(1, 1)), occluded,
                "least squares, slope on 1 - v (" + Count(occluded, "found objects with v < 0.95") + ")");
    }
    fits->Set("score_sigma", sigma, sigma_se, n, "residual standard deviation of that fit");
  }
}

// Centre position and box size.
void FitCentreAndBox(const CalibrationSamples& s, FittedSet* fits) {
  std::vector<double> ce, wh;
  for (const auto& c : s.centres) {
    if (!c.found) continue;
    ce.push_back(c.centre_error.x());
    ce.push_back(c.centre_error.y());
    if (c.wh_valid) {
      wh.push_back(c.log_wh_error.x());
      wh.push_back(c.log_wh_error.y());
    }
  }
  if (ce.size() >= 10) {
    const MeanSe m = RobustSigma(ce, 2);
    fits->Set("center_sigma", m.mean, m.se, m.n / 2,
              "median |decoded centre error| / 0.6745 per axis (robust normal sigma; bootstrap se)");
  }
  if (wh.size() >= 10) {
    const MeanSe m = Rms(wh, 2);
    fits->Set("wh_sigma", m.mean, m.se, m.n / 2, "RMS of log(predicted / true wh) per axis");
  }
}

// Displacement.
void FitDisplacement(const CalibrationSamples& s, FittedSet* fits) {
  std::vector<double> d;
  for (const auto& c : s.centres) {
    if (!c.found) continue;
    for (const Vec2& e : c.disp_error) {
      d.push_back(e.x());
      d.push_back(e.y());
    }
  }
  if (d.size() >= 16 * 5) {
    const MeanSe m = RobustSigma(d, 16);
    fits->Set("disp_sigma", m.mean, m.se, m.n / 16,
              "median |hps at the found peak - exact offset| / size / 0.6745 per axis and keypoint (robust "
              "normal sigma, "
              "nearer of the two yaw assignments; bootstrap se over objects)");
  }
}

// Vertex heatmaps: the missing-peak product model on the corner flags, and the
// peak position error.
void FitVertexMisses(const CalibrationSamples& s, FittedSet* fits) {
  std::vector<std::vector<double>> x;
  std::vector<bool> miss;
  std::vector<double> err;
  for (const auto& v : s.vertices) {
    x.push_back({1.0, v.occluded ? 1.0 : 0.0, v.self_occluded ? 1.0 : 0.0, v.unsupported ? 1.0 : 0.0});
    miss.push_back(!v.found);
    if (!v.found) continue;
    err.push_back(v.error.x());
    err.push_back(v.error.y());
  }
  // A flag every corner has cannot be told apart from the base rate: it is
  // left out of the fit (0, the base rate takes it).
  const long long nv = static_cast<long long>(x.size());
  std::vector<bool> confounded(4, false);
  {
    std::vector<long long> count(4, 0);
    for (const auto& xi : x) {
      for (int k = 1; k < 4; ++k) count[static_cast<size_t>(k)] += xi[static_cast<size_t>(k)] > 0.0 ? 1 : 0;
    }
    for (int k = 1; k < 4; ++k) {
      if (count[static_cast<size_t>(k)] == nv && nv > 0) {
        confounded[static_cast<size_t>(k)] = true;
        for (auto& xi : x) xi[static_cast<size_t>(k)] = 0.0;
      }
    }
  }
  const ProductFit f = FitProductModel(x, miss, 4);
  const char* names[4] = {"missing_base", "missing_occluded", "missing_self_occluded", "missing_unsupported"};
  const char* what[4] = {"corners with a target", "occluded corners", "self-occluded corners",
                         "unsupported corners"};
  for (int k = 0; k < 4; ++k) {
    if (confounded[static_cast<size_t>(k)]) {
      fits->Set(names[k], 0.0, 0.0, nv, "not separable from missing_base",
                std::string("every corner is ") +
                    (k == 3   ? "unsupported"
                     : k == 2 ? "self-occluded"
                              : "occluded") +
                    ": set to 0, missing_base holds its rate");
      fits->got[names[k]].measured = false;
      continue;
    }
    if (f.n[static_cast<size_t>(k)] >= 5) {
      fits->Set(names[k], f.theta[static_cast<size_t>(k)], f.se[static_cast<size_t>(k)],
                f.n[static_cast<size_t>(k)],
                "Bernoulli MLE of the keep formula (" + Count(f.n[static_cast<size_t>(k)], what[k]) + ")");
    }
  }
  if (err.size() >= 10) {
    const MeanSe m = RobustSigma(err, 2);
    fits->Set(
        "vertex_sigma", m.mean, m.se, m.n / 2,
        "median |found vertex peak position (cell + hp_offset) - corner| / 0.6745 per axis (robust normal "
        "sigma)");
  }
}

// Vertex heatmaps: the heights of the found peaks.
void FitVertexHeights(const CalibrationSamples& s, const SyntheticNetworkOptions& base,
                      double vertex_threshold, FittedSet* fits) {
  std::vector<double> unflagged_h, flagged_h;
  for (const auto& v : s.vertices) {
    if (!v.found) continue;
    const bool flagged = v.occluded || v.self_occluded || v.unsupported;
    (flagged ? flagged_h : unflagged_h).push_back(v.height);
  }
  // Heights of the found peaks, by moments. Peaks below the threshold count
  // as missing here and in the simulation alike, so the correction rounds
  // (Calibrate) absorb the truncation.
  (void)vertex_threshold;
  const MeanSe u = Moments(unflagged_h);
  const MeanSe fl = Moments(flagged_h);
  auto deviations = [](const std::vector<double>& h, double mean, double scale) {
    std::vector<double> dev;
    for (double v : h) dev.push_back((v - mean) / scale);
    return dev;
  };
  if (u.n >= 5) {
    fits->Set("vertex_score_mean", u.mean, u.se, u.n, "mean height of the found unflagged vertex peaks");
    fits->Set("vertex_score_sigma", u.sd, Rms(deviations(unflagged_h, u.mean, 1.0)).se, u.n,
              "their standard deviation");
    if (fl.n >= 5 && u.mean > 0.0) {
      const double ratio = fl.mean / u.mean;
      const double se =
          ratio * std::sqrt(std::pow(fl.se / std::max(1e-12, fl.mean), 2) + std::pow(u.se / u.mean, 2));
      fits->Set("weak_factor", ratio, se, fl.n,
                "mean height of found flagged peaks / mean height of unflagged ones");
    }
  } else if (fl.n >= 5) {
    // Only flagged corners (every cuboid corner of a round object is unsupported):
    // height = vertex_score_mean * weak_factor cannot be split; weak_factor keeps
    // the base value (1 if that would need a mean above 1).
    const double wf = fl.mean / std::max(1e-9, base.weak_factor) <= 1.0 ? base.weak_factor : 1.0;
    const std::string note = "no unflagged corners: weak_factor fixed at " + std::to_string(wf).substr(0, 4);
    fits->Set("vertex_score_mean", fl.mean / wf, fl.se / wf, fl.n,
              "mean height of the found flagged vertex peaks / weak_factor", note);
    fits->Set("vertex_score_sigma", fl.sd / wf, Rms(deviations(flagged_h, fl.mean, wf)).se, fl.n,
              "their standard deviation / weak_factor", note);
  }
}

// Vertex heatmaps: peaks of the corners outside the image (inside the grid).
void FitOutsidePeaks(const CalibrationSamples& s, FittedSet* fits) {
  long long out_found = 0;
  for (bool b : s.outside) out_found += b ? 1 : 0;
  const long long n_out = static_cast<long long>(s.outside.size());
  if (n_out >= 5) {
    const double p = static_cast<double>(out_found) / static_cast<double>(n_out);
    fits->Set("outside_peak", p, std::sqrt(std::max(p * (1 - p), 1.0 / n_out) / static_cast<double>(n_out)),
              n_out, "fraction of corners outside the image (inside the grid) with a vertex peak (binomial)");
  }
}

// Relative dims: (e_x, e_z) ~ N(0, sigma^2 C), C = [[mx^2+my^2, my^2], [my^2, mz^2+my^2]].
void FitDims(const CalibrationSamples& s, FittedSet* fits) {
  double q = 0.0;
  long long n = 0;
  for (const auto& c : s.centres) {
    if (!c.found || !c.dims_valid) continue;
    const double mx = c.dims_thin.x(), my = c.dims_thin.y(), mz = c.dims_thin.z();
    Eigen::Matrix2d C;
    C << mx * mx + my * my, my * my, my * my, mz * mz + my * my;
    const Eigen::Vector2d e(c.dims_log_error.x(), c.dims_log_error.y());
    q += e.dot(C.inverse() * e);
    ++n;
  }
  if (n >= 5) {
    const double sigma = std::sqrt(q / (2.0 * static_cast<double>(n)));
    fits->Set("dims_sigma", sigma, sigma / std::sqrt(4.0 * static_cast<double>(n)), n,
              "MLE of the dims log-error scale with the model's thin-axis factors (dims_thin_power fixed)");
  }
}

// Yaw flips.
void FitYawFlips(const CalibrationSamples& s, FittedSet* fits) {
  long long q = 0, flipped = 0, hm_flipped = 0;
  for (const auto& c : s.centres) {
    if (!c.found || !c.yaw_qualifies) continue;
    ++q;
    if (c.yaw_flipped) {
      ++flipped;
      hm_flipped += c.heatmap_flip_votes > 0 ? 1 : 0;
    }
  }
  if (q >= 5) {
    const double p = static_cast<double>(flipped) / static_cast<double>(q);
    fits->Set("yaw_flip", p, std::sqrt(std::max(p * (1 - p), 1.0 / q) / static_cast<double>(q)), q,
              "fraction of found near-square objects whose displacement set is nearer the 180-degree-flipped "
              "one");
    if (flipped >= 5) {
      const double ph = static_cast<double>(hm_flipped) / static_cast<double>(flipped);
      fits->Set("yaw_flip_heatmap", ph,
                std::sqrt(std::max(ph * (1 - ph), 1.0 / flipped) / static_cast<double>(flipped)), flipped,
                "fraction of those whose vertex peaks follow the flipped corners");
    }
  }
}

// False positives.
void FitFalsePositives(const CalibrationSamples& s, FittedSet* fits) {
  if (s.frames > 0) {
    long long total = 0;
    for (int c : s.fp_per_frame) total += c;
    const double lambda = static_cast<double>(total) / static_cast<double>(s.frames);
    fits->Set(
        "fp_rate", lambda, std::sqrt(std::max(lambda, 1.0 / s.frames) / static_cast<double>(s.frames)),
        s.frames,
        "mean count of unmatched centre peaks per frame (Poisson MLE, " + Count(s.frames, "frames") + ")");
    const long long nfp = static_cast<long long>(s.fp_scores.size());
    if (nfp >= 5) {
      const MeanSe m = Moments(s.fp_scores);
      const double half = std::sqrt(3.0) * m.sd;  // U(a, b): mean (a+b)/2, sd (b-a)/sqrt(12)
      fits->Set("fp_score_min", m.mean - half,
                std::sqrt(m.se * m.se + 0.5 * half * half / static_cast<double>(nfp)), nfp,
                "uniform fit by moments: mean - sqrt(3) sd of the false positives' heights");
      fits->Set("fp_score_max", m.mean + half,
                std::sqrt(m.se * m.se + 0.5 * half * half / static_cast<double>(nfp)), nfp,
                "uniform fit by moments: mean + sqrt(3) sd");
      const double area = s.near_area_sum / static_cast<double>(nfp);
      const double pn = static_cast<double>(s.fp_near) / static_cast<double>(nfp);
      if (area < 0.95) {
        const double f = (pn - area) / (1.0 - area);
        fits->Set(
            "fp_near_object", f,
            std::sqrt(std::max(pn * (1 - pn), 1.0 / nfp) / static_cast<double>(nfp)) / (1.0 - area), nfp,
            "fraction within 1.5 sizes of an object, corrected for the uniform ones landing there by chance");
      }
    }
  }
}

// Background.
void FitBackground(const CalibrationSamples& s, FittedSet* fits) {
  if (s.bg_hm_cells >= 100) {
    const double a = 2.0 * s.bg_hm_sum / static_cast<double>(s.bg_hm_cells);
    fits->Set("heatmap_noise", a, a / std::sqrt(3.0 * static_cast<double>(s.frames)), s.frames,
              "twice the mean hm value away from objects (uniform background U(0, a)); se per frame");
  }
}

}  // namespace

CalibrationFit FitSamples(const CalibrationSamples& s, const SyntheticNetworkOptions& base,
                          double vertex_threshold) {
  CalibrationFit fit;
  fit.options = base;
  FittedSet fits;
  FitCentreMisses(s, &fits);
  FitConfidence(s, &fits);
  FitCentreAndBox(s, &fits);
  FitDisplacement(s, &fits);
  FitVertexMisses(s, &fits);
  FitVertexHeights(s, base, vertex_threshold, &fits);
  FitOutsidePeaks(s, &fits);
  FitDims(s, &fits);
  FitYawFlips(s, &fits);
  FitFalsePositives(s, &fits);
  FitBackground(s, &fits);
  const std::map<std::string, FittedParameter>& got = fits.got;

  // Assemble in table order.
  for (const std::string& name : SyntheticErrorParameterNames()) {
    auto it = got.find(name);
    FittedParameter p;
    if (it != got.end()) {
      p = it->second;  // measured, or set without a measurement (a confounded flag: 0)
      SetSyntheticParameter(&fit.options, name, p.value);
    } else {
      p.name = name;
      p.value = p.closed_form = GetSyntheticParameter(base, name);
      p.measured = false;
      p.method = "base preset";
      if (name == "small_size" || name == "score_min" || name == "dims_thin_power" ||
          name == "yaw_flip_tolerance") {
        p.note = "a shape setting the measurement is conditioned on, not fitted";
      } else {
        p.note = "too few samples in the calibration frames";
      }
    }
    fit.parameters.push_back(p);
  }
  if (fit.options.fp_score_max < fit.options.fp_score_min)
    std::swap(fit.options.fp_score_min, fit.options.fp_score_max);
  fit.diagnostics = MeasureDiagnostics(s, fit);
  return fit;
}

namespace {

// Appends one diagnostic (defined with at least min_n samples).
void AddDiagnostic(std::vector<DiagnosticStatistic>* out, const std::string& name, const std::string& what,
                   const MeanSe& m, long long min_n = 10) {
  DiagnosticStatistic d;
  d.name = name;
  d.what = what;
  d.real = m.mean;
  d.real_se = m.se;
  d.n = m.n;
  d.defined = m.n >= min_n;
  out->push_back(d);
}

// k of n as a proportion with its binomial standard error (floored at 1/n).
MeanSe Proportion(long long k, long long n) {
  MeanSe m;
  m.n = n;
  if (n == 0) return m;
  m.mean = static_cast<double>(k) / static_cast<double>(n);
  m.se = std::sqrt(std::max(m.mean * (1 - m.mean), 1.0 / n) / static_cast<double>(n));
  return m;
}

// The errors of the found centres the diagnostics read.
struct CentreErrors {
  std::vector<double> bx, by, bw, bh, dx, dz;
  std::array<std::vector<double>, 3> disp_by_size;  // size < 12, 12 to 24, 24 up
  std::vector<double> disp_unflagged, disp_flagged;
  long long tail = 0, tail_n = 0;    // displacement errors beyond 3 disp_sigma, of all
  long long nq = 0, nq_flipped = 0;  // objects that are not near-square, of them flipped
};

CentreErrors CollectCentreErrors(const CalibrationSamples& s, double disp_sigma) {
  CentreErrors e;
  for (const auto& c : s.centres) {
    if (!c.found) continue;
    e.bx.push_back(c.centre_error.x());
    e.by.push_back(c.centre_error.y());
    if (c.wh_valid) {
      e.bw.push_back(c.log_wh_error.x());
      e.bh.push_back(c.log_wh_error.y());
    }
    if (c.dims_valid) {
      e.dx.push_back(c.dims_log_error.x());
      e.dz.push_back(c.dims_log_error.y());
    }
    const int bin = c.size < 12 ? 0 : c.size < 24 ? 1 : 2;
    for (int j = 0; j < kNumVertices; ++j) {
      const Vec2& d = c.disp_error[static_cast<size_t>(j)];
      e.disp_by_size[static_cast<size_t>(bin)].push_back(d.x());
      e.disp_by_size[static_cast<size_t>(bin)].push_back(d.y());
      auto& v = c.corner_flagged[static_cast<size_t>(j)] ? e.disp_flagged : e.disp_unflagged;
      v.push_back(d.x());
      v.push_back(d.y());
      e.tail += d.norm() > 3.0 * disp_sigma ? 1 : 0;
      ++e.tail_n;
    }
    if (!c.yaw_qualifies) {
      ++e.nq;
      e.nq_flipped += c.yaw_flipped ? 1 : 0;
    }
  }
  return e;
}

// RMS of x in groups of `group` values, counted in groups.
MeanSe GroupRms(const std::vector<double>& x, size_t group) {
  MeanSe m = Rms(x, group);
  m.n /= static_cast<long long>(group);
  return m;
}

// The displacement RMS by object size and corner flags, overall, and the centre RMS.
void AddDisplacementDiagnostics(const CentreErrors& e, std::vector<DiagnosticStatistic>* out) {
  const char* size_names[3] = {"disp_sigma_size_below_12", "disp_sigma_size_12_to_24",
                               "disp_sigma_size_24_up"};
  for (int b = 0; b < 3; ++b) {
    AddDiagnostic(
        out, size_names[b],
        "displacement RMS / size for objects of that size (grid cells): the model scales with size alone",
        GroupRms(e.disp_by_size[static_cast<size_t>(b)], 16));
  }
  AddDiagnostic(out, "disp_sigma_unflagged_corners", "displacement RMS / size at visible, supported corners",
                GroupRms(e.disp_unflagged, 2));
  AddDiagnostic(out, "disp_sigma_flagged_corners",
                "displacement RMS / size at occluded, self-occluded or unsupported corners "
                "(the model does not depend on the flags)",
                GroupRms(e.disp_flagged, 2));
  std::vector<double> all;
  for (const auto& v : e.disp_by_size) all.insert(all.end(), v.begin(), v.end());
  AddDiagnostic(out, "disp_rms",
                "displacement RMS / size (normal errors: equal to disp_sigma; larger: a heavy tail)",
                GroupRms(all, 16));
  std::vector<double> ce;
  for (size_t i = 0; i < e.bx.size(); ++i) {
    ce.push_back(e.bx[i]);
    ce.push_back(e.by[i]);
  }
  AddDiagnostic(out, "centre_rms", "decoded centre error RMS per axis (normal errors: equal to center_sigma)",
                GroupRms(ce, 2));
}

// Common-mode share of the displacement error: |mean over the 8 keypoints|^2
// relative to the mean |error|^2; independent errors give 1/8.
MeanSe DispCommonFraction(const CalibrationSamples& s) {
  std::vector<double> common, total;
  for (const auto& c : s.centres) {
    if (!c.found) continue;
    Vec2 mean = Vec2::Zero();
    double sq = 0.0;
    for (const Vec2& e : c.disp_error) {
      mean += e / kNumVertices;
      sq += e.squaredNorm() / kNumVertices;
    }
    common.push_back(mean.squaredNorm());
    total.push_back(sq);
  }
  MeanSe m;
  m.n = static_cast<long long>(common.size());
  if (m.n >= 2) {
    const MeanSe a = Moments(common), b = Moments(total);
    m.mean = a.mean / std::max(1e-12, b.mean);
    m.se = m.mean * std::sqrt(std::pow(a.se / std::max(1e-12, a.mean), 2) +
                              std::pow(b.se / std::max(1e-12, b.mean), 2));
  }
  return m;
}

// Vertex peaks above the threshold near no corner, per frame (Poisson).
MeanSe VertexFalsePeaks(const CalibrationSamples& s) {
  MeanSe m;
  m.n = s.frames;
  if (s.frames > 0) {
    m.mean = static_cast<double>(s.vertex_peaks_free) / static_cast<double>(s.frames);
    m.se = std::sqrt(std::max(m.mean, 1.0 / s.frames) / static_cast<double>(s.frames));
  }
  return m;
}

// The vertex peak position RMS at unflagged and at flagged corners.
void AddVertexDiagnostics(const CalibrationSamples& s, std::vector<DiagnosticStatistic>* out) {
  std::vector<double> unflagged, flagged;
  for (const auto& v : s.vertices) {
    if (!v.found) continue;
    auto& t = (v.occluded || v.self_occluded || v.unsupported) ? flagged : unflagged;
    t.push_back(v.error.x());
    t.push_back(v.error.y());
  }
  AddDiagnostic(out, "vertex_sigma_unflagged", "vertex peak position RMS at unflagged corners (grid cells)",
                GroupRms(unflagged, 2));
  AddDiagnostic(out, "vertex_sigma_flagged",
                "vertex peak position RMS at flagged corners (the model uses one sigma)",
                GroupRms(flagged, 2));
}

// Twice the mean hm_hp value away from objects (uniform background U(0, a)).
MeanSe HmHpNoise(const CalibrationSamples& s) {
  MeanSe m;
  m.n = s.frames;
  if (s.bg_hm_hp_cells > 0 && s.frames > 0) {
    m.mean = 2.0 * s.bg_hm_hp_sum / static_cast<double>(s.bg_hm_hp_cells);
    m.se = m.mean / std::sqrt(3.0 * static_cast<double>(s.frames));
  }
  return m;
}

// Variance / mean of the false-positive count per frame.
MeanSe FpDispersion(const CalibrationSamples& s) {
  MeanSe m;
  m.n = s.frames;
  if (s.frames > 1) {
    std::vector<double> c(s.fp_per_frame.begin(), s.fp_per_frame.end());
    const MeanSe cm = Moments(c);
    m.mean = cm.mean > 0 ? cm.sd * cm.sd / cm.mean : 1.0;
    m.se = std::sqrt(2.0 / static_cast<double>(s.frames - 1));
  }
  return m;
}

}  // namespace

std::vector<DiagnosticStatistic> MeasureDiagnostics(const CalibrationSamples& s, const CalibrationFit& fit) {
  std::vector<DiagnosticStatistic> out;
  const double ds = std::max(1e-9, GetSyntheticParameter(fit.options, "disp_sigma"));
  const CentreErrors e = CollectCentreErrors(s, ds);
  AddDiagnostic(&out, "centre_bias_x", "mean decoded centre error along x (grid cells); the model has none",
                Moments(e.bx));
  AddDiagnostic(&out, "centre_bias_y", "mean decoded centre error along y (grid cells); the model has none",
                Moments(e.by));
  AddDiagnostic(&out, "wh_log_bias_w", "mean log(predicted / true box width); the model has none",
                Moments(e.bw));
  AddDiagnostic(&out, "wh_log_bias_h", "mean log(predicted / true box height); the model has none",
                Moments(e.bh));
  AddDisplacementDiagnostics(e, &out);
  AddDiagnostic(&out, "disp_common_fraction",
                "share of the displacement error common to an object's 8 keypoints (independent: 0.125)",
                DispCommonFraction(s));
  AddDiagnostic(
      &out, "vertex_false_peaks",
      "hm_hp peaks above the vertex threshold near no corner, per frame (the model has no such term)",
      VertexFalsePeaks(s));
  AddDiagnostic(&out, "disp_tail_3sigma",
                "fraction of displacement errors beyond 3 disp_sigma (normal: 0.011)",
                Proportion(e.tail, e.tail_n));
  (void)kNormalTail3;
  AddDiagnostic(&out, "yaw_flip_not_square",
                "flip rate of objects that are not near-square (the model flips none)",
                Proportion(e.nq_flipped, e.nq));
  AddDiagnostic(&out, "dims_log_bias_x", "mean log error of the relative dim x/y; the model has none",
                Moments(e.dx));
  AddDiagnostic(&out, "dims_log_bias_z", "mean log error of the relative dim z/y; the model has none",
                Moments(e.dz));
  AddVertexDiagnostics(s, &out);
  AddDiagnostic(&out, "heatmap_noise_hm_hp",
                "twice the mean hm_hp value away from objects (the model uses heatmap_noise for both)",
                HmHpNoise(s));
  AddDiagnostic(&out, "fp_dispersion", "variance / mean of the false-positive count per frame (Poisson: 1)",
                FpDispersion(s));
  return out;
}

// ---------------------------------------------------------------------------
// Calibration with simulation-based bias correction.

namespace {

CalibrationSamples SimulateAndMeasure(const SyntheticNetworkOptions& net,
                                      const std::vector<FrameAnnotation>& frames,
                                      const std::vector<LetterboxTransform>& transforms,
                                      const CalibrationOptions& o) {
  std::vector<CalibrationSamples> per(frames.size());
  const SyntheticNetwork network(net);
  ParallelFor(static_cast<long long>(frames.size()), o.threads, [&](long long n) {
    const size_t i = static_cast<size_t>(n);
    per[i] = MeasureFrame(frames[i], network.Run(frames[i], transforms[i]), net, o);
  });
  CalibrationSamples all;
  for (const auto& p : per) all.Append(p);
  return all;
}

}  // namespace

namespace {

// Fits o.simulation_repeats synthetic passes of the network `at` (seeds of
// `round`): the mean closed-form estimate per parameter, and (diag non-null)
// the mean diagnostics with the standard error of that mean.
void SimulateFits(const SyntheticNetworkOptions& at, int round, const std::vector<FrameAnnotation>& frames,
                  const std::vector<LetterboxTransform>& transforms, const CalibrationOptions& o,
                  std::map<std::string, double>* mean_estimate, std::vector<DiagnosticStatistic>* diag) {
  std::map<std::string, double> sum;
  std::vector<std::vector<DiagnosticStatistic>> diags;
  for (int rep = 0; rep < o.simulation_repeats; ++rep) {
    SyntheticNetworkOptions net = at;
    net.seed = 1000003ULL * static_cast<std::uint64_t>(round + 1) + static_cast<std::uint64_t>(rep);
    const CalibrationSamples sim = SimulateAndMeasure(net, frames, transforms, o);
    const CalibrationFit f = FitSamples(sim, at, o.vertex_threshold);
    for (const auto& p : f.parameters) sum[p.name] += p.closed_form;
    diags.push_back(f.diagnostics);
  }
  for (auto& [k, v] : sum) (*mean_estimate)[k] = v / o.simulation_repeats;
  if (diag == nullptr) return;
  *diag = diags.front();
  for (size_t i = 0; i < diag->size(); ++i) {
    std::vector<double> vals;
    for (const auto& d : diags) vals.push_back(d[i].real);
    const MeanSe m = Moments(vals);
    (*diag)[i].real = m.mean;
    // The spread of one repeat around its mean estimates one repeat's error; the mean's is smaller.
    double se = 0.0;
    for (const auto& d : diags) se += d[i].real_se;
    (*diag)[i].real_se =
        se / static_cast<double>(diags.size()) / std::sqrt(static_cast<double>(diags.size()));
    (*diag)[i].defined = diags.front()[i].defined;
  }
}

}  // namespace

CalibrationResult Calibrate(const CalibrationSamples& real, const std::vector<FrameAnnotation>& frames,
                            const std::vector<LetterboxTransform>& transforms, const CalibrationOptions& o) {
  o.Check();
  CPSIM_CHECK(frames.size() == transforms.size(), "one transform per frame");
  const SyntheticNetworkOptions base = [&] {
    SyntheticNetworkOptions b = SyntheticPreset(o.base);
    b.oracle = o.oracle;
    return b;
  }();
  CalibrationResult result;
  result.real = real;
  result.objects = static_cast<long long>(real.centres.size());
  const CalibrationFit closed = FitSamples(real, base, o.vertex_threshold);
  std::vector<std::string> measured;
  for (const auto& p : closed.parameters) {
    if (p.measured) measured.push_back(p.name);
  }
  auto clamp_param = [](const std::string& name, double v) {
    const auto [lo, hi] = SyntheticParameterRange(name);
    return std::clamp(v, lo, hi);
  };
  SyntheticNetworkOptions theta = closed.options;
  for (int round = 0; round < o.refine_rounds; ++round) {
    std::map<std::string, double> est;
    SimulateFits(theta, round, frames, transforms, o, &est, nullptr);
    for (const std::string& name : measured) {
      const double real_value = [&] {
        for (const auto& p : closed.parameters) {
          if (p.name == name) return p.closed_form;
        }
        return 0.0;
      }();
      SetSyntheticParameter(&theta, name,
                            clamp_param(name, GetSyntheticParameter(theta, name) + real_value - est[name]));
    }
    if (theta.fp_score_max < theta.fp_score_min) std::swap(theta.fp_score_min, theta.fp_score_max);
  }
  // Final check pass: the calibrated network measured like the real one.
  std::map<std::string, double> est;
  std::vector<DiagnosticStatistic> model_diag;
  SimulateFits(theta, o.refine_rounds, frames, transforms, o, &est, &model_diag);
  result.fit = closed;
  result.fit.options = theta;
  const double inflate = std::sqrt(1.0 + 1.0 / o.simulation_repeats);
  for (auto& p : result.fit.parameters) {
    if (!p.measured) continue;
    p.value = GetSyntheticParameter(theta, p.name);
    if (o.refine_rounds > 0) p.se *= inflate;
    const double se = std::max(p.se, 1e-12);
    result.residual.emplace_back(p.name, (p.closed_form - est[p.name]) / se);
  }
  // Diagnostics: the real ones with the model's side from the final simulation.
  result.fit.diagnostics =
      MeasureDiagnostics(real, closed);  // thresholds from the closed form, as the simulation's
  for (size_t i = 0; i < result.fit.diagnostics.size() && i < model_diag.size(); ++i) {
    auto& d = result.fit.diagnostics[i];
    d.model = model_diag[i].real;
    d.model_se = model_diag[i].real_se;
    d.defined = d.defined && model_diag[i].defined;
  }
  return result;
}

// ---------------------------------------------------------------------------
// Outputs.

namespace {

std::string Sig(double v, int digits = 4) { return v == 0.0 ? "0" : FormatNumber(v, digits); }

// Rounds to 4 significant digits (what the preset file stores).
double Round4(double v) {
  if (v == 0.0 || !std::isfinite(v)) return v;
  const double e = std::floor(std::log10(std::abs(v)));
  const double f = std::pow(10.0, 3.0 - e);
  return std::round(v * f) / f;
}

}  // namespace

SyntheticPresetFile CalibrationPreset(const CalibrationResult& r, const std::string& description) {
  SyntheticPresetFile p;
  p.description = description;
  p.options = r.fit.options;
  for (const auto& fp : r.fit.parameters) {
    const auto [lo, hi] = SyntheticParameterRange(fp.name);
    const double v = std::clamp(Round4(GetSyntheticParameter(r.fit.options, fp.name)), lo, hi);
    SetSyntheticParameter(&p.options, fp.name, v);
    p.listed.push_back(fp.name);
    if (fp.measured) {
      p.uncertainty.emplace_back(fp.name, Round4(fp.se));
      p.comments.emplace_back(
          fp.name, "fitted, n = " + std::to_string(fp.n) + " (closed form " + Sig(fp.closed_form) + ")");
    } else {
      p.comments.emplace_back(fp.name, "not measured: " + fp.note);
    }
  }
  if (p.options.fp_score_max < p.options.fp_score_min) p.options.fp_score_max = p.options.fp_score_min;
  p.options.seed = 0;
  p.options.oracle = OracleOptions{};
  return p;
}

std::string CalibrationReportMarkdown(const CalibrationResult& r, const std::string& title) {
  std::ostringstream os;
  os << "## " << title << "\n\n";
  os << r.real.frames << " frames, " << r.objects << " target objects, " << r.real.vertices.size()
     << " corners with a vertex target.\n\n";
  os << "### Fitted parameters\n\n";
  os << "| parameter | value | ± se | closed form | n | (closed form − simulated) / se | how "
        "|\n|---|---|---|---|---|---|---|\n";
  for (const auto& p : r.fit.parameters) {
    std::string resid = "";
    for (const auto& [k, v] : r.residual) {
      if (k == p.name) resid = Sig(v, 2);
    }
    if (p.measured) {
      os << "| `" << p.name << "` | " << Sig(p.value) << " | " << Sig(p.se, 2) << " | " << Sig(p.closed_form)
         << " | " << p.n << " | " << resid << " | " << p.method << (p.note.empty() ? "" : " (" + p.note + ")")
         << " |\n";
    } else {
      os << "| `" << p.name << "` | " << Sig(p.value) << " | – | – | – | – | not measured (" << p.note << ")"
         << (p.method == "base preset" ? ": base preset" : "") << " |\n";
    }
  }
  os << "\n### Statistics the model fixes or has no term for\n\n";
  os << "Measured on the real heads and on the calibrated synthetic network's heads of the same frames "
        "(verdict: differs when they are more than 3 combined standard errors apart).\n\n";
  os << "| statistic | real | calibrated model | n | verdict | what |\n|---|---|---|---|---|---|\n";
  for (const auto& d : r.fit.diagnostics) {
    os << "| `" << d.name << "` | ";
    if (d.defined) {
      os << Sig(d.real) << " ± " << Sig(d.real_se, 2) << " | " << Sig(d.model) << " ± " << Sig(d.model_se, 2)
         << " | " << d.n << " | " << (d.Differs() ? "**differs: not expressed by the model**" : "consistent");
    } else {
      os << "– | – | " << d.n << " | too few samples";
    }
    os << " | " << d.what << " |\n";
  }
  std::vector<std::string> differing;
  for (const auto& d : r.fit.diagnostics) {
    if (d.Differs()) differing.push_back(d.name);
  }
  os << "\n";
  if (differing.empty()) {
    os << "Every statistic above is consistent with the calibrated model.\n";
  } else {
    os << "The real network shows errors the model has no term for: ";
    for (size_t i = 0; i < differing.size(); ++i) os << (i ? ", " : "") << "`" << differing[i] << "`";
    os << ".\n";
  }
  return os.str();
}

OrderedJson CalibrationReportJson(const CalibrationResult& r) {
  OrderedJson j;
  j["format"] = "cpsim-calibration";
  j["version"] = 1;
  j["frames"] = r.real.frames;
  j["objects"] = r.objects;
  j["parameters"] = OrderedJson::array();
  for (const auto& p : r.fit.parameters) {
    OrderedJson q;
    q["name"] = p.name;
    q["value"] = p.value;
    q["measured"] = p.measured;
    q["se"] = p.se;
    q["closed_form"] = p.closed_form;
    q["n"] = p.n;
    q["method"] = p.method;
    q["note"] = p.note;
    j["parameters"].push_back(q);
  }
  j["diagnostics"] = OrderedJson::array();
  for (const auto& d : r.fit.diagnostics) {
    OrderedJson q;
    q["name"] = d.name;
    q["what"] = d.what;
    q["defined"] = d.defined;
    q["real"] = d.real;
    q["real_se"] = d.real_se;
    q["model"] = d.model;
    q["model_se"] = d.model_se;
    q["n"] = d.n;
    q["differs"] = d.Differs();
    j["diagnostics"].push_back(q);
  }
  return j;
}

}  // namespace cpsim
