// The console's HTTP routes (console/server.hpp) on a loopback port: the contract's keys, 400
// with a reason for a malformed or out-of-range command and nothing changed, 403 for another
// origin or host, 413 for an oversized body, the header rules on the head as sent (raw
// sockets), the page's files, and a clear error for a missing web root; then, with the session's
// threads running, the e-stop beside many event streams (reading and not), the stream cap, the
// request deadline and the reserved threads.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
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

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// A TCP connection to the server that sends exactly the bytes given (httplib's client adds and
// normalises headers). `receive_buffer` > 0 shrinks the socket's receive buffer before connecting
// (a client that does not read then fills it within a few frames).
class RawConnection {
 public:
  explicit RawConnection(int port, int receive_buffer = 0) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    if (receive_buffer > 0)
      ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &receive_buffer, sizeof(receive_buffer));
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0;
  }
  ~RawConnection() {
    if (fd_ >= 0) ::close(fd_);
  }
  RawConnection(const RawConnection&) = delete;
  RawConnection& operator=(const RawConnection&) = delete;

  bool connected() const { return connected_; }
  int fd() const { return fd_; }
  bool send(const std::string& bytes) {
    size_t off = 0;
    while (off < bytes.size()) {
      const ssize_t n = ::send(fd_, bytes.data() + off, bytes.size() - off, MSG_NOSIGNAL);
      if (n <= 0) return false;
      off += static_cast<size_t>(n);
    }
    return true;
  }
  // Reads what is there within `timeout`; returns false once the server closed the connection.
  bool read_some(std::string& into, std::chrono::milliseconds timeout) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(timeout.count())) <= 0) return true;
    char buf[8192];
    const ssize_t n = ::recv(fd_, buf, sizeof(buf), 0);
    if (n <= 0) return false;
    into.append(buf, static_cast<size_t>(n));
    return true;
  }
  // One whole response (head and its Content-Length body), or what came before the server
  // closed the connection or `timeout` ran out.
  std::string response(std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    std::string r;
    const auto give_up = Clock::now() + timeout;
    while (Clock::now() < give_up) {
      const size_t end = r.find("\r\n\r\n");
      if (end != std::string::npos) {
        const size_t cl = r.find("Content-Length: ");
        const size_t length =
            cl == std::string::npos || cl > end ? 0 : std::stoul(r.substr(cl + 16));
        if (r.size() >= end + 4 + length) return r;
      }
      if (!read_some(r, std::chrono::milliseconds(20))) return r;
    }
    return r;
  }
  // Whether the server closes the connection within `timeout` (reading and dropping any data).
  bool closed_within(std::chrono::milliseconds timeout) {
    std::string ignored;
    const auto give_up = Clock::now() + timeout;
    while (Clock::now() < give_up)
      if (!read_some(ignored, std::chrono::milliseconds(20))) return true;
    return false;
  }

 private:
  int fd_ = -1;
  bool connected_ = false;
};

// The status of a raw response ("HTTP/1.1 403 Forbidden..."); 0 for none (a closed connection).
int status_of(const std::string& response) {
  if (response.rfind("HTTP/1.1 ", 0) != 0 || response.size() < 12) return 0;
  return std::stoi(response.substr(9, 3));
}

std::string body_of(const std::string& response) {
  const size_t end = response.find("\r\n\r\n");
  return end == std::string::npos ? "" : response.substr(end + 4);
}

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

