// The console's HTTP routes (console/server.hpp) on a loopback port: the contract's keys, 400
// with a reason for a malformed or out-of-range command and nothing changed, 403 for another
// origin or host, 413 for an oversized body, the page's files, and a clear error for a missing
// web root. The session is not stepped here: a refused request never reaches the tick.
#include <gtest/gtest.h>

#include <fstream>
#include <thread>

#include "../test_util.hpp"
#include "console_fixture.hpp"
#include "rehab/console/server.hpp"
#include "rehab/core/error.hpp"
// Last: httplib brings <resolv.h>, whose _res macro breaks Eigen's headers parsed after it.
#include <httplib.h>

namespace rehab::console {
namespace {

using test_fixture::calibration;
using test_fixture::motus;

class ConsoleServerTest : public ::testing::Test {
 protected:
  ConsoleServerTest() : dir("rehab_web_"), session(motus(), calibration(), {}) {
    std::ofstream(dir.path / "index.html") << "<!doctype html><title>console</title>";
    ServerOptions o;
    o.port = 0;
    o.web_root = dir.path.string();
    server = std::make_unique<ConsoleServer>(session, o);
    thread = std::thread([this] { server->serve(); });
    client = std::make_unique<httplib::Client>("127.0.0.1", server->port());
    client->set_connection_timeout(5);
  }
  ~ConsoleServerTest() override {
    server->stop();
    thread.join();
  }
  std::string own_origin() const { return "http://127.0.0.1:" + std::to_string(server->port()); }

  test::TempDir dir;
  ConsoleSession session;
  std::unique_ptr<ConsoleServer> server;
  std::thread thread;
  std::unique_ptr<httplib::Client> client;
};

TEST_F(ConsoleServerTest, TheStateHasTheContractsKeys) {
  const auto res = client->Get("/api/state");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  const auto j = nlohmann::json::parse(res->body);
  for (const char* key : {"t", "device", "exercise", "running", "fault", "x", "force_n"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["device"], "cbm-motus");
  EXPECT_EQ(j["exercise"], "clock");
  EXPECT_FALSE(j["running"].get<bool>());
  EXPECT_TRUE(j["fault"].is_null());
  EXPECT_EQ(j["x"].size(), 2u);
  EXPECT_EQ(j["force_n"].size(), 2u);
}

TEST_F(ConsoleServerTest, AMalformedOrOutOfRangeCommandIs400WithAReasonAndChangesNothing) {
  const auto before = session.snapshot();
  const httplib::Headers own = {{"Origin", own_origin()}};
  const struct {
    const char* path;
    const char* body;
  } cases[] = {
      {"/api/start", R"({"exercise":"clock","controller":"impedance","kp":1e9,"kd":10})"},
      {"/api/start", R"({"exercise":"clock","controller":"impedance","kp":100})"},
      {"/api/start", "not json"},
      {"/api/patient", R"({"x":[5,5]})"},
      {"/api/patient", R"({"x":"left"})"},
      {"/api/estop", R"({"really":true})"},
      {"/api/reset", "[]"},
  };
  for (const auto& c : cases) {
    const auto res = client->Post(c.path, own, c.body, "application/json");
    ASSERT_TRUE(res) << c.path;
    EXPECT_EQ(res->status, 400) << c.path << " " << c.body;
    const auto j = nlohmann::json::parse(res->body);
    ASSERT_TRUE(j.contains("error"));
    EXPECT_FALSE(j["error"].get<std::string>().empty());
  }
  // Nothing reached the tick: no command is waiting, the state is the one before.
  session.step();
  const auto after = session.snapshot();
  EXPECT_EQ(after.tick, before.tick + 1);
  EXPECT_FALSE(after.running);
  EXPECT_FALSE(after.tripped);
  EXPECT_FALSE(after.patient_active);
  EXPECT_DOUBLE_EQ(after.kp_n_per_m, before.kp_n_per_m);
}

TEST_F(ConsoleServerTest, AnotherOriginOrHostIsRefusedWith403) {
  const auto bad_origin = client->Post(
      "/api/estop", httplib::Headers{{"Origin", "http://evil.example"}}, "", "application/json");
  ASSERT_TRUE(bad_origin);
  EXPECT_EQ(bad_origin->status, 403);
  const auto other_port = client->Post(
      "/api/estop", httplib::Headers{{"Origin", "http://127.0.0.1:1"}}, "", "application/json");
  ASSERT_TRUE(other_port);
  EXPECT_EQ(other_port->status, 403);
  const auto bad_host = client->Get("/api/state", httplib::Headers{{"Host", "rebound.example:80"}});
  ASSERT_TRUE(bad_host);
  EXPECT_EQ(bad_host->status, 403);
  session.step();
  EXPECT_FALSE(session.snapshot().tripped);  // the refused e-stop never reached the tick
  const auto localhost = client->Get(
      "/api/state",
      httplib::Headers{{"Origin", "http://localhost:" + std::to_string(server->port())}});
  ASSERT_TRUE(localhost);
  EXPECT_EQ(localhost->status, 200);
}

TEST_F(ConsoleServerTest, AnOversizedBodyIs413AndUnknownRoutes404) {
  const std::string big(kMaxRequestBodyBytes + 1, ' ');
  const auto res = client->Post("/api/patient", big, "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 413);
  const auto unknown = client->Get("/api/nothing");
  ASSERT_TRUE(unknown);
  EXPECT_EQ(unknown->status, 404);
  EXPECT_TRUE(nlohmann::json::parse(unknown->body).contains("error"));
}

TEST_F(ConsoleServerTest, ThePageIsServedFromTheWebRoot) {
  const auto res = client->Get("/");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_NE(res->body.find("<title>console</title>"), std::string::npos);
}

TEST(ConsoleServerSetup, AMissingPageOrABadAddressIsAConfigurationError) {
  ConsoleSession session(motus(), calibration(), {});
  ServerOptions o;
  o.port = 0;
  o.web_root = "/nonexistent/share/rehab/web";
  try {
    ConsoleServer server(session, o);
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/share/rehab/web"), std::string::npos)
        << e.what();
  }
  o.web_root = "/tmp";
  o.bind_address = "localhost.example";
  EXPECT_THROW({ ConsoleServer bad(session, o); }, ConfigError);
  EXPECT_TRUE(origin_allowed("", {"http://127.0.0.1:8080"}));
  EXPECT_FALSE(origin_allowed("http://127.0.0.1:8081", {"http://127.0.0.1:8080"}));
}

}  // namespace
}  // namespace rehab::console
