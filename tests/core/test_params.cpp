#include <gtest/gtest.h>

#include "rehab/core/error.hpp"
#include "rehab/model/device.hpp"
#include "rehab/sim/plant_truth.hpp"

using rehab::ConfigError;
using rehab::model::load_device;

TEST(Params, SetOverridesALeafAndKeepsItsType) {
  auto dev = load_device("cbm-motus", {"plant.friction.coulomb=[3.0,1.5]"});
  EXPECT_DOUBLE_EQ(rehab::sim::nominal_unit(dev).friction.coulomb[0], 3.0);
  EXPECT_DOUBLE_EQ(rehab::sim::nominal_unit(dev).friction.coulomb[1], 1.5);
  EXPECT_DOUBLE_EQ(dev.plant.numbers("friction.coulomb")[1], 1.5);
  // The plant's truth is not in the tree that controllers read, but metadata shows it.
  EXPECT_FALSE(dev.params.has("plant"));
  EXPECT_DOUBLE_EQ(dev.full_params()["plant"]["friction"]["coulomb"][1].get<double>(), 1.5);
}

TEST(Params, UnknownKeyIsAnErrorNamingTheKey) {
  try {
    load_device("cbm-motus", {"plant.friction.coulomb_typo=[3.0,1.5]"});
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "plant.friction.coulomb_typo");
  }
}

TEST(Params, WrongTypeOrLengthIsAnError) {
  EXPECT_THROW(load_device("cbm-motus", {"plant.friction.coulomb=abc"}), ConfigError);
  EXPECT_THROW(load_device("cbm-motus", {"plant.friction.coulomb=[1.0]"}), ConfigError);
  EXPECT_THROW(load_device("cbm-motus", {"safety.max_force_n=[1,2]"}), ConfigError);
  EXPECT_THROW(load_device("cbm-motus", {"controller.friction_compensation=3"}), ConfigError);
  EXPECT_THROW(load_device("cbm-motus", {"noequals"}), ConfigError);
}

TEST(Params, ValidationRejectsNonPhysicalValues) {
  EXPECT_THROW(load_device("cbm-motus", {"safety.max_force_n=-1"}), ConfigError);
  EXPECT_THROW(load_device("cbm-motus", {"plant.friction.viscous=[-1.0,2.0]"}), ConfigError);
  EXPECT_THROW(load_device("cbm-motus", {"sensing.control_period_s=0.0105"}), ConfigError);
}

TEST(Params, UnknownDeviceIsAnError) {
  EXPECT_THROW(load_device("no-such-device"), ConfigError);
}

TEST(Device, DerivedActuationValues) {
  const auto dev = load_device("cbm-motus");
  const auto& c = dev.config;
  ASSERT_EQ(c.dofs, 2);
  EXPECT_NEAR(c.transmission_ratio[0], 40.0, 1e-12);             // 1 / 0.025 m
  EXPECT_NEAR(c.reflected_inertia[0], 2.76e-4 * 1600.0, 1e-12);  // I / R^2
  EXPECT_NEAR(c.peak_joint_effort()[1], 200.0, 1e-9);            // 5 N m / 0.025 m
  EXPECT_NEAR(c.encoder_resolution[0], 2 * rehab::kPi * 0.025 / 16384, 1e-15);
  rehab::VecJ i(2);
  i << 1.0, -2.0;
  EXPECT_NEAR(c.effort_from_current(i)[0], 0.19 * 40.0, 1e-12);
  EXPECT_NEAR(c.current_from_effort(c.effort_from_current(i))[1], -2.0, 1e-12);
}