TEST_F(ConsoleServerTest, TheHeaderRulesHoldOnTheHeadAsSent) {
  const std::string host = "127.0.0.1:" + std::to_string(server->port());
  const std::string origin = own_origin();
  const struct {
    const char* what;
    std::string request;
    int status;
  } cases[] = {
      {"HTTP/1.0 without Host", "POST /api/estop HTTP/1.0\r\nContent-Length: 0\r\n\r\n", 400},
      {"HTTP/1.1 without Host", "POST /api/estop HTTP/1.1\r\nContent-Length: 0\r\n\r\n", 400},
      {"an empty Host", "POST /api/estop HTTP/1.1\r\nHost:\r\nContent-Length: 0\r\n\r\n", 400},
      {"a blank Host", "POST /api/estop HTTP/1.1\r\nHost:  \r\nContent-Length: 0\r\n\r\n", 400},
      {"two Host headers, both the console's",
       "POST /api/estop HTTP/1.1\r\nHost: " + host + "\r\nHost: " + host +
           "\r\nContent-Length: 0\r\n\r\n",
       400},
      {"two Origin headers, both the console's",
       "POST /api/estop HTTP/1.1\r\nHost: " + host + "\r\nOrigin: " + origin +
           "\r\nOrigin: " + origin + "\r\nContent-Length: 0\r\n\r\n",
       403},
      {"the console's Origin, then another",
       "POST /api/estop HTTP/1.1\r\nHost: " + host + "\r\nOrigin: " + origin +
           "\r\norigin: http://evil.example\r\nContent-Length: 0\r\n\r\n",
       403},
      {"an empty Origin",
       "POST /api/estop HTTP/1.1\r\nHost: " + host + "\r\nOrigin:\r\nContent-Length: 0\r\n\r\n",
       403},
      {"Content-Length: -5",
       "POST /api/estop HTTP/1.1\r\nHost: " + host + "\r\nContent-Length: -5\r\n\r\n", 400},
      {"Content-Length: 0x0",
       "POST /api/estop HTTP/1.1\r\nHost: " + host + "\r\nContent-Length: 0x0\r\n\r\n", 400},
      {"two Content-Length headers",
       "POST /api/estop HTTP/1.1\r\nHost: " + host +
           "\r\nContent-Length: 0\r\nContent-Length: 0\r\n\r\n",
       400},
      {"a header line ending in a bare LF",
       "POST /api/estop HTTP/1.1\r\nHost: " + host + "\nContent-Length: 0\r\n\r\n", 400},
      {"a folded header line",
       "POST /api/estop HTTP/1.1\r\nHost: " + host + "\r\n X: y\r\nContent-Length: 0\r\n\r\n", 400},
      {"an encoded NUL in the path", "GET /index.html%00.js HTTP/1.1\r\nHost: " + host + "\r\n\r\n",
       400},
      {"an encoded line feed in the path",
       "GET /api/state%0a HTTP/1.1\r\nHost: " + host + "\r\n\r\n", 400},
  };
  for (const auto& c : cases) {
    RawConnection conn(server->port());
    ASSERT_TRUE(conn.connected());
    ASSERT_TRUE(conn.send(c.request));
    const std::string res = conn.response();
    EXPECT_EQ(status_of(res), c.status) << c.what << ":\n" << res;
    EXPECT_NE(body_of(res).find("\"error\""), std::string::npos) << c.what << ":\n" << res;
    EXPECT_EQ(res.find("<title>console</title>"), std::string::npos) << c.what;
    EXPECT_TRUE(conn.closed_within(std::chrono::seconds(5))) << c.what << ": left open";
  }
  session.step();
  EXPECT_FALSE(session.snapshot().tripped);  // none of the refused e-stops reached the tick

  // The same requests kept to the rules pass (the page's own file, the state).
  for (const std::string& ok : {"GET /index.html HTTP/1.1\r\nHost: " + host + "\r\n\r\n",
                                "GET /api/state HTTP/1.1\r\nHost: " + host +
                                    "\r\nOrigin: " + origin + "\r\nContent-Length: 0\r\n\r\n",
                                "GET /api/state HTTP/1.0\r\nHost: localhost:" +
                                    std::to_string(server->port()) + "\r\n\r\n"}) {
    RawConnection conn(server->port());
    ASSERT_TRUE(conn.send(ok));
    const std::string res = conn.response();
    EXPECT_EQ(status_of(res), 200) << ok << res;
  }
}

