// NumPy .npy files (format versions 1.0 and 2.0) holding one float32 tensor,
// and folders of head files.
//
// Accepted .npy files, strictly: magic "\x93NUMPY", version 1.0 (2-byte header
// length) or 2.0 (4-byte), a header dict with exactly the keys 'descr',
// 'fortran_order', 'shape': descr '<f4' (little-endian float32), fortran_order
// False (C order), shape a 3-tuple (C, H, W) of positive sizes; then exactly
// C*H*W*4 data bytes, all finite. Anything else (other dtypes, Fortran order,
// other ranks, truncated or trailing data, NaN/Inf) is an InputError naming the
// file. The writer produces version 1.0 exactly as numpy.save does (header
// padded with spaces to a multiple of 64 bytes, ending in '\n').
//
// Head folder layout (what `--dump-heads` writes, docs/heads.md):
//   DIR/hm.npy DIR/wh.npy DIR/hps.npy DIR/reg.npy DIR/hm_hp.npy DIR/hp_offset.npy
//   DIR/scale.npy      (C, H, W) float32; hm and hm_hp after the sigmoid
//   DIR/transform.json optional LetterboxTransform (LetterboxTransform::ToJson);
//                      when absent, the caller's fallback (CenterPose's 512
//                      letterbox of the frame's image size).
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "pipeline/heads/heads.h"
#include "pipeline/heads/tensor.h"

namespace cpsim {

// Parses .npy bytes; `source` names the file in errors.
Tensor3f DecodeNpy(const std::string& bytes, const std::string& source);
// Serialises a tensor as .npy version 1.0, '<f4', C order, shape (C, H, W).
std::string EncodeNpy(const Tensor3f& tensor);

// Reads one file (InputError if missing or malformed).
Tensor3f ReadNpy(const std::filesystem::path& file);
// Writes one file atomically.
void WriteNpy(const std::filesystem::path& file, const Tensor3f& tensor);

// Reads a head folder. The transform comes from DIR/transform.json if present,
// else from `fallback`; with neither, an InputError naming transform.json.
// Every file is validated (shape, channel count, finite values, heatmaps in
// [0, 1]) with errors naming the file, then Heads::Check (common grid equal to
// the transform's) with errors naming the folder.
Heads ReadHeadsNpy(const std::filesystem::path& dir, const std::optional<LetterboxTransform>& fallback);
// Writes the seven files and transform.json into `dir` (created), each atomically.
void WriteHeadsNpy(const std::filesystem::path& dir, const Heads& heads);

}  // namespace cpsim
