// The UDP transport (runtime/udp_transport.hpp, task/sim_server.hpp): the clock exercise across
// it at the device's control rate with 1 % injected loss gives the in-process errors within 10 %;
// a 100 ms blackout trips the controller's supervisor within the watchdog time and the server's
// drive watchdog; bad URLs and options are refused. The server runs in a thread of the test (the
// same code as `rehab sim-server`, whose CLI is tested at the end).
// Issue 34: a sequence number outside the window is a transport fault (a safety stop, never a
// completed episode); an episode whose measurements jump past its end is not completed; a NaN
// time stamp is reported at the last good time; the server obeys only the address, port and
// token of the episode's client (a stranger's command, reset and bye are dropped and counted),
// refuses a start outside the joint range, and tells the client the unit it simulates. The
// controller's end is driven against a scripted server (FakeServer: frame by frame, in lock step
// with the client's commands, so no figure depends on the machine's speed).
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <thread>

#include "../test_util.hpp"
#include "rehab/control/controller.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/zollo/calibration.hpp"
#include "rehab/experiments/zollo/planar.hpp"
#include "rehab/model/robot_model.hpp"
#include "rehab/runtime/safety.hpp"
#include "rehab/runtime/udp_transport.hpp"
#include "rehab/task/exercise.hpp"
#include "rehab/task/runner.hpp"
#include "rehab/task/sim_server.hpp"

using namespace rehab;
namespace udp = runtime::udp;

