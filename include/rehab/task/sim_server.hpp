// The device's end of the UDP transport (`rehab sim-server`): the simulated unit served over the
// protocol of runtime/udp_transport.hpp at its control period on the wall clock, one controller
// at a time. It holds a SimulatedRobot, so it lives here, above runtime/ (whose transport is the
// same code on hardware) and sim/, beside task::InProcessSimulation, the in-process simulated
// side. The server's robot has no simulated person.
//
// Whom it obeys: an episode belongs to the address and port whose kReset opened it and to the
// random token the server drew for it (sent in kAccept); every datagram of another source,
// session or token is dropped and counted (SimServerStats::foreign_dropped), whatever it carries.
// A start position that is not finite or lies outside safety.joint_position_min/max is refused
// (kRefuse, SimServerStats::resets_refused). docs/SAFETY.md lists these rules.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "rehab/model/device.hpp"
#include "rehab/runtime/udp_transport.hpp"

namespace rehab::task {

struct SimServerOptions {
  std::string bind = "127.0.0.1";
  int port = 0;                 ///< 0: an ephemeral port (port() tells which)
  double loss = 0.0;            ///< fraction of datagrams dropped, each way [0, 1)
  double delay_ms = 0.0;        ///< one-way delay of the server's measurement frames [ms]
  double blackout_at_s = -1;    ///< episode time at which every datagram is dropped [s]; < 0: none
  double blackout_ms = 0.0;     ///< how long [ms]
  int episodes = 0;             ///< serve this many episodes, then return; 0: until stop is set
  double idle_timeout_s = 2.0;  ///< an episode without commands for this long ends
  uint64_t seed = 1;            ///< the unit (sim::draw_unit) and the noise; also the loss draws
  /// > 0: record up to this many round trips in stats().round_trip_us (storage reserved when the
  /// server is made, none in the loop).
  size_t round_trip_capacity = 0;
};

struct SimServerStats {
  uint64_t episodes = 0, ticks = 0, frames_sent = 0, frames_dropped = 0, commands = 0,
           commands_dropped = 0, late_ticks = 0, watchdog_stops = 0, bad_datagrams = 0;
  /// Well-formed datagrams not of the running episode (another address or port, session or
  /// token; a command or bye with no episode running): dropped unread.
  uint64_t foreign_dropped = 0;
  /// The episode's own commands for a frame not yet sent or older than the newest held.
  uint64_t commands_stale = 0;
  uint64_t resets_refused = 0;  ///< resets whose start position was refused (kRefuse)
  /// Per tick whose command came back within it: from the measurement frame's send to the
  /// command that answers it (same sequence number) received [us]: the transport both ways plus
  /// the controller's own compute (SimServerOptions::round_trip_capacity of them).
  std::vector<double> round_trip_us;
};

class SimServer {
 public:
  /// Binds the socket (throws ConfigError for a bad address or option, RunFailure if the port is
  /// taken: the socket is bound exclusively, so no other process can share the port).
  SimServer(const model::Device& dev, const SimServerOptions& options);
  ~SimServer();
  SimServer(const SimServer&) = delete;
  SimServer& operator=(const SimServer&) = delete;
  int port() const { return port_; }
  /// The unit it simulates: the device's name and "seed N" (sent to each client in kAccept).
  const runtime::UnitIdentity& unit_identity() const { return unit_; }
  /// Serves until `stop` becomes true or options.episodes episodes are done.
  void serve(const std::atomic<bool>& stop);
  const SimServerStats& stats() const { return stats_; }

 private:
  struct Impl;
  Impl* impl_ = nullptr;
  int port_ = 0;
  runtime::UnitIdentity unit_;
  SimServerStats stats_;
};

}  // namespace rehab::task
