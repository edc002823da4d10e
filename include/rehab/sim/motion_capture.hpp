// MotionCapture: a camera system tracking a marker on the handle (Fortineau 2020 sec. IV-A: an
// OptiTrack V120:Trio at 120 Hz, used only offline). It samples the plant's true handle position
// at its own frame rate (frames at k / rate, the frame nearest after each physics instant it is
// polled at) with Gaussian noise per axis (sensing.mocap). A sensor of the simulated world:
// evaluation and offline analysis read it, controllers do not. Real-time safe (the frame buffer is
// reserved for the whole session at construction).
#pragma once

#include <cstdint>
#include <vector>

#include "rehab/core/random.hpp"
#include "rehab/sim/simulated_robot.hpp"

namespace rehab::sim {

struct MocapFrame {
  double t = 0.0;  ///< [s]
  VecT x;          ///< [m], task plane
};

class MotionCapture {
 public:
  /// `duration_s` sizes the frame buffer (frames beyond it are dropped).
  MotionCapture(const model::DeviceConfig& cfg, uint64_t noise_seed, double duration_s);
  /// Takes every frame whose instant has come by the plant's present time.
  void poll(const SimulatedRobot& plant);
  const std::vector<MocapFrame>& frames() const { return frames_; }
  void clear() {
    frames_.clear();
    next_ = 0;
  }

 private:
  double period_ = 1.0 / 120.0;
  double noise_ = 0.0;
  long next_ = 0;
  core::RandomStream rng_;
  std::vector<MocapFrame> frames_;
};

}  // namespace rehab::sim