namespace {

// Serves `options` in a thread for the life of the object (or until finish()).
struct ServerThread {
  task::SimServer server;
  std::atomic<bool> stop{false};
  std::thread thread;
  ServerThread(const model::Device& dev, const task::SimServerOptions& o)
      : server(dev, o), thread([this] { server.serve(stop); }) {}
  ~ServerThread() { finish(); }
  /// Stops the server and waits for it: its stats() are final after this.
  void finish() {
    stop = true;
    if (thread.joinable()) thread.join();
  }
  std::string url() const { return "udp://127.0.0.1:" + std::to_string(server.port()); }
};

// A socket of its own (its own port) towards a server at `port`, speaking the protocol by hand.
struct RawClient {
  int fd = -1;
  explicit RawClient(int port) {
    fd = udp::make_socket();
    const sockaddr_in to = udp::make_address("127.0.0.1", port, "test");
    EXPECT_EQ(::connect(fd, reinterpret_cast<const sockaddr*>(&to), sizeof to), 0);
  }
  ~RawClient() { ::close(fd); }
  template <class Packet>
  void send(const Packet& p) {
    ASSERT_EQ(::send(fd, &p, sizeof p, 0), static_cast<ssize_t>(sizeof p));
  }
  /// The next datagram of `type` within `timeout_s` (others skipped).
  template <class Packet>
  std::optional<Packet> receive(udp::Type type, double timeout_s) {
    udp::Datagram d;
    const auto t0 = std::chrono::steady_clock::now();
    for (;;) {
      const double left =
          timeout_s - std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (!udp::wait_readable(fd, left)) return std::nullopt;
      const ssize_t r = ::recv(fd, d.bytes, sizeof d.bytes, 0);
      if (r == static_cast<ssize_t>(sizeof(Packet)) &&
          d.header().type == static_cast<uint16_t>(type))
        return d.as<Packet>();
    }
  }
};

udp::ResetPacket reset_packet(uint32_t session, uint64_t token, const VecJ& q0) {
  udp::ResetPacket r;
  r.h.type = static_cast<uint16_t>(udp::Type::kReset);
  r.h.session = session;
  r.h.token = token;
  r.h.dofs = static_cast<uint32_t>(q0.size());
  for (int j = 0; j < q0.size(); ++j) r.q0[j] = q0[j];
  return r;
}

udp::CommandPacket command_packet(uint32_t session, uint64_t token, uint64_t seq, int n,
                                  double value) {
  udp::CommandPacket c;
  c.h.type = static_cast<uint16_t>(udp::Type::kCommand);
  c.h.session = session;
  c.h.token = token;
  c.h.dofs = static_cast<uint32_t>(n);
  c.h.seq = seq;
  c.mode = static_cast<uint32_t>(Command::Mode::kCurrent);
  for (int j = 0; j < n; ++j) c.value[j] = value;
  return c;
}

udp::Header bye_packet(uint32_t session, uint64_t token, int n) {
  udp::Header h;
  h.type = static_cast<uint16_t>(udp::Type::kBye);
  h.session = session;
  h.token = token;
  h.dofs = static_cast<uint32_t>(n);
  return h;
}

VecJ mid_range(const model::DeviceConfig& cfg) {
  return 0.5 * (cfg.safety.joint_position_min + cfg.safety.joint_position_max);
}

// A scripted server for the controller's end: accepts the reset, then sends frame i (seq and
// time stamp from `script(i)`, the robot at rest at the start) each time the client's command
// for the previous one arrives, until the client says bye, the script ends (nullopt) or 2 s
// pass without a command.
struct FakeFrame {
  uint64_t seq;
  double t;
};
struct FakeServer {
  int fd = -1, port = 0;
  int frames_sent = 0;
  std::thread thread;
  FakeServer(const model::DeviceConfig& cfg, std::function<std::optional<FakeFrame>(int)> script) {
    fd = udp::make_socket();
    sockaddr_in a = udp::make_address("127.0.0.1", 0, "test");
    EXPECT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a), 0);
    socklen_t len = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    port = ntohs(a.sin_port);
    thread = std::thread([this, cfg, script] { run(cfg, script); });
  }
  ~FakeServer() {
    thread.join();
    ::close(fd);
  }
  std::string url() const { return "udp://127.0.0.1:" + std::to_string(port); }

  void run(const model::DeviceConfig& cfg,
           const std::function<std::optional<FakeFrame>(int)>& script) {
    udp::Datagram d;
    sockaddr_in peer{};
    socklen_t len = sizeof peer;
    udp::ResetPacket reset;
    for (;;) {  // the reset
      if (!udp::wait_readable(fd, 5.0)) return;
      len = sizeof peer;
      const ssize_t r =
          ::recvfrom(fd, d.bytes, sizeof d.bytes, 0, reinterpret_cast<sockaddr*>(&peer), &len);
      if (r == static_cast<ssize_t>(sizeof reset) &&
          d.header().type == static_cast<uint16_t>(udp::Type::kReset)) {
        reset = d.as<udp::ResetPacket>();
        break;
      }
    }
    const uint64_t token = 0x5eed5eed5eedull;
    udp::AcceptPacket ok;
    ok.h.type = static_cast<uint16_t>(udp::Type::kAccept);
    ok.h.session = reset.h.session;
    ok.h.token = token;
    ok.h.dofs = static_cast<uint32_t>(cfg.dofs);
    udp::put_text(ok.device, "fake");
    udp::put_text(ok.unit, "serial F-1");
    auto to_peer = [&](const auto& p) {
      ::sendto(fd, &p, sizeof p, 0, reinterpret_cast<const sockaddr*>(&peer), sizeof peer);
    };
    to_peer(ok);
    for (int i = 0;; ++i) {
      const auto f = script(i);
      if (!f) return;
      udp::MeasurementPacket m;
      m.h.type = static_cast<uint16_t>(udp::Type::kMeasurement);
      m.h.session = reset.h.session;
      m.h.token = token;
      m.h.dofs = static_cast<uint32_t>(cfg.dofs);
      m.h.seq = f->seq;
      m.h.t = f->t;
      m.task_dims = static_cast<uint32_t>(cfg.task_axes.size());
      for (int j = 0; j < cfg.dofs; ++j) m.q[j] = m.true_q[j] = reset.q0[j];
      to_peer(m);
      ++frames_sent;
      for (;;) {  // the client's answer (a command) or its bye
        if (!udp::wait_readable(fd, 2.0)) return;
        const ssize_t r = ::recv(fd, d.bytes, sizeof d.bytes, 0);
        if (r < static_cast<ssize_t>(sizeof(udp::Header))) continue;
        if (d.header().type == static_cast<uint16_t>(udp::Type::kBye)) return;
        if (d.header().type == static_cast<uint16_t>(udp::Type::kCommand)) break;
      }
    }
  }
};