TEST_F(ConsoleServerTest, TheFaviconIsNoContentUnlessThePageHasOne) {
  const auto res = client->Get("/favicon.ico");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 204);
  EXPECT_TRUE(res->body.empty());
  std::ofstream(dir.path / "favicon.svg") << "<svg xmlns=\"http://www.w3.org/2000/svg\"/>";
  const auto svg = client->Get("/favicon.svg");
  ASSERT_TRUE(svg);
  EXPECT_EQ(svg->status, 200);
  EXPECT_EQ(svg->get_header_value("Content-Type"), "image/svg+xml");
  // The built page links the icon it ships (web/index.html, web/public/favicon.svg).
  const std::filesystem::path web = std::filesystem::path(REHAB_TEST_DATA_DIR) / "../../web";
  std::ifstream page(web / "index.html");
  const std::string html((std::istreambuf_iterator<char>(page)), {});
  EXPECT_NE(html.find("rel=\"icon\" type=\"image/svg+xml\" href=\"./favicon.svg\""),
            std::string::npos);
  EXPECT_TRUE(std::filesystem::is_regular_file(web / "public" / "favicon.svg"));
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

// A session running its own threads (the tick at the control period, normal scheduling: a
// SCHED_FIFO thread here would take time from timing tests CTest runs beside it) and a server
// over it.
class LiveConsole {
 public:
  explicit LiveConsole(ServerOptions o = {})
      : dir_("rehab_web_"), session_(motus(), calibration(), session_options()) {
    std::ofstream(dir_.path / "index.html") << "<!doctype html><title>console</title>";
    o.port = 0;
    o.web_root = dir_.path.string();
    session_.start_threads();
    server_ = std::make_unique<ConsoleServer>(session_, o);
    thread_ = std::thread([this] { server_->serve(); });
  }
  ~LiveConsole() {
    server_->stop();
    thread_.join();
    session_.stop_threads();
  }
  LiveConsole(const LiveConsole&) = delete;
  LiveConsole& operator=(const LiveConsole&) = delete;

  ConsoleSession& session() { return session_; }
  ConsoleServer& server() { return *server_; }
  int port() const { return server_->port(); }
  std::string origin() const { return "http://127.0.0.1:" + std::to_string(port()); }
  std::string request(const std::string& method, const std::string& path,
                      const std::string& body = "") const {
    return method + " " + path + " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port()) +
           "\r\nOrigin: " + origin() +
           "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
           "\r\n\r\n" + body;
  }
  // A request on a connection of its own, as a page's fetch on a fresh connection; the response.
  std::string post(const std::string& path, const std::string& body = "") const {
    RawConnection c(port());
    if (!c.connected() || !c.send(request("POST", path, body))) return "";
    return c.response();
  }
  bool wait_for_streams(int n, std::chrono::seconds timeout) const {
    const auto give_up = Clock::now() + timeout;
    while (server_->streams() != n && Clock::now() < give_up)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    return server_->streams() == n;
  }
  // Asks for the event stream on `c` (the answer is read by the caller, or never).
  bool open_stream(RawConnection& c) const {
    return c.connected() && c.send(request("GET", "/api/stream"));
  }

 private:
  static SessionOptions session_options() {
    SessionOptions o;
    o.realtime = false;
    return o;
  }
  test::TempDir dir_;
  ConsoleSession session_;
  std::unique_ptr<ConsoleServer> server_;
  std::thread thread_;
};

