// Side-by-side speed measurements (issue 13), as ratios measured in one process: ours divided by
// theirs, the median over interleaved repetitions (the two alternate, so that a shared machine's
// drift hits both alike). Absolute times are reported too, but only the ratios are comparable
// across machines. docs/PERFORMANCE.md records a run.
//  - model_vs_kdl: RobotModel::update (M, c + g, g, J, Jdot qd) against model::KdlChain (KDL's
//    ChainDynParam and ChainJntToJacSolver: M, C qd, G, J) on the same chain and states;
//  - plant_vs_mj_step: one SimulatedRobot::step (friction, drives, sensors, latency, truth)
//    against a bare mj_step of the same compiled MJCF, both from rest at mid-range under a zero
//    command in every block.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rehab/model/device.hpp"

namespace rehab::experiments {

struct SideBySide {
  std::string device;
  double ours_ns = 0.0;    ///< median time per call [ns]
  double theirs_ns = 0.0;  ///< median time per call [ns]
  double ratio = 0.0;      ///< median over repetitions of ours / theirs
  int repetitions = 0;
  int calls_per_repetition = 0;
};

struct BenchOptions {
  int repetitions = 15;       ///< interleaved pairs
  double min_time_s = 0.005;  ///< per side and repetition
};

SideBySide model_vs_kdl(const model::Device& dev, const BenchOptions& o);
SideBySide plant_vs_mj_step(const model::Device& dev, const BenchOptions& o);

}  // namespace rehab::experiments