// Zero effort in the device's native mode: the supervisor judges only the measurements.
class ZeroCommand final : public control::Controller {
 public:
  explicit ZeroCommand(const model::DeviceConfig& cfg) : effort_(VecJ::Zero(cfg.dofs)) {
    cmd_.mode = cfg.native_command_mode();
    cmd_.value = VecJ::Zero(cfg.dofs);
  }
  void reset() override {}
  const Command& update(const control::RobotState&, const control::Reference&) override {
    return cmd_;
  }
  const VecJ& effort() const override { return effort_; }

 private:
  Command cmd_;
  VecJ effort_;
};

struct HoldRun {
  task::EpisodeResult episode;
  uint64_t frames = 0, frames_lost = 0, stale_reads = 0;
  std::string fault;
  runtime::UnitIdentity unit;
};

// A hold at mid-range for `duration` [s] across the transport to `fake`, under the supervisor.
HoldRun hold_across(const model::DeviceConfig& cfg, const FakeServer& fake, double duration) {
  model::RobotModel model(cfg);
  const VecJ q0 = mid_range(cfg);
  model.update(q0, VecJ::Zero(cfg.dofs));
  const VecT x0 = model.ee_position();
  task::FunctionExercise hold(q0, x0, duration, [q0, x0](double, control::Reference& r) {
    r.joint_space = true;
    r.q = q0;
    r.qd.setZero(q0.size());
    r.qdd.setZero(q0.size());
    r.x = x0;
    r.xd.setZero(x0.size());
    r.xdd.setZero(x0.size());
  });
  ZeroCommand zero(cfg);
  runtime::SafetySupervisor safety(cfg);
  runtime::UdpRobot io(cfg, fake.url());
  io.attach_supervisor(&safety);
  HoldRun run;
  run.episode = task::run_episode(io, &io, cfg, model, zero, hold, safety, task::EpisodeOptions{});
  io.bye();
  run.frames = io.frames();
  run.frames_lost = io.frames_lost();
  run.stale_reads = io.stale_reads();
  run.fault = io.fault();
  run.unit = io.unit_identity();
  return run;
}

// Frames 0.. on the control grid, frame `at` replaced by `odd`.
std::function<std::optional<FakeFrame>(int)> grid_with(double T, int at, FakeFrame odd,
                                                       int last = 1000000) {
  return [=](int i) -> std::optional<FakeFrame> {
    if (i > last) return std::nullopt;
    if (i == at) return odd;
    return FakeFrame{static_cast<uint64_t>(i), i * T};
  };
}

}  // namespace

TEST(UdpTransport, ClockWithOnePercentLossMatchesInProcessWithinTenPercent) {
  const auto dev = model::load_device("cbm-motus");
  const uint64_t seed = 3;
  // The unit's power-on calibration (in process, on the same unit the server draws).
  const auto rec = experiments::obtain_calibration(dev, seed, "", false);
  const auto friction = rec.friction_model();
  const auto local = experiments::run_clock(dev, seed, &friction);
  task::SimServerOptions o;
  o.seed = seed;
  o.loss = 0.01;
  o.episodes = 1;
  ServerThread srv(dev, o);
  const auto remote = experiments::run_clock(dev, seed, &friction, srv.url());
  ASSERT_TRUE(local.episode.completed);
  ASSERT_TRUE(remote.episode.completed) << remote.episode.trip.describe(dev.config);
  EXPECT_GT(remote.frames_lost, 0u);  // the loss happened (about 1 % of 4000 frames)
  EXPECT_LT(remote.frames_lost, 120u);
  EXPECT_NEAR(remote.report.mean, local.report.mean, 0.10 * local.report.mean);
  EXPECT_NEAR(remote.report.max, local.report.max, 0.10 * local.report.max);
}

