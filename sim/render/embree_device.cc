#include "sim/render/embree_device.h"

#include <mutex>

#include "pipeline/core/error.h"

namespace cpsim::sim {
namespace {

struct DeviceState {
  std::mutex mutex;
  EmbreeDeviceOptions options;
  RTCDevice device = nullptr;
};

DeviceState& State() {
  // Intentionally leaked: the device lives until the process ends, so that no
  // static-destruction order issue can release it under a running thread.
  static DeviceState* state = new DeviceState();
  return *state;
}

bool SameOptions(const EmbreeDeviceOptions& a, const EmbreeDeviceOptions& b) {
  return a.threads == b.threads && a.isa == b.isa && a.verbose == b.verbose;
}

}  // namespace

void EmbreeDeviceOptions::Check() const {
  if (threads < 0 || threads > 1024) {
    throw InputError("EmbreeDeviceOptions", "threads",
                     "an integer in [0, 1024], got " + std::to_string(threads));
  }
  if (!(isa.empty() || isa == "sse2" || isa == "sse4.2" || isa == "avx" || isa == "avx2" ||
        isa == "avx512")) {
    throw InputError("EmbreeDeviceOptions", "isa",
                     "one of \"\", \"sse2\", \"sse4.2\", \"avx\", \"avx2\", \"avx512\", got \"" + isa + "\"");
  }
  if (verbose < 0 || verbose > 3) {
    throw InputError("EmbreeDeviceOptions", "verbose",
                     "an integer in [0, 3], got " + std::to_string(verbose));
  }
}

std::string EmbreeDeviceOptions::ConfigString() const {
  std::string s = "verbose=" + std::to_string(verbose);
  if (threads > 0) s += ",threads=" + std::to_string(threads);
  if (!isa.empty()) s += ",isa=" + isa;
  return s;
}

const char* EmbreeErrorName(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE:
      return "RTC_ERROR_NONE";
    case RTC_ERROR_UNKNOWN:
      return "RTC_ERROR_UNKNOWN";
    case RTC_ERROR_INVALID_ARGUMENT:
      return "RTC_ERROR_INVALID_ARGUMENT";
    case RTC_ERROR_INVALID_OPERATION:
      return "RTC_ERROR_INVALID_OPERATION";
    case RTC_ERROR_OUT_OF_MEMORY:
      return "RTC_ERROR_OUT_OF_MEMORY";
    case RTC_ERROR_UNSUPPORTED_CPU:
      return "RTC_ERROR_UNSUPPORTED_CPU";
    case RTC_ERROR_CANCELLED:
      return "RTC_ERROR_CANCELLED";
  }
  return "RTC_ERROR_(unrecognised)";
}

void EmbreeErrorCallback(void* /*user_ptr*/, RTCError code, const char* message) {
  if (code == RTC_ERROR_NONE) return;
  CPSIM_CHECK(false, std::string("Embree error ") + EmbreeErrorName(code) + ": " +
                         (message ? message : "(no message)"));
}

DeviceConfigResult ConfigureEmbreeDevice(const EmbreeDeviceOptions& options) {
  options.Check();
  DeviceState& s = State();
  std::lock_guard<std::mutex> lock(s.mutex);
  DeviceConfigResult r;
  if (s.device != nullptr && !SameOptions(s.options, options)) {
    r.status = DeviceConfigStatus::kAlreadyCreated;
    r.message = "the Embree device already exists with \"" + s.options.ConfigString() +
                "\"; it is created once per process, configure it before the first render";
    return r;
  }
  s.options = options;
  r.status = DeviceConfigStatus::kOk;
  r.message = "ok";
  return r;
}

std::string DeviceConfigStatusName(DeviceConfigStatus s) {
  switch (s) {
    case DeviceConfigStatus::kNotRun:
      return "not_run";
    case DeviceConfigStatus::kOk:
      return "ok";
    case DeviceConfigStatus::kAlreadyCreated:
      return "already_created";
  }
  return "?";
}

std::string DeviceConfigResult::ToString() const { return DeviceConfigStatusName(status) + ": " + message; }

EmbreeDeviceOptions CurrentEmbreeDeviceOptions() {
  DeviceState& s = State();
  std::lock_guard<std::mutex> lock(s.mutex);
  return s.options;
}

RTCDevice EmbreeDevice() {
  DeviceState& s = State();
  std::lock_guard<std::mutex> lock(s.mutex);
  if (s.device == nullptr) {
    const std::string config = s.options.ConfigString();
    RTCDevice device = rtcNewDevice(config.c_str());
    if (device == nullptr) {
      const RTCError code = rtcGetDeviceError(nullptr);
      CPSIM_CHECK(false, std::string("cannot create the Embree device with \"") + config +
                             "\": " + EmbreeErrorName(code));
    }
    rtcSetDeviceErrorFunction(device, &EmbreeErrorCallback, nullptr);
    s.device = device;
  }
  return s.device;
}

}  // namespace cpsim::sim
