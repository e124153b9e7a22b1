#include "pipeline/calibrate/calibrate_datasets.h"

#include <opencv2/core.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/image_io.h"
#include "pipeline/core/parallel.h"

namespace cpsim {

DatasetCalibration CalibrateDatasets(const std::vector<DatasetIndex>& datasets, const std::string& data_name,
                                     const HeadSource& source, long long frames_per_dataset,
                                     const CalibrationOptions& options) {
  struct Ref {
    const DatasetIndex* ds;
    long long frame;
  };
  std::vector<Ref> refs;
  for (const auto& ds : datasets) {
    long long taken = 0;
    for (long long f : ds.frames) {
      if (frames_per_dataset > 0 && taken >= frames_per_dataset) break;
      refs.push_back({&ds, f});
      ++taken;
    }
  }
  if (refs.empty()) throw InputError(data_name, "", "expected a dataset with frames");
  const SyntheticNetworkOptions shape = SyntheticPreset(options.base);
  std::vector<FrameAnnotation> frames(refs.size());
  std::vector<LetterboxTransform> transforms(refs.size());
  std::vector<CalibrationSamples> samples(refs.size());
  ParallelFor(static_cast<long long>(refs.size()), options.threads, [&](long long n) {
    const size_t i = static_cast<size_t>(n);
    frames[i] = refs[i].ds->ReadFrame(refs[i].frame);
    HeadRequest req;
    req.annotation = &frames[i];
    req.dataset = refs[i].ds->manifest.scene;
    req.frame_index = refs[i].frame;
    cv::Mat image;
    if (source.NeedsImage()) {
      image = ReadFrameRgb(refs[i].ds->root, frames[i]);
      req.image_bgr = &image;
    }
    const Heads heads = source.Produce(req);
    transforms[i] = heads.transform;
    samples[i] = MeasureFrame(frames[i], heads, shape, options);
  });
  CalibrationSamples all;
  for (const auto& s : samples) all.Append(s);
  DatasetCalibration out;
  out.result = Calibrate(all, frames, transforms, options);
  out.frames = static_cast<long long>(refs.size());
  return out;
}

}  // namespace cpsim