TEST(UdpTransport, AHundredMillisecondBlackoutTripsTheWatchdog) {
  const auto dev = model::load_device("cbm-motus");
  const auto& cfg = dev.config;
  task::SimServerOptions o;
  o.seed = 1;
  o.blackout_at_s = 1.0;
  o.blackout_ms = 100.0;
  o.episodes = 1;
  ServerThread srv(dev, o);
  const auto run = experiments::run_clock(dev, 1, &cfg.model_friction, srv.url());
  ASSERT_FALSE(run.episode.completed);
  const auto& trip = run.episode.trip;
  // The last frame before the blackout is at t < 1.0; nothing new for safety.watchdog_s: the
  // frame stops advancing.
  EXPECT_EQ(trip.cause, runtime::TripCause::kStaleMeasurement) << trip.describe(cfg);
  EXPECT_GE(trip.t, 1.0 - 2.0 * cfg.control_period_s);
  EXPECT_LT(trip.t, 1.0);
  EXPECT_EQ(run.stale_reads, 1u);  // one read waited the watchdog time out, then it stopped
  srv.finish();
  EXPECT_EQ(srv.server.stats().watchdog_stops, 1u);  // the drive zeroed its actuators too
}

TEST(UdpTransport, BadUrlsAndOptionsAreRefused) {
  std::string host;
  int port = 0;
  for (const char* bad : {"tcp://127.0.0.1:5600", "udp://127.0.0.1", "udp://localhost:5600",
                          "udp://127.0.0.1:0", "udp://127.0.0.1:70000", "udp://127.0.0.1:5x"})
    EXPECT_THROW(runtime::udp::parse_url(bad, "--robot", host, port), ConfigError) << bad;
  runtime::udp::parse_url("udp://127.0.0.1:5600", "--robot", host, port);
  EXPECT_EQ(host, "127.0.0.1");
  EXPECT_EQ(port, 5600);
  const auto dev = model::load_device("cbm-motus");
  task::SimServerOptions o;
  o.loss = 1.0;
  EXPECT_THROW(task::SimServer(dev, o), ConfigError);
  std::string out, err;
  EXPECT_EQ(test::run_cli({"sim-server", "--port", "5600", "--loss", "0.9"}, &out, &err), 2);
  EXPECT_EQ(test::run_cli({"sim-server", "--port", "5600", "--blackout-at", "1"}, &out, &err), 2);
  EXPECT_NE(err.find("--blackout-ms"), std::string::npos) << err;
  EXPECT_EQ(test::run_cli({"clock", "--no-db", "--robot", "udp://127.0.0.1:x"}, &out, &err), 2);
  // Friction compensation across the transport needs the robot's own calibration record.
  EXPECT_EQ(test::run_cli({"clock", "--no-db", "--robot", "udp://127.0.0.1:5600"}, &out, &err), 2);
  EXPECT_NE(err.find("--calibration"), std::string::npos) << err;
}

// Issue 34, serious 2: a frame numbered 2^64-1 ended a 40 s clock after 1 s with exit 0,
// "completed": true and frames_lost 1.8e19. Now it is a transport fault: the supervisor trips
// at the last good frame, nothing is counted lost, and the episode is not completed.
TEST(UdpTransport, ASequenceNumberFarAheadIsATransportFaultNotACompletedRun) {
  const auto dev = model::load_device("cbm-motus");
  const auto& cfg = dev.config;
  const double T = cfg.control_period_s;
  const uint64_t rogue = std::numeric_limits<uint64_t>::max();
  FakeServer fake(cfg, grid_with(T, 100, {rogue, 40.0}));
  const auto run = hold_across(cfg, fake, 40.0);
  const auto& trip = run.episode.trip;
  EXPECT_FALSE(run.episode.completed);
  EXPECT_EQ(trip.cause, runtime::TripCause::kTransportFault) << trip.describe(cfg);
  EXPECT_NEAR(trip.t, 99 * T, 1e-12);  // the last good frame's time stamp
  EXPECT_EQ(trip.limit, 100.0);        // the number expected
  EXPECT_EQ(run.frames, 100u);
  EXPECT_EQ(run.frames_lost, 0u);
  EXPECT_EQ(run.unit.text(), "fake serial F-1");  // what the server's kAccept said
  EXPECT_NE(run.fault.find("18446744073709551615 where 100 was expected"), std::string::npos)
      << run.fault;
  EXPECT_NE(trip.describe(cfg).find("transport fault"), std::string::npos) << trip.describe(cfg);
  // The fault is latched: no frame after it was taken (the fake sent one more after the trip's
  // command and then saw the bye).
  EXPECT_EQ(fake.frames_sent, 102);
}

