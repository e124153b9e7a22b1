// Calibration over datasets (what `cpsim calibrate` runs): every frame's heads
// from a head source, measured against the oracle targets (MeasureFrame), then
// the fit (Calibrate). docs/calibration.md.
#pragma once

#include <string>
#include <vector>

#include "pipeline/calibrate/calibrate.h"
#include "pipeline/core/dataset_index.h"
#include "pipeline/heads/head_source.h"

namespace cpsim {

struct DatasetCalibration {
  CalibrationResult result;
  long long frames = 0;  // frames measured
};

// Measures the first `frames_per_dataset` frames of each dataset (0 = all; in
// dataset and frame order, options.threads in parallel, the result independent
// of it) with the heads of `source`, and fits. Throws InputError (source
// `data_name`) when there is no frame, or for a frame, image or head set that
// cannot be read.
DatasetCalibration CalibrateDatasets(const std::vector<DatasetIndex>& datasets, const std::string& data_name,
                                     const HeadSource& source, long long frames_per_dataset,
                                     const CalibrationOptions& options);

}  // namespace cpsim
