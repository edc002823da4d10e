// The UDP transport (runtime/udp_transport.hpp): the clock exercise across it at the device's
// control rate with 1 % injected loss gives the in-process errors within 10 %; a 100 ms blackout
// trips the controller's supervisor within the watchdog time and the server's drive watchdog;
// bad URLs and options are refused. The server runs in a thread of the test (the same code as
// `rehab sim-server`, whose CLI is tested at the end).
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "../test_util.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/zollo/calibration.hpp"
#include "rehab/experiments/zollo/planar.hpp"
#include "rehab/runtime/udp_transport.hpp"

using namespace rehab;

namespace {

// Serves `options` in a thread for the life of the object.
struct ServerThread {
  runtime::SimServer server;
  std::atomic<bool> stop{false};
  std::thread thread;
  ServerThread(const model::Device& dev, const runtime::SimServerOptions& o)
      : server(dev, o), thread([this] { server.serve(stop); }) {}
  ~ServerThread() {
    stop = true;
    thread.join();
  }
  std::string url() const { return "udp://127.0.0.1:" + std::to_string(server.port()); }
};

}  // namespace

TEST(UdpTransport, ClockWithOnePercentLossMatchesInProcessWithinTenPercent) {
  const auto dev = model::load_device("cbm-motus");
  const uint64_t seed = 3;
  // The unit's power-on calibration (in process, on the same unit the server draws).
  const auto rec = experiments::obtain_calibration(dev, seed, "", false);
  const auto friction = rec.friction_model();
  const auto local = experiments::run_clock(dev, seed, &friction);
  runtime::SimServerOptions o;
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
  runtime::SimServerOptions o;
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
  srv.stop = true;
  srv.thread.join();
  srv.thread = std::thread([] {});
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
  runtime::SimServerOptions o;
  o.loss = 1.0;
  EXPECT_THROW(runtime::SimServer(dev, o), ConfigError);
  std::string out, err;
  EXPECT_EQ(test::run_cli({"sim-server", "--port", "5600", "--loss", "0.9"}, &out, &err), 2);
  EXPECT_EQ(test::run_cli({"sim-server", "--port", "5600", "--blackout-at", "1"}, &out, &err), 2);
  EXPECT_NE(err.find("--blackout-ms"), std::string::npos) << err;
  EXPECT_EQ(test::run_cli({"clock", "--no-db", "--robot", "udp://127.0.0.1:x"}, &out, &err), 2);
  // Friction compensation across the transport needs the robot's own calibration record.
  EXPECT_EQ(test::run_cli({"clock", "--no-db", "--robot", "udp://127.0.0.1:5600"}, &out, &err), 2);
  EXPECT_NE(err.find("--calibration"), std::string::npos) << err;
}