// The window, both ways (cbm-motus: watchdog 50 ms = 5 periods, window 2 x 5 + 1 = 11): a frame
// 11 after the last is taken (10 counted lost), 12 after is a fault; one 10 behind is an old
// duplicate (dropped: the read finds nothing new), 11 behind is a fault.
TEST(UdpTransport, TheSequenceWindowHoldsBothWays) {
  const auto dev = model::load_device("cbm-motus");
  const auto& cfg = dev.config;
  const double T = cfg.control_period_s;
  Command zero;
  zero.mode = cfg.native_command_mode();
  zero.value = VecJ::Zero(cfg.dofs);
  {
    // 0..9, then 20 (= 9 + 11), then 32 (= 20 + 12).
    FakeServer fake(cfg, [T](int i) -> std::optional<FakeFrame> {
      if (i < 10) return FakeFrame{static_cast<uint64_t>(i), i * T};
      if (i == 10) return FakeFrame{20, 20 * T};
      if (i == 11) return FakeFrame{32, 32 * T};
      return std::nullopt;
    });
    runtime::UdpRobot io(cfg, fake.url());
    EXPECT_EQ(io.sequence_window(), 11u);
    io.reset(mid_range(cfg));
    for (int i = 0; i < 11; ++i) {
      EXPECT_NEAR(io.read().t, (i < 10 ? i : 20) * T, 1e-12) << i;
      io.write(zero);
    }
    EXPECT_EQ(io.frames_lost(), 10u);
    EXPECT_EQ(io.fault(), "");
    EXPECT_NEAR(io.read().t, 20 * T, 1e-12);  // the fault: the last good frame, unchanged
    EXPECT_NE(io.fault().find("frame sequence number 32 where 21 was expected"), std::string::npos)
        << io.fault();
    EXPECT_EQ(io.frames(), 11u);
    io.write(zero);
    io.bye();
  }
  {
    // 0..29, then 19 (10 behind 29: dropped), 30, then 19 (11 behind 30: a fault).
    FakeServer fake(cfg, [T](int i) -> std::optional<FakeFrame> {
      if (i < 30) return FakeFrame{static_cast<uint64_t>(i), i * T};
      if (i == 30 || i == 32) return FakeFrame{19, 19 * T};
      if (i == 31) return FakeFrame{30, 30 * T};
      return std::nullopt;
    });
    runtime::UdpRobot io(cfg, fake.url());
    io.reset(mid_range(cfg));
    for (int i = 0; i < 30; ++i) {
      io.read();
      io.write(zero);
    }
    EXPECT_NEAR(io.read().t, 29 * T, 1e-12);  // 19 dropped: nothing new
    EXPECT_EQ(io.stale_reads(), 1u);
    EXPECT_EQ(io.fault(), "");
    io.write(zero);
    EXPECT_NEAR(io.read().t, 30 * T, 1e-12);
    io.write(zero);
    EXPECT_NEAR(io.read().t, 30 * T, 1e-12);
    EXPECT_NE(io.fault().find("frame sequence number 19 where 31 was expected"), std::string::npos)
        << io.fault();
    io.write(zero);
    io.bye();
  }
}

// An episode that ends before its exercise does is never completed: a frame whose time stamp
// jumps past the end (with a valid sequence number) is a gap, reported at the last good tick.
// The end reached, with or without its last frame (a lost one), completes.
TEST(UdpTransport, AnEpisodeWhoseMeasurementsJumpPastItsEndIsNotCompleted) {
  const auto dev = model::load_device("cbm-motus");
  const auto& cfg = dev.config;
  const double T = cfg.control_period_s;
  {
    FakeServer fake(cfg, grid_with(T, 100, {100, 40.0}));
    const auto run = hold_across(cfg, fake, 2.0);
    EXPECT_FALSE(run.episode.completed);
    EXPECT_EQ(run.episode.trip.cause, runtime::TripCause::kMeasurementGap)
        << run.episode.trip.describe(cfg);
    EXPECT_NEAR(run.episode.trip.t, 99 * T, 1e-12);
    EXPECT_NEAR(run.episode.trip.value, 40.0 - 99 * T, 1e-9);
    EXPECT_EQ(run.episode.log.rows(), 100u);
  }
  {
    FakeServer fake(cfg, grid_with(T, -1, {0, 0.0}));
    const auto run = hold_across(cfg, fake, 2.0);
    EXPECT_TRUE(run.episode.completed) << run.episode.trip.describe(cfg);
    EXPECT_EQ(run.episode.log.rows(), 201u);  // 0 .. 2 s
  }
  {
    // The final frame (200, t = 2 s) lost: 201 at 2.01 s ends it.
    FakeServer fake(cfg, grid_with(T, 200, {201, 201 * T}));
    const auto run = hold_across(cfg, fake, 2.0);
    EXPECT_TRUE(run.episode.completed) << run.episode.trip.describe(cfg);
    EXPECT_EQ(run.episode.log.rows(), 200u);
  }
}

