// Experiments on planar end-effector devices (first: CBM-Motus, Zollo 2011): the ellipse analysis
// at the clock points (sec. 3, Fig. 4) and the clock exercise under inverse-dynamics impedance
// control (sec. 6.2, Table 1, Fig. 9). Each experiment is data (device, controller settings, seed)
// fed to the one episode runner; the CLI and `rehab reproduce` call these.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rehab/metrics/tracking.hpp"
#include "rehab/model/device.hpp"
#include "rehab/model/ellipses.hpp"
#include "rehab/task/runner.hpp"

namespace rehab::experiments {

struct EllipsePoint {
  std::string name;
  VecT x;
  model::EllipseAnalysis e;
};

/// Ellipses at P1..P9 of the clock exercise, on the nominal design model (model.xml and the
/// datasheet: mass scale 1), as a designer analyses a device (Zollo sec. 3).
std::vector<EllipsePoint> ellipses_at_clock_points(const model::Device& dev);
nlohmann::ordered_json ellipses_json(const std::vector<EllipsePoint>& pts);
/// Fig. 4: inertia and acceleration ellipses at the nine points.
void plot_ellipses(const std::vector<EllipsePoint>& pts, const std::string& png,
                   const std::string& work_dir);

struct ClockRun {
  task::EpisodeResult episode;
  metrics::TrackingReport report;   ///< per target: out, hold, back, hold
  metrics::TrackingReport outward;  ///< per target: the outward move P1 -> Pi (Table 1's span)
  std::vector<task::Segment> segments;
  bool friction_adapted = false;        ///< controller.friction_adaptation was on
  model::FrictionModel friction_start;  ///< the levels the compensation started from
  model::FrictionModel friction_end;    ///< ... and ended with (adapted, if on)
  std::string robot;                    ///< the --robot URL it ran against; empty: in process
  uint64_t frames = 0, frames_lost = 0, stale_reads = 0;  ///< the UDP transport's counts
  /// The unit the robot across the transport reported (device, "seed N" for a sim-server);
  /// empty in process, or when the robot reported none.
  std::string robot_device, robot_unit;
};

/// The clock exercise under impedance control (eq. 18-20, h = 0), with the device's controller
/// block (after --set). Friction compensation uses `friction` (e.g. a calibration's), or the
/// device file's nominal model.friction when null. `robot`: empty for the in-process plant (the
/// unit `seed` draws), or "udp://127.0.0.1:PORT" for a `rehab sim-server` (which draws its own
/// unit from its --seed).
ClockRun run_clock(const model::Device& dev, uint64_t seed,
                   const model::FrictionModel* friction = nullptr, const std::string& robot = "");
nlohmann::ordered_json clock_json(const ClockRun& run);
/// The --set overrides of a CBM-Motus whose friction has drifted since its calibration: the
/// nominal design's Coulomb levels +30 %, viscous -30 % (the stale-calibration study of
/// docs/FRICTION.md).
std::vector<std::string> drifted_friction_overrides();
/// Fig. 9: desired vs actual path, error norm, currents, forces from currents.
void plot_clock(const ClockRun& run, const model::Device& dev, const std::string& png,
                const std::string& work_dir, const std::string& title);

}  // namespace rehab::experiments