// Drains the given connections on a thread of its own (viewers that read their stream) and
// counts what each received.
class Readers {
 public:
  explicit Readers(std::vector<RawConnection*> conns)
      : conns_(std::move(conns)), bytes_(conns_.size(), 0) {
    thread_ = std::thread([this] {
      std::vector<pollfd> fds;
      for (auto* c : conns_) fds.push_back({c->fd(), POLLIN, 0});
      char buf[65536];
      while (!stop_.load()) {
        if (::poll(fds.data(), fds.size(), 20) <= 0) continue;
        for (size_t i = 0; i < fds.size(); ++i) {
          if (!(fds[i].revents & (POLLIN | POLLHUP))) continue;
          const ssize_t n = ::recv(fds[i].fd, buf, sizeof(buf), 0);
          if (n > 0) bytes_[i] += static_cast<size_t>(n);
          if (n <= 0) fds[i].fd = -1;  // closed: poll ignores it from now on
        }
      }
    });
  }
  ~Readers() {
    stop_ = true;
    thread_.join();
  }
  /// Bytes each connection received (call after the readers stopped, or as a snapshot).
  size_t fewest_bytes() const { return *std::min_element(bytes_.begin(), bytes_.end()); }

 private:
  std::vector<RawConnection*> conns_;
  std::vector<size_t> bytes_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

// Resets the latched e-stop; the handle is at rest (nothing ran), so it is taken within a few
// ticks.
void reset_until_taken(const LiveConsole& console) {
  const auto give_up = Clock::now() + std::chrono::seconds(10);
  while (Clock::now() < give_up) {
    if (status_of(console.post("/api/reset")) == 200) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ADD_FAILURE() << "the reset was not taken within 10 s";
}

// Issue 34's requirement: with 100 event streams open, half of them never reading (their
// receive buffers shrunk so the server's writes to them block), the e-stop is answered and
// the supervisor tripped within 100 ms. Five e-stops (reset between); the medians are asserted,
// every one must come back (a hang fails on the response's 10 s timeout).
TEST(ConsoleServerThreads, TheEmergencyStopIsAnsweredWithin100msBeside100Streams) {
  LiveConsole console;
  constexpr int kReading = 50, kSilent = 50;
  std::vector<std::unique_ptr<RawConnection>> reading, silent;
  std::vector<RawConnection*> readers_of;
  for (int i = 0; i < kReading; ++i) {
    reading.push_back(std::make_unique<RawConnection>(console.port()));
    ASSERT_TRUE(reading.back()->connected());
    readers_of.push_back(reading.back().get());
  }
  for (int i = 0; i < kSilent; ++i) {
    silent.push_back(std::make_unique<RawConnection>(console.port(), /*receive_buffer=*/2048));
    ASSERT_TRUE(silent.back()->connected());
  }
  Readers readers(readers_of);  // reading before the first event is sent
  for (auto& c : reading) ASSERT_TRUE(console.open_stream(*c));
  for (auto& c : silent) ASSERT_TRUE(console.open_stream(*c));
  ASSERT_TRUE(console.wait_for_streams(kReading + kSilent, std::chrono::seconds(30)))
      << console.server().streams() << " streams";
  // Let the silent clients' buffers fill, so the server's writes to them block.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));

  std::vector<double> round_trip_s, latency_s;
  int fewest_streams = kReading + kSilent;
  for (int rep = 0; rep < 5; ++rep) {
    fewest_streams = std::min(fewest_streams, console.server().streams());
    const auto t0 = Clock::now();
    const std::string res = console.post("/api/estop");
    const double rt = seconds_since(t0);
    ASSERT_EQ(status_of(res), 200) << res;
    const auto state = nlohmann::json::parse(body_of(res));
    ASSERT_TRUE(state["fault"].is_object()) << state.dump();
    EXPECT_TRUE(state["fault"]["emergency_stop"].get<bool>());
    const double latency = state["fault"]["estop_latency_s"].get<double>();
    // From the request's arrival: after the client began, before its answer came back.
    EXPECT_GT(latency, 0.0);
    EXPECT_LE(latency, rt);
    EXPECT_TRUE(console.session().snapshot().tripped);
    EXPECT_EQ(console.session().snapshot().trip.cause, runtime::TripCause::kEmergencyStop);
    round_trip_s.push_back(rt);
    latency_s.push_back(latency);
    reset_until_taken(console);
  }
  EXPECT_GT(readers.fewest_bytes(), 0u) << "a reading viewer got no event";
  // The clients that never read are dropped once a write to them has been blocked for 2 s; the
  // reading ones stay.
  EXPECT_TRUE(console.wait_for_streams(kReading, std::chrono::seconds(30)))
      << console.server().streams() << " streams";
  const double rt_median = median(round_trip_s), lat_median = median(latency_s);
  const double rt_max = *std::max_element(round_trip_s.begin(), round_trip_s.end());
  const double lat_max = *std::max_element(latency_s.begin(), latency_s.end());
  EXPECT_LE(rt_median, 0.100);
  EXPECT_LE(lat_median, 0.100);
  std::printf(
      "[ figure   ] e-stop beside %d streams (%d reading, %d not; at least %d open): "
      "answered in %.1f ms median, %.1f ms max; tripped %.1f ms median, %.1f ms max after "
      "arrival (5 e-stops)\n",
      kReading + kSilent, kReading, kSilent, fewest_streams, 1e3 * rt_median, 1e3 * rt_max,
      1e3 * lat_median, 1e3 * lat_max);
  RecordProperty("estop_round_trip_median_ms", std::to_string(1e3 * rt_median));
  RecordProperty("estop_latency_median_ms", std::to_string(1e3 * lat_median));
}

TEST(ConsoleServerThreads, StartAndTheEmergencyStopAnswerBesideTwentyViewers) {
  LiveConsole console;
  std::vector<std::unique_ptr<RawConnection>> viewers;
  std::vector<RawConnection*> all;
  for (int i = 0; i < 20; ++i) {
    viewers.push_back(std::make_unique<RawConnection>(console.port()));
    ASSERT_TRUE(viewers.back()->connected());
    all.push_back(viewers.back().get());
  }
  Readers readers(all);
  for (auto& v : viewers) ASSERT_TRUE(console.open_stream(*v));
  ASSERT_TRUE(console.wait_for_streams(20, std::chrono::seconds(30)));
  const std::string started = console.post(
      "/api/start", R"({"exercise":"clock","controller":"impedance","kp":300,"kd":20})");
  ASSERT_EQ(status_of(started), 200) << started;
  EXPECT_TRUE(nlohmann::json::parse(body_of(started))["running"].get<bool>());
  const std::string stopped = console.post("/api/estop");
  ASSERT_EQ(status_of(stopped), 200) << stopped;
  EXPECT_TRUE(nlohmann::json::parse(body_of(stopped))["fault"]["emergency_stop"].get<bool>());
  EXPECT_TRUE(console.session().snapshot().tripped);
  EXPECT_FALSE(console.session().snapshot().running);  // the fault ended the exercise
  EXPECT_EQ(console.server().streams(), 20);           // and no viewer was dropped
  EXPECT_GT(readers.fewest_bytes(), 0u) << "a viewer got no event";
}

// The arrival is stamped before the handler runs: an e-stop whose body comes 300 ms after its
// head reports at least those 300 ms.
TEST(ConsoleServerThreads, TheEstopLatencyRunsFromTheRequestsArrival) {
  LiveConsole console;
  RawConnection c(console.port());
  ASSERT_TRUE(c.connected());
  const std::string whole = console.request("POST", "/api/estop", "{}");
  const auto t0 = Clock::now();
  ASSERT_TRUE(c.send(whole.substr(0, whole.size() - 1)));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_TRUE(c.send(whole.substr(whole.size() - 1)));
  const std::string res = c.response();
  const double rt = seconds_since(t0);
  ASSERT_EQ(status_of(res), 200) << res;
  const double latency =
      nlohmann::json::parse(body_of(res))["fault"]["estop_latency_s"].get<double>();
  EXPECT_GE(latency, 0.300);
  EXPECT_LE(latency, rt);
}

TEST(ConsoleServerThreads, AStreamBeyondTheCapIs503AndAClosedOneFreesItsSlot) {
  ServerOptions o;
  o.max_streams = 3;
  o.max_connections = 8;
  LiveConsole console(o);
  std::vector<std::unique_ptr<RawConnection>> streams;
  for (int i = 0; i < 3; ++i) {
    streams.push_back(std::make_unique<RawConnection>(console.port()));
    ASSERT_TRUE(console.open_stream(*streams.back()));
    EXPECT_EQ(status_of(streams.back()->response()), 200);
  }
  ASSERT_TRUE(console.wait_for_streams(3, std::chrono::seconds(10)));
  RawConnection beyond(console.port());
  ASSERT_TRUE(console.open_stream(beyond));
  const std::string refused = beyond.response();
  EXPECT_EQ(status_of(refused), 503) << refused;
  EXPECT_NE(body_of(refused).find("too many event streams"), std::string::npos) << refused;
  // The control routes still answer at the cap.
  EXPECT_EQ(status_of(console.post("/api/stop")), 200);
  streams.pop_back();  // a viewer leaves: its slot is free once the server sees it
  ASSERT_TRUE(console.wait_for_streams(2, std::chrono::seconds(10)));
  RawConnection again(console.port());
  ASSERT_TRUE(console.open_stream(again));
  EXPECT_EQ(status_of(again.response()), 200);
}

// A client that connects and sends nothing, and one that trickles its head a byte at a time,
// are both closed at the request deadline (2 s): neither holds its thread for long.
TEST(ConsoleServerThreads, ASilentOrTricklingClientIsClosedAtTheRequestDeadline) {
  LiveConsole console;
  RawConnection silent(console.port()), trickling(console.port());
  ASSERT_TRUE(silent.connected() && trickling.connected());
  const auto t0 = Clock::now();
  ASSERT_TRUE(trickling.send("GET /api/state HTTP/1.1\r\nHost: 127.0.0.1:" +
                             std::to_string(console.port()) + "\r\nX-Slow: "));
  bool trickle_closed = false;
  double trickle_s = 0.0;
  while (seconds_since(t0) < 8.0 && !trickle_closed) {
    trickling.send("a");  // fails once the server closed; the read below sees the close
    std::string ignored;
    trickle_closed = !trickling.read_some(ignored, std::chrono::milliseconds(200));
    trickle_s = seconds_since(t0);
  }
  EXPECT_TRUE(trickle_closed) << "a trickling client held its connection for 8 s";
  EXPECT_GE(trickle_s, 1.5);  // not before the deadline: a slow network still gets its 2 s
  EXPECT_TRUE(silent.closed_within(std::chrono::seconds(8)));
  EXPECT_GE(seconds_since(t0), 1.5);
}

// At max_connections (here two keep-alive clients polling the state), the reserved threads
// serve the e-stop and the stop, and refuse anything else with 503.
TEST(ConsoleServerThreads, AtTheConnectionLimitOnlyTheStopsAreServed) {
  ServerOptions o;
  o.max_streams = 1;
  o.max_connections = 2;
  LiveConsole console(o);
  RawConnection a(console.port()), b(console.port());
  std::atomic<bool> hold{true};
  std::atomic<int> polls{0};
  std::thread holders([&] {
    while (hold.load()) {
      for (RawConnection* c : {&a, &b}) {
        c->send(console.request("GET", "/api/state"));
        if (status_of(c->response()) == 200) ++polls;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  const auto give_up = Clock::now() + std::chrono::seconds(10);
  while (polls.load() < 2 && Clock::now() < give_up)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_GE(polls.load(), 2);
  RawConnection state(console.port());
  ASSERT_TRUE(state.send(console.request("GET", "/api/state")));
  const std::string busy = state.response();
  EXPECT_EQ(status_of(busy), 503) << busy;
  EXPECT_NE(body_of(busy).find("/api/estop"), std::string::npos) << busy;
  const std::string stopped = console.post("/api/estop");
  EXPECT_EQ(status_of(stopped), 200) << stopped;
  EXPECT_TRUE(console.session().snapshot().tripped);
  hold = false;
  holders.join();
}

}  // namespace
}  // namespace rehab::console