// A NaN time stamp was reported as "safety stop at t = 0 s": now at the last good time stamp,
// with the cause; in the first frame, at the start, saying so.
TEST(UdpTransport, ANaNTimeStampIsReportedAtTheLastGoodTime) {
  const auto dev = model::load_device("cbm-motus");
  const auto& cfg = dev.config;
  const double T = cfg.control_period_s;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  {
    FakeServer fake(cfg, grid_with(T, 100, {100, nan}));
    const auto run = hold_across(cfg, fake, 40.0);
    const auto& trip = run.episode.trip;
    EXPECT_FALSE(run.episode.completed);
    EXPECT_EQ(trip.cause, runtime::TripCause::kNonFiniteMeasurement);
    EXPECT_NEAR(trip.t, 99 * T, 1e-12);
    const std::string why = trip.describe(cfg);
    EXPECT_NE(why.find("safety stop at t = 0.99 s"), std::string::npos) << why;
    EXPECT_NE(why.find("time stamp is not finite (nan"), std::string::npos) << why;
  }
  {
    FakeServer fake(cfg, grid_with(T, 0, {0, nan}));
    const auto run = hold_across(cfg, fake, 40.0);
    const std::string why = run.episode.trip.describe(cfg);
    EXPECT_EQ(run.episode.trip.cause, runtime::TripCause::kNonFiniteMeasurement);
    EXPECT_NE(why.find("safety stop at t = 0 s"), std::string::npos) << why;
    EXPECT_NE(why.find("episode's first frame"), std::string::npos) << why;
  }
}

