// The process-wide Embree 3 device (Embree 3.13 tutorials/minimal).
//
// cpsim creates exactly one RTCDevice per process, lazily, on the first call
// to EmbreeDevice(); creation is thread-safe. The device carries an error
// callback that turns every Embree error into a CPSIM_CHECK failure (abort with
// the Embree error code and message): the renderer validates all user input
// before it reaches Embree, so an Embree error is a bug in cpsim.
//
// Reproducibility: `threads=` (the TBB threads Embree uses to build BVHs) and
// `isa=` (the kernel instruction set) can be pinned before the device exists
// with ConfigureEmbreeDevice(). Rendering threads are separate
// (RenderOptions::threads); render output never depends on either.
#pragma once

#include <string>

#include <embree3/rtcore.h>

namespace cpsim::sim {

struct EmbreeDeviceOptions {
  // TBB threads Embree uses for BVH builds (0 = Embree's default: all cores).
  int threads = 0;
  // Kernel ISA: "" (best available), "sse2", "sse4.2", "avx", "avx2", "avx512".
  std::string isa;
  // Embree's own verbosity (0 = silent, up to 3).
  int verbose = 0;

  // Throws InputError naming the violated option.
  void Check() const;
  // The Embree configuration string, e.g. "threads=2,isa=avx2,verbose=0".
  std::string ConfigString() const;
};

enum class DeviceConfigStatus {
  kNotRun,
  kOk,
  kAlreadyCreated,  // the device exists with other options (it is created once per process)
};
// "not_run", "ok", "already_created".
std::string DeviceConfigStatusName(DeviceConfigStatus s);

// Outcome of ConfigureEmbreeDevice (the PoseResult shape: status, message, ok(), ToString()).
struct DeviceConfigResult {
  DeviceConfigStatus status = DeviceConfigStatus::kNotRun;
  std::string message = "not run";  // "ok", or one line saying why not

  bool ok() const { return status == DeviceConfigStatus::kOk; }
  // "<status>: <message>".
  std::string ToString() const;
};

// Sets the options the device will be created with. Succeeds if the device
// does not exist yet, or exists with exactly these options; otherwise returns
// ok = false and leaves the existing device unchanged. Throws InputError if
// the options are invalid.
DeviceConfigResult ConfigureEmbreeDevice(const EmbreeDeviceOptions& options);

// The process-wide device (created on first use with the configured options).
// Never null: a failure to create it aborts with Embree's message.
RTCDevice EmbreeDevice();

// The options the device was (or will be) created with.
EmbreeDeviceOptions CurrentEmbreeDeviceOptions();

// The error callback installed on the device (exposed for testing): aborts via
// CPSIM_CHECK with "Embree error <code name>: <message>".
void EmbreeErrorCallback(void* user_ptr, RTCError code, const char* message);

// Name of an Embree error code ("RTC_ERROR_INVALID_ARGUMENT", ...).
const char* EmbreeErrorName(RTCError code);

}  // namespace cpsim::sim
