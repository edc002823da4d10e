#include "rehab/sim/motion_capture.hpp"

#include <cmath>

#include "rehab/core/error.hpp"

namespace rehab::sim {

MotionCapture::MotionCapture(const model::DeviceConfig& cfg, uint64_t noise_seed, double duration_s)
    : rng_(noise_seed, core::kStreamMocapNoise) {
  if (!cfg.mocap.present)
    throw ConfigError(cfg.yaml_path, "sensing.mocap", "this device has no motion capture");
  period_ = 1.0 / cfg.mocap.rate_hz;
  noise_ = cfg.mocap.noise_std_m;
  frames_.reserve(static_cast<size_t>(std::ceil(duration_s / period_)) + 2);
}

void MotionCapture::poll(const SimulatedRobot& plant) {
  // A frame is exposed at k T; the plant's state at the first physics instant at or after it.
  const double t = plant.time();
  while (next_ * period_ <= t + 1e-12) {
    if (frames_.size() < frames_.capacity()) {
      MocapFrame f;
      f.t = next_ * period_;
      f.x = plant.truth().ee_position;
      for (int a = 0; a < f.x.size(); ++a) f.x[a] += noise_ * rng_.normal();
      frames_.push_back(f);
    }
    ++next_;
  }
}

}  // namespace rehab::sim
