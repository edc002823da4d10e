// The current-based hand-force estimate (estimation/force_from_current.hpp) handed to the safety
// supervisor by a loop that checks the hand force without feeding it back: the control tick
// (runtime::ControlTick) asks every controller for its interaction-force estimate and error
// bound, so the estimate travels as the wrapped controller's (docs/ARCHITECTURE.md, "The tick").
#pragma once

#include "rehab/control/controller.hpp"
#include "rehab/estimation/force_from_current.hpp"

namespace rehab::estimation {

/// A controller whose interaction force, as the supervisor reads it, is the current-based
/// estimate: `inner`'s update, then the estimator's at the same state (encoders, velocity
/// estimate, measured currents), the console's controllers. `error_bound_n`: the bound on the
/// estimate's error the supervisor adds [N] (a bound that is no bound, NaN or negative, trips
/// it). Everything else is `inner`'s. `inner` and `est` must outlive this; update() is
/// real-time safe.
class CurrentForceMonitor final : public control::ForwardingController {
 public:
  CurrentForceMonitor(control::Controller& inner, CurrentForceEstimator& est, double error_bound_n)
      : ForwardingController(inner), est_(est), bound_(error_bound_n) {}
  /// Resets `inner` and the estimator.
  void reset() override;
  const Command& update(const control::RobotState& s, const control::Reference& r) override;
  const VecT* interaction_force_estimate() const override { return &est_.force(); }
  double interaction_force_error_bound() const override { return bound_; }

 private:
  CurrentForceEstimator& est_;
  double bound_;
};

}  // namespace rehab::estimation
