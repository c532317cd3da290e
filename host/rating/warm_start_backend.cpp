#include "handtrack/rating/warm_start_backend.hpp"

#include <chrono>

#include "handtrack/common/errors.hpp"

namespace handtrack {

WarmStartBackend::WarmStartBackend(const HandModel& model, const RatingParams& params,
                                   DeviceFactory makeDevice,
                                   std::function<void(const std::string&)> onFailure)
    : cpu_(model, params), onFailure_(std::move(onFailure)) {
  pending_ = std::async(std::launch::async, std::move(makeDevice));
}

// A run shorter than the device's set-up still lets it finish (its thread must not outlive
// the objects it uses); a failure then is not news to anyone.
WarmStartBackend::~WarmStartBackend() {
  if (!pending_.valid()) return;
  try {
    pending_.get();
  } catch (...) {
  }
}

RatingBackend& WarmStartBackend::current(bool wait) {
  if (device_) return *device_;
  if (pending_.valid() &&
      (wait || pending_.wait_for(std::chrono::seconds(0)) == std::future_status::ready)) {
    try {
      device_ = pending_.get();
      if (model_) device_->setModel(*model_);
      return *device_;
    } catch (const Error& e) {
      onFailure_(e.what());
    }
  }
  return cpu_;
}

void WarmStartBackend::waitForDevice() { current(true); }

RatingBackend& WarmStartBackend::forRating() {
  RatingBackend& b = current(false);
  if (&b == &cpu_) ++cpuCalls_;
  return b;
}

std::string WarmStartBackend::name() const {
  if (!device_) return cpu_.name();
  return device_->name() + (cpuCalls_ > 0 ? " (its first " + std::to_string(cpuCalls_) +
                                                " rating calls on the C++ rows while it started)"
                                          : "");
}

void WarmStartBackend::setModel(const HandModel& model) {
  cpu_.setModel(model);
  if (device_) device_->setModel(model);
  else model_ = model;
}

void WarmStartBackend::rate(const std::vector<HandState>& particles,
                            const std::vector<const ViewCues*>& views,
                            std::vector<ParticleRating>& out, const std::vector<double>& sizes) {
  forRating().rate(particles, views, out, sizes);
}

void WarmStartBackend::ratePairs(const std::vector<HandState>& particles,
                                 const std::vector<const ViewCues*>& views,
                                 const std::vector<uint32_t>& pairs, std::vector<ParticleRating>& out,
                                 const std::vector<double>& sizes) {
  forRating().ratePairs(particles, views, pairs, out, sizes);
}

}  // namespace handtrack
