// Impedance control (Zollo 2011 eq. 18-21) against the closed-form target impedance: on a
// frictionless plant with an exact model and an ideal force sensor, a constant push F makes the
// handle behave as M_d x~'' + K_D x~' + K_P x~ = h with h = -F: it yields by F / K_P and its step
// response peaks at pi / (w_n sqrt(1 - zeta^2)), w_n = sqrt(K_P / M_d).
#include <gtest/gtest.h>

#include <cmath>

#include "../test_util.hpp"
#include "rehab/control/impedance.hpp"
#include "rehab/human/subject.hpp"
#include "rehab/sim/ideal_force_sensor.hpp"
#include "rehab/task/runner.hpp"

using namespace rehab;

namespace {

class HoldExercise final : public task::Exercise {
 public:
  HoldExercise(double duration) : duration_(duration), x0_(VecT::Zero(2)) {}
  double duration() const override { return duration_; }
  void reference(double, control::Reference& r) const override {
    r.x = x0_;
    r.xd.setZero(2);
    r.xdd.setZero(2);
  }
  const std::vector<task::Segment>& segments() const override { return segments_; }
  const VecT& start() const override { return x0_; }

 private:
  double duration_;
  VecT x0_;
  std::vector<task::Segment> segments_;
};

struct StepResponse {
  double steady = 0, peak_time = 0;
};

StepResponse push_response(double desired_mass, double push_n) {
  const auto dev = model::load_device(
      "cbm-motus",
      {"plant.friction.coulomb=[0.0,0.0]", "plant.friction.viscous=[0.0,0.0]",
       "sensing.current_noise_std_a=[0.0,0.0]", "sensing.current_resolution_a=[0.0,0.0]",
       "sensing.physics_timestep_s=0.0005", "sensing.control_period_s=0.001",
       "model.mass_scale=1.0", "controller.kp=[100.0,100.0]", "controller.kd=[10.0,10.0]",
       "controller.friction_compensation=false",
       "controller.desired_mass_kg=" + std::to_string(desired_mass)});
  model::RobotModel model(dev.config), log_model(dev.config);
  sim::SimulatedRobot plant(dev.config, sim::draw_unit(dev, 1), 1);
  rehab::sim::IdealForceSensor sensor(plant);
  control::ImpedanceController ctrl(model, control::TaskGains::from_params(dev.params, 2),
                                    dev.config.model_friction, sensor);
  human::SubjectParams sp{VecT::Zero(2), VecT::Zero(2), 0.0};
  auto push = human::EndpointSubject::pushing(sp, [push_n](double t, VecT& f) {
    f.setZero(2);
    if (t >= 0.1) f[0] = push_n;
  });
  HoldExercise hold(6.0);
  runtime::SafetySupervisor safety(dev.config);
  task::EpisodeOptions opt;
  opt.velocity_filter_hz = 200.0;
  const auto res = task::run_episode(plant, log_model, ctrl, hold, safety, &push, opt);
  EXPECT_TRUE(res.completed);
  const int cx = res.log.find("x_x");
  StepResponse out;
  double peak = -1e9;
  for (size_t r = 0; r < res.log.rows(); ++r) {
    const double x = res.log.at(r, cx);
    if (x > peak) {
      peak = x;
      out.peak_time = res.log.at(r, res.col_t) - 0.1;
    }
  }
  out.steady = res.log.at(res.log.rows() - 1, cx);
  return out;
}

double peak_time(double k, double d, double m) {
  const double wn = std::sqrt(k / m), zeta = d / (2 * std::sqrt(k * m));
  return kPi / (wn * std::sqrt(1 - zeta * zeta));
}

}  // namespace

TEST(ImpedanceControl, YieldsToAPushAsTheTargetImpedance) {
  for (double md : {1.0, 5.0}) {
    const auto r = push_response(md, 2.0);
    EXPECT_TRUE(test::near(r.steady, 2.0 / 100.0, 0.0, 0.03)) << "M_d = " << md;
    EXPECT_TRUE(test::near(r.peak_time, peak_time(100.0, 10.0, md), 0.0, 0.08)) << "M_d = " << md;
  }
}
