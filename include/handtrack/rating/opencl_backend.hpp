// The OpenCL rating backend: the host batches every particle of an iteration and launches
// two kernels (kernels/fk_project.cl: forward kinematics, cone projection and collision;
// kernels/rate_rows.cl with kernels/z_buffer_rows.h: per-camera z-buffer and cue sums, row by
// row), then reduces the sums to pi (eq. 5) with the same host code as every backend. Runs on PoCL on any multicore CPU and on
// any other OpenCL device unchanged.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "handtrack/common/errors.hpp"
#include "handtrack/rating/rating_backend.hpp"

namespace handtrack {

// An OpenCL call that failed: names the call and the error code.
class OpenClError : public Error {
 public:
  OpenClError(const std::string& call, int code);
  int code() const { return code_; }

 private:
  int code_;
};

// "CL_OUT_OF_RESOURCES" for -5, etc.
std::string openClErrorName(int code);

struct OpenClDeviceInfo {
  int platform = 0, device = 0;  // indices
  std::string platformName, deviceName, type, version;
  unsigned computeUnits = 0;
  unsigned long long globalMemBytes = 0;
  bool fp64 = false;
};

// Every device of every platform. Throws handtrack::Error when there is no OpenCL platform.
std::vector<OpenClDeviceInfo> listOpenClDevices();
// "" = the first device; "P:D" = platform P, device D; "N" = the N-th device overall; any
// other text = the first device whose platform or device name contains it.
OpenClDeviceInfo chooseOpenClDevice(const std::string& spec);

// Tunables of the kernels; they reach the kernels as -D defines.
struct OpenClOptions {
  std::string device;     // see chooseOpenClDevice
  // With `device` empty: the device (deviceRotation mod the devices) instead of the first,
  // so that MPI ranks sharing a machine share out its devices (their local rank).
  int deviceRotation = 0;
  std::string kernelDir;  // load kernels/*.cl from here instead of the embedded copies
  int workGroupSize = 0;  // rate_rows work-group size; 0: 8 on CPUs, 64 elsewhere
  int bandRows = 0;       // rows rated per work-item; 0: whole views on CPUs, 8 elsewhere
  // Widest processing image to be rated (0: 1024, the most there is). Narrower row masks
  // take less private memory per work-item, which a GPU wants; wider images are refused.
  int maxImageWidth = 0;
  bool verbose = true;    // say on stderr which device is used and that kernels are built
};

class OpenClBackend final : public RatingBackend {
 public:
  OpenClBackend(const HandModel& model, const RatingParams& params, const OpenClOptions& options);
  ~OpenClBackend() override;
  std::string name() const override;
  void rate(const std::vector<HandState>& particles, const std::vector<const ViewCues*>& views,
            std::vector<ParticleRating>& out, const std::vector<double>& sizes = {}) override;
  void ratePairs(const std::vector<HandState>& particles, const std::vector<const ViewCues*>& views,
                 const std::vector<uint32_t>& pairs, std::vector<ParticleRating>& out,
                 const std::vector<double>& sizes = {}) override;
  void setModel(const HandModel& model) override;

  // The cue sums of the last rate() call, (particle, view) major (tests); pairs a
  // ratePairs() call did not list hold whatever the device left there.
  const std::vector<uint32_t>& lastSums() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace handtrack
