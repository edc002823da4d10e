// A controller of your own, on the simulated CBM-Motus, through rehab's one episode loop: a
// Jacobian-transpose PD in task space with viscous friction compensation,
//   tau = J(q)^T (K_P (x_ref - x) + K_D (xd_ref - xd)) + F_v qd,
// on the clock exercise (Zollo 2011 sec. 6.2). It sees only what the robot measures (encoders,
// the velocity estimate) and the controller model; the plant is a drawn unit with its own
// friction, masses and sensor noise. Prints the mean and max position error and exits 1 if the
// safety supervisor stopped the run, 2 on a configuration error.
//   custom_controller [DEVICE] [SEED] [KP_N_PER_M] [KD_NS_PER_M]
#include <cstdio>
#include <cstdlib>
#include <string>

#include "rehab/control/controller.hpp"
#include "rehab/core/error.hpp"
#include "rehab/metrics/tracking.hpp"
#include "rehab/model/device.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/runtime/safety.hpp"
#include "rehab/sim/plant_truth.hpp"
#include "rehab/sim/simulated_robot.hpp"
#include "rehab/task/exercise.hpp"
#include "rehab/task/runner.hpp"

namespace {

class JacobianTransposePd final : public rehab::control::Controller {
 public:
  JacobianTransposePd(rehab::model::RobotModel& model, double kp_n_per_m, double kd_ns_per_m)
      : model_(model), map_(model.config()), kp_(kp_n_per_m), kd_(kd_ns_per_m) {}

  void reset() override {
    tau_.setZero(model_.dofs());
    cmd_.value.setZero(model_.dofs());
  }

  // Real-time safe: fixed-capacity Eigen types, no allocation, no throw.
  const rehab::Command& update(const rehab::control::RobotState& s,
                               const rehab::control::Reference& r) override {
    model_.update(s.q, s.qd);
    const auto& J = model_.jacobian();
    const rehab::VecT xd = J * s.qd;
    const rehab::VecT f = kp_ * (r.x - model_.ee_position()) + kd_ * (r.xd - xd);
    tau_ = J.transpose() * f;
    tau_ += model_.config().model_friction.viscous.cwiseProduct(s.qd);
    map_.to_command(tau_, cmd_);
    return cmd_;
  }

  const rehab::VecJ& effort() const override { return tau_; }

 private:
  rehab::model::RobotModel& model_;
  rehab::control::ActuatorMap map_;
  double kp_, kd_;
  rehab::VecJ tau_;
  rehab::Command cmd_;
};

}  // namespace

int main(int argc, char** argv) {
  const std::string device = argc > 1 ? argv[1] : "cbm-motus";
  const uint64_t seed = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 1;
  const double kp = argc > 3 ? std::strtod(argv[3], nullptr) : 1000.0;  // [N/m]
  const double kd = argc > 4 ? std::strtod(argv[4], nullptr) : 40.0;    // [N s/m]
  try {
    // By name: searched on REHAB_DEVICE_PATH, then share/rehab/devices beside this program.
    const auto dev = rehab::model::load_device(device);
    const auto& cfg = dev.config;
    rehab::model::RobotModel model(cfg);      // the controller's model (masses 5 % off)
    rehab::model::RobotModel log_model(cfg);  // the loop's, for the logged hand position
    JacobianTransposePd controller(model, kp, kd);
    rehab::task::ClockExercise clock(
        rehab::task::ClockParams::from_params(dev.params, model.task_dims()));
    rehab::runtime::SafetySupervisor safety(cfg);
    rehab::sim::SimulatedRobot plant(cfg, rehab::sim::draw_unit(dev, seed), seed);
    rehab::task::EpisodeOptions options;
    options.velocity_filter_hz = dev.params.positive("controller.velocity_filter_hz");
    const auto episode =
        rehab::task::run_episode(plant, log_model, controller, clock, safety, nullptr, options);
    const auto report = rehab::metrics::tracking_errors(episode.log, episode.col_t, episode.col_err,
                                                        clock.segments());
    std::printf(
        "%s, seed %llu, Jacobian-transpose PD (K_P %.0f N/m, K_D %.0f N s/m): %zu ticks, mean "
        "error %.3f"
        " mm, max error %.3f mm\n",
        cfg.name.c_str(), static_cast<unsigned long long>(seed), kp, kd, episode.log.rows(),
        1e3 * report.mean, 1e3 * report.max);
    if (!episode.completed) {
      std::fprintf(stderr, "custom_controller: %s\n", episode.trip.describe(cfg).c_str());
      return 1;
    }
    return episode.log.rows() > 0 && report.max > 0.0 ? 0 : 1;
  } catch (const rehab::ConfigError& e) {
    std::fprintf(stderr, "custom_controller: configuration error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "custom_controller: %s\n", e.what());
    return 1;
  }
}
