// Streaming a JSON Lines file one line at a time (the predictions readers,
// prediction.h and external_prediction.h): bounded, blank lines skipped, each
// line's errors naming "file:line".
#pragma once

#include <filesystem>
#include <functional>

#include "pipeline/core/json_io.h"

namespace cpsim {

// Calls fn(json, at) for every non-blank line of `file`, at = JsonPath("file:N").
// The file must be a readable regular file of at most kMaxJsonLinesBytes.
void ForEachJsonLine(const std::filesystem::path& file, const std::string& what,
                     const std::function<void(const Json&, const JsonPath&)>& fn);

}  // namespace cpsim
