// A warm start for the OpenCL backend: while the device is being set up on a thread of its
// own (on PoCL 0.2-0.35 s, mostly loading LLVM), particles are rated by the C++ row rater;
// from the first rating after the device is ready, by the device. Every backend gives the
// same sums (the equivalence tests), so the estimates are the device's alone, and the first
// one no longer waits for the device. Used by `--backend auto`, the default.
#pragma once
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <string>

#include "handtrack/rating/parallel_backend.hpp"
#include "handtrack/rating/rating_backend.hpp"

namespace handtrack {

class WarmStartBackend final : public RatingBackend {
 public:
  using DeviceFactory = std::function<std::unique_ptr<RatingBackend>()>;
  // makeDevice runs on its own thread. If it throws handtrack::Error, onFailure gets the
  // message and the C++ rows rate to the end.
  WarmStartBackend(const HandModel& model, const RatingParams& params, DeviceFactory makeDevice,
                   std::function<void(const std::string&)> onFailure);
  ~WarmStartBackend() override;

  // The device's name once it rates (with how many calls the C++ rows took before it).
  std::string name() const override;
  void rate(const std::vector<HandState>& particles, const std::vector<const ViewCues*>& views,
            std::vector<ParticleRating>& out, const std::vector<double>& sizes = {}) override;
  void ratePairs(const std::vector<HandState>& particles, const std::vector<const ViewCues*>& views,
                 const std::vector<uint32_t>& pairs, std::vector<ParticleRating>& out,
                 const std::vector<double>& sizes = {}) override;
  // The C++ rows and the device alike (the device when it is ready, if not yet).
  void setModel(const HandModel& model) override;

  // Waits for the device (or its failure); afterwards every rating is the device's.
  void waitForDevice();
  bool onDevice() const { return device_ != nullptr; }
  int callsBeforeDevice() const { return cpuCalls_; }

 private:
  // The backend for the next call: the device if it is ready (taking it when it just became
  // so), else the C++ rows.
  RatingBackend& current(bool wait);
  // current(false) for one rating call, counting the calls the C++ rows take.
  RatingBackend& forRating();

  ParallelCpuBackend cpu_;
  std::future<std::unique_ptr<RatingBackend>> pending_;
  std::unique_ptr<RatingBackend> device_;
  std::optional<HandModel> model_;  // set since the device was made: given it when it is taken
  std::function<void(const std::string&)> onFailure_;
  int cpuCalls_ = 0;
};

}  // namespace handtrack