// Issue 34, serious 3: commands and resets carrying a running session's number from another
// port drove the actuators and ended the episode. The episode is its client's (address, port,
// token): a stranger's command (with the session and even the token), reset and bye, and the
// client's own commands under a wrong token, are dropped and counted; the robot does not move
// and the episode goes on.
TEST(UdpTransport, AStrangersCommandResetAndByeAreDroppedAndCounted) {
  const auto dev = model::load_device("cbm-motus");
  const auto& cfg = dev.config;
  const int n = cfg.dofs;
  task::SimServerOptions o;
  o.seed = 1;
  ServerThread srv(dev, o);
  RawClient a(srv.server.port()), stranger(srv.server.port());
  const VecJ q0 = mid_range(cfg);
  // One episode of the client `a` (zero commands, at rest); `push` sends 3 A on every joint
  // after each of its commands from tick 10 to 29 (so that each would be the newest the server
  // holds) and a reset, a reset of the next session and a bye at tick 30. Returns the largest
  // |q_true - q0| over the episode.
  auto episode = [&](uint32_t session, uint64_t running_token, bool own_push) {
    a.send(reset_packet(session, running_token, q0));
    const auto ok = a.receive<udp::AcceptPacket>(udp::Type::kAccept, 2.0);
    EXPECT_TRUE(ok);
    if (!ok) return std::pair<double, uint64_t>{0.0, 0};
    const uint64_t token = ok->h.token;
    EXPECT_NE(token, 0u);
    EXPECT_EQ(std::string(ok->device), "cbm-motus");
    EXPECT_EQ(std::string(ok->unit), "seed 1");
    double deviation = 0.0;
    for (int i = 0; i < 60; ++i) {
      const auto m = a.receive<udp::MeasurementPacket>(udp::Type::kMeasurement, 1.0);
      EXPECT_TRUE(m) << "no frame at tick " << i;
      if (!m) break;
      EXPECT_EQ(m->h.session, session);
      EXPECT_EQ(m->h.token, token);
      for (int j = 0; j < n; ++j) deviation = std::max(deviation, std::abs(m->true_q[j] - q0[j]));
      a.send(command_packet(session, token, m->h.seq, n, 0.0));
      if (i >= 10 && i < 30) {
        if (own_push) {
          a.send(command_packet(session, token, m->h.seq, n, 3.0));
        } else {
          stranger.send(command_packet(session, token, m->h.seq, n, 3.0));
          a.send(command_packet(session, token ^ 1u, m->h.seq, n, 3.0));
        }
      }
      if (i == 30 && !own_push) {
        stranger.send(reset_packet(session, token, q0));
        stranger.send(reset_packet(session + 1, token, q0));
        stranger.send(bye_packet(session, token, n));
      }
    }
    return std::pair<double, uint64_t>{deviation, token};
  };
  const auto [still, token] = episode(77, 0, false);
  // The same 3 A from the client itself (its next episode, started with its running token):
  // what the strangers' commands would have done had they been obeyed.
  const auto [pushed, token2] = episode(78, token, true);
  a.send(bye_packet(78, token2, n));
  EXPECT_FALSE(stranger.receive<udp::AcceptPacket>(udp::Type::kAccept, 0.05));
  srv.finish();
  const auto& st = srv.server.stats();
  EXPECT_EQ(st.episodes, 2u);
  EXPECT_EQ(st.foreign_dropped, 20u + 20u + 3u);
  // Measured: 3e-6 m at rest (the cogging against the friction's bristles), 0.26 m pushed.
  EXPECT_LT(still, 1e-4) << "pushed: " << pushed;
  EXPECT_GT(pushed, 1e-2) << "still: " << still;
}

// A start position the plant cannot take is refused, naming the joint; the server serves the
// next good one and tells the client the unit it simulates.
TEST(UdpTransport, AStartOutsideTheJointRangeIsRefusedAndTheUnitIsReported) {
  const auto dev = model::load_device("cbm-motus");
  const auto& cfg = dev.config;
  task::SimServerOptions o;
  o.seed = 3;
  o.episodes = 1;
  ServerThread srv(dev, o);
  EXPECT_EQ(srv.server.unit_identity().text(), "cbm-motus seed 3");
  runtime::UdpRobot io(cfg, srv.url());
  VecJ q0 = mid_range(cfg);
  q0[1] = std::numeric_limits<double>::quiet_NaN();
  try {
    io.reset(q0);
    ADD_FAILURE() << "a NaN start was taken";
  } catch (const RunFailure& e) {
    EXPECT_NE(std::string(e.what()).find("joint " + cfg.joint_names[1]), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("not finite"), std::string::npos) << e.what();
  }
  q0[1] = cfg.safety.joint_position_max[1] + 1e-6;
  try {
    io.reset(q0);
    ADD_FAILURE() << "a start beyond the range was taken";
  } catch (const RunFailure& e) {
    EXPECT_NE(std::string(e.what()).find("outside its range"), std::string::npos) << e.what();
  }
  q0[1] = cfg.safety.joint_position_max[1];  // the range's end is inside it
  io.reset(q0);
  EXPECT_EQ(io.unit_identity().device, "cbm-motus");
  EXPECT_EQ(io.unit_identity().unit, "seed 3");
  EXPECT_EQ(io.unit_identity().text(), "cbm-motus seed 3");
  io.bye();
  srv.finish();
  EXPECT_EQ(srv.server.stats().resets_refused, 2u);
  EXPECT_EQ(srv.server.stats().episodes, 1u);
}

// The server's port is its own: no second socket can bind it and take the episode's datagrams.
TEST(UdpTransport, TheServersPortIsNotShared) {
  const auto dev = model::load_device("cbm-motus");
  task::SimServerOptions o;
  task::SimServer first(dev, o);
  o.port = first.port();
  EXPECT_THROW(task::SimServer(dev, o), RunFailure);
}
