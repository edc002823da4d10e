#include "rehab/console/server.hpp"

#include <arpa/inet.h>
#include <httplib.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string_view>
#include <system_error>
#include <thread>

#include "rehab/core/error.hpp"
#include "rehab/core/resources.hpp"
#include "rehab/runtime/rt_loop.hpp"

namespace fs = std::filesystem;

namespace rehab::console {
namespace {

// --- The thread model ------------------------------------------------------------------------
// httplib 0.11 serves a connection (all its keep-alive requests, and an event stream for as
// long as the page is open) on one task of its task queue, so a fixed pool of N threads is
// starved by N viewers, and a route cannot be reserved by path because the path is known only
// once a thread has read the request. So:
//  - every connection gets a thread of its own at once (ConnectionThreads), up to
//    max_connections; the e-stop never queues behind viewers;
//  - streams are capped (max_streams < max_connections, 503 beyond), so viewers alone cannot
//    take every thread;
//  - every request must arrive whole within kRequestDeadline of its first byte (the accept for a
//    new connection), an idle keep-alive connection is closed after kKeepAliveIdle, and a write
//    that cannot progress for kWriteTimeout ends the connection (an event stream to a client
//    that does not read), so silent, trickling (slowloris) and non-reading clients hold a thread
//    for seconds, not for ever;
//  - beyond max_connections, kReservedConnections more threads serve only POST /api/estop and
//    /api/stop (anything else: 503), and only then do new connections wait for a thread.
// What remains: a local process that keeps max_connections + kReservedConnections connections
// busy can still delay the e-stop (the console binds to loopback: that process already runs on
// the machine).

/// How often the event stream looks for a new snapshot [ms]: 50 Hz, twice a 25 Hz display's
/// frame rate, so a state is at most this old (plus transport) when it leaves.
constexpr int kStreamPeriodMs = 20;
/// A request (head and body) must arrive whole within this of its first byte [ns]; a page's
/// requests take well under a millisecond on loopback.
constexpr int64_t kRequestDeadlineNs = 2'000'000'000;
/// An idle keep-alive connection is closed after this [ns].
constexpr int64_t kKeepAliveIdleNs = 2'000'000'000;
/// A write that cannot progress for this long ends the connection [ns].
constexpr int64_t kWriteTimeoutNs = 2'000'000'000;
/// Each connection's socket send buffer [bytes] (the kernel doubles it for its bookkeeping):
/// about a second of events; a larger answer (a trial with its series) takes more writes.
constexpr int kSendBufferBytes = 32 * 1024;
/// Waits are sliced so that a stopping server ends them within this [ms].
constexpr int kWaitSliceMs = 50;
/// Requests served on one connection before it is closed (the browser opens another).
constexpr int kRequestsPerConnection = 100;
/// Threads beyond max_connections that serve only the e-stop and stop.
constexpr size_t kReservedConnections = 8;
/// The head as received (request line and headers) is kept for the header rules up to this;
/// a longer head ends the connection (httplib's own limits are per line).
constexpr size_t kMaxHeadBytes = 64 * 1024;

/// How the thread serving a connection got it: set by ConnectionThreads before it runs the
/// connection's task, read by HardenedServer (same thread).
struct ConnectionStart {
  int64_t accepted_ns = 0;  ///< when the listening thread accepted it (CLOCK_MONOTONIC)
  bool reserved = false;    ///< on a reserved thread: only the e-stop and stop are served
};
thread_local ConnectionStart t_start;

/// httplib's task queue: a thread per connection up to `general` at once, then `reserved`
/// more, then a FIFO of waiting connections that the next thread to finish takes.
class ConnectionThreads final : public httplib::TaskQueue {
 public:
  ConnectionThreads(size_t general, size_t reserved) : state_(std::make_shared<State>()) {
    state_->general_cap = general;
    state_->reserved_cap = reserved;
  }

  void enqueue(std::function<void()> fn) override {
    Job job{std::move(fn), runtime::detail::now_ns()};
    std::unique_lock<std::mutex> lock(state_->mutex);
    bool reserved = false;
    if (state_->general < state_->general_cap) {
      ++state_->general;
    } else if (state_->reserved < state_->reserved_cap) {
      reserved = true;
      ++state_->reserved;
    } else {
      state_->waiting.push_back(std::move(job));
      return;
    }
    try {
      // A copy of the job: if the thread cannot start, the job (which closes the socket) stays.
      std::thread(&ConnectionThreads::run, state_, job, reserved).detach();
    } catch (const std::system_error&) {
      --(reserved ? state_->reserved : state_->general);
      if (state_->general + state_->reserved > 0) {
        state_->waiting.push_back(std::move(job));
        return;
      }
      lock.unlock();
      // No thread at all: serve it on the listening thread rather than drop it.
      t_start = {job.accepted_ns, false};
      job.fn();
    }
  }

  void shutdown() override {
    // The server's stop() closed the listening socket; each connection's waits end within
    // kWaitSliceMs of it, and streams at their next frame.
    std::unique_lock<std::mutex> lock(state_->mutex);
    state_->idle.wait(lock, [this] { return state_->general + state_->reserved == 0; });
  }

 private:
  struct Job {
    std::function<void()> fn;
    int64_t accepted_ns = 0;
  };
  // Shared with the threads, which touch it (unlocking the mutex) after the last notify.
  struct State {
    std::mutex mutex;
    std::condition_variable idle;
    size_t general_cap = 0, reserved_cap = 0;
    size_t general = 0, reserved = 0;  ///< threads running
    std::deque<Job> waiting;
  };

  static void run(std::shared_ptr<State> state, Job job, bool reserved) {
    for (;;) {
      t_start = {job.accepted_ns, reserved};
      job.fn();
      std::lock_guard<std::mutex> lock(state->mutex);
      if (!state->waiting.empty()) {  // every thread drains the queue before it ends
        job = std::move(state->waiting.front());
        state->waiting.pop_front();
        continue;
      }
      --(reserved ? state->reserved : state->general);
      state->idle.notify_all();
      return;
    }
  }

  std::shared_ptr<State> state_;
};

/// One connection as httplib's Stream: buffered reads against the request's deadline, writes
/// that give up after kWriteTimeoutNs, and the request's head as received (for the header
/// rules) and its arrival time (for the e-stop's latency).
class Connection final : public httplib::Stream {
 public:
  Connection(int sock, const std::atomic<int>& listening, bool reserved)
      : sock_(sock), listening_(listening), reserved_(reserved) {}

  bool is_readable() const override { return begin_ < end_ || wait(POLLIN, deadline_ns_); }
  bool is_writable() const override {
    return wait(POLLOUT, runtime::detail::now_ns() + kWriteTimeoutNs);
  }

  ssize_t read(char* ptr, size_t size) override {
    if (begin_ == end_) {
      ssize_t n = -1;
      while (n < 0) {
        if (!wait(POLLIN, deadline_ns_)) return -1;
        n = ::recv(sock_, buf_.data(), buf_.size(), MSG_DONTWAIT);
        if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) return -1;
      }
      if (n == 0) return 0;  // the client closed
      begin_ = 0;
      end_ = static_cast<size_t>(n);
    }
    const size_t k = std::min(size, end_ - begin_);
    if (capturing_) {
      if (head_.size() + k > kMaxHeadBytes) return -1;
      head_.append(buf_.data() + begin_, k);
    }
    std::memcpy(ptr, buf_.data() + begin_, k);
    begin_ += k;
    return static_cast<ssize_t>(k);
  }

  ssize_t write(const char* ptr, size_t size) override {
    const int64_t until = runtime::detail::now_ns() + kWriteTimeoutNs;
    for (;;) {
      const ssize_t n = ::send(sock_, ptr, size, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n >= 0) return n;
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) return -1;
      if (!wait(POLLOUT, until)) return -1;
    }
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage a{};
    socklen_t len = sizeof(a);
    if (getpeername(sock_, reinterpret_cast<sockaddr*>(&a), &len) == 0) address(a, ip, port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage a{};
    socklen_t len = sizeof(a);
    if (getsockname(sock_, reinterpret_cast<sockaddr*>(&a), &len) == 0) address(a, ip, port);
  }
  int socket() const override { return sock_; }

  /// Waits up to `idle_ns` for the next request's first byte; false: none, closed, or stopping.
  bool wait_for_request(int64_t idle_ns) const {
    return begin_ < end_ || wait(POLLIN, runtime::detail::now_ns() + idle_ns);
  }
  /// A request starts: it arrived at `arrival_ns`, and must be read whole by kRequestDeadlineNs
  /// after `start_ns` (a connection that waited for a thread is not cut short for the wait).
  void begin_request(int64_t arrival_ns, int64_t start_ns) {
    arrival_ns_ = arrival_ns;
    deadline_ns_ = start_ns + kRequestDeadlineNs;
    head_.clear();
    capturing_ = true;
  }
  /// The request line and headers as received (called once httplib parsed them: no body byte
  /// has been read yet); stops keeping what follows.
  std::string_view head() {
    capturing_ = false;
    return head_;
  }
  int64_t arrival_ns() const { return arrival_ns_; }
  bool reserved() const { return reserved_; }
  void close_after_response() { close_ = true; }
  bool closing() const { return close_; }

 private:
  static void address(const sockaddr_storage& a, std::string& ip, int& port) {
    char text[INET6_ADDRSTRLEN] = {};
    if (a.ss_family == AF_INET) {
      const auto& v4 = reinterpret_cast<const sockaddr_in&>(a);
      inet_ntop(AF_INET, &v4.sin_addr, text, sizeof(text));
      port = ntohs(v4.sin_port);
    } else if (a.ss_family == AF_INET6) {
      const auto& v6 = reinterpret_cast<const sockaddr_in6&>(a);
      inet_ntop(AF_INET6, &v6.sin6_addr, text, sizeof(text));
      port = ntohs(v6.sin6_port);
    }
    ip = text;
  }

  // Polls for `events` until `until_ns` in slices; false on timeout, an error, a hang-up (for
  // writing: the client closed its side, so a stream to it ends), or a stopping server.
  bool wait(short events, int64_t until_ns) const {
    for (;;) {
      if (listening_.load() == INVALID_SOCKET) return false;
      const int64_t left_ns = until_ns - runtime::detail::now_ns();
      if (left_ns <= 0) return false;
      pollfd p{sock_, static_cast<short>(events | POLLRDHUP), 0};
      const int slice = static_cast<int>(std::min<int64_t>(left_ns / 1'000'000 + 1, kWaitSliceMs));
      const int r = ::poll(&p, 1, slice);
      if (r < 0 && errno != EINTR) return false;
      if (r <= 0) continue;
      if (p.revents & (POLLERR | POLLNVAL)) return false;
      if (events == POLLIN) return (p.revents & (POLLIN | POLLHUP | POLLRDHUP)) != 0;
      if (p.revents & (POLLHUP | POLLRDHUP)) return false;
      if (p.revents & POLLOUT) return true;
    }
  }

  int sock_;
  const std::atomic<int>& listening_;
  bool reserved_;
  std::array<char, 4096> buf_{};
  size_t begin_ = 0, end_ = 0;
  int64_t arrival_ns_ = 0;
  int64_t deadline_ns_ = 0;
  std::string head_;
  bool capturing_ = true;
  bool close_ = false;
};

/// The connection the calling thread serves (HardenedServer sets it for the connection's life).
thread_local Connection* t_connection = nullptr;

/// httplib's server with its connection loop replaced (process_and_close_socket is its one
/// virtual hook): requests are read through Connection, so the deadlines and the head as
/// received hold for every request.
class HardenedServer final : public httplib::Server {
 public:
  /// httplib 0.11 listens with a backlog of 5: a burst of connections (viewers opening at once)
  /// overflows it, and the kernel then drops the next SYN, an e-stop's too, which the client
  /// sends again only after a second. listen() again on the bound socket widens the queue.
  bool widen_backlog() { return ::listen(svr_sock_.load(), SOMAXCONN) == 0; }

 private:
  bool process_and_close_socket(socket_t sock) override {
    const ConnectionStart start = t_start;
    // A fixed send buffer: the kernel's autotuning would let it grow to megabytes for a client
    // that does not read, and that many seconds of events would go before a write blocked.
    const int send_buffer = kSendBufferBytes;
    ::setsockopt(sock, SOL_SOCKET, SO_SNDBUF, &send_buffer, sizeof(send_buffer));
    Connection conn(sock, svr_sock_, start.reserved);
    t_connection = &conn;
    bool ok = true;
    for (int n = 0; n < kRequestsPerConnection; ++n) {
      if (n > 0 && !conn.wait_for_request(kKeepAliveIdleNs)) break;
      const int64_t now = runtime::detail::now_ns();
      // The first request's arrival is its connection's accept: the earliest time stamp httplib
      // lets us take, before any thread read it (a late-sending client only makes it earlier).
      conn.begin_request(n == 0 ? start.accepted_ns : now, now);
      bool closed = false;
      ok = process_request(conn, n + 1 == kRequestsPerConnection, closed, nullptr);
      if (!ok || closed || conn.closing()) break;
    }
    t_connection = nullptr;
    ::shutdown(sock, SHUT_RDWR);
    ::close(sock);
    return ok;
  }
};

/// What the header rules found in a request's head as received.
struct HeadCheck {
  int status = 0;  ///< 0: the head keeps the rules; else the refusal's status
  std::string error;
  std::string host;                   ///< the one Host header's value
  std::optional<std::string> origin;  ///< the one Origin header's value, when present
};

bool iequals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}

std::string_view trim_ows(std::string_view v) {
  while (!v.empty() && (v.front() == ' ' || v.front() == '\t')) v.remove_prefix(1);
  while (!v.empty() && (v.back() == ' ' || v.back() == '\t')) v.remove_suffix(1);
  return v;
}

// RFC 9110/9112's rules that httplib 0.11 does not keep: it drops a header with an empty value
// (so "Origin:" looked absent), keeps the first of two, accepts a missing Host, and reads
// "Content-Length: -5" as 2^64 - 5. Checked here on the bytes received.
HeadCheck check_head(std::string_view head) {
  HeadCheck out;
  const auto fail = [&out](int status, std::string error) {
    out.status = status;
    out.error = std::move(error);
    return out;
  };
  size_t hosts = 0, origins = 0, lengths = 0;
  size_t pos = head.find("\r\n");
  if (pos == std::string_view::npos) return fail(400, "malformed request line");
  pos += 2;
  for (;;) {
    const size_t eol = head.find('\n', pos);
    if (eol == std::string_view::npos) return fail(400, "the request head does not end");
    if (eol == pos || head[eol - 1] != '\r') return fail(400, "a header line must end in CRLF");
    const std::string_view line = head.substr(pos, eol - 1 - pos);
    pos = eol + 1;
    if (line.empty()) break;
    if (line.front() == ' ' || line.front() == '\t')
      return fail(400, "a folded header line (obsolete line folding) is not accepted");
    const size_t colon = line.find(':');
    const std::string_view name = line.substr(0, colon);
    if (colon == std::string_view::npos || name.empty() ||
        name.find_first_of(" \t") != std::string_view::npos)
      return fail(400, "malformed header line");
    const std::string_view value = trim_ows(line.substr(colon + 1));
    if (iequals(name, "Host")) {
      ++hosts;
      out.host = value;
    } else if (iequals(name, "Origin")) {
      ++origins;
      out.origin = std::string(value);
    } else if (iequals(name, "Content-Length")) {
      ++lengths;
      if (value.empty() || value.size() > 18 ||
          value.find_first_not_of("0123456789") != std::string_view::npos)
        return fail(400, "Content-Length must be a number of bytes, got '" +
                             std::string(value.substr(0, 20)) + "'");
    }
  }
  if (hosts == 0) return fail(400, "the Host header is missing");
  if (hosts > 1) return fail(400, "more than one Host header");
  if (out.host.empty()) return fail(400, "the Host header is empty");
  if (origins > 1) return fail(403, "refused: more than one Origin header");
  if (out.origin && out.origin->empty()) return fail(403, "refused: an empty Origin header");
  if (lengths > 1) return fail(400, "more than one Content-Length header");
  return out;
}

bool has_control_character(std::string_view s) {
  return std::any_of(s.begin(), s.end(), [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return u < 0x20 || u == 0x7f;
  });
}

void send_json(httplib::Response& res, int status, const nlohmann::ordered_json& j) {
  res.status = status;
  res.set_header("Cache-Control", "no-store");
  res.set_content(j.dump(), "application/json");
}

void send_error(httplib::Response& res, int status, const std::string& message) {
  send_json(res, status, {{"error", message}});
}

}  // namespace

std::string web_root_beside_executable() {
  // The one resource lookup (core/resources.hpp): the installed and the build tree alike.
  return (fs::path(core::share_dir()) / "web").lexically_normal().string();
}

bool origin_allowed(const std::string& origin, const std::vector<std::string>& allowed) {
  if (origin.empty()) return true;
  for (const auto& a : allowed)
    if (origin == a) return true;
  return false;
}

struct ConsoleServer::Impl {
  Impl(ConsoleSession& s, const ServerOptions& o) : session(s), options(o) {}

  void respond(httplib::Response& res, const Outcome& o) {
    if (o.status == 200)
      send_json(res, 200, session.state_json(session.snapshot()));
    else
      send_error(res, o.status, o.error);
  }

  /// One event-stream slot, released when the stream's response is destroyed (however it ends).
  struct StreamSlot {
    explicit StreamSlot(std::atomic<int>& n) : count(n) {}
    ~StreamSlot() { count.fetch_sub(1); }
    StreamSlot(const StreamSlot&) = delete;
    StreamSlot& operator=(const StreamSlot&) = delete;
    std::atomic<int>& count;
  };

  /// The event-stream message for the newest state: serialised once per tick for all viewers,
  /// not once per viewer.
  std::pair<uint64_t, std::shared_ptr<const std::string>> frame(const StateSnapshot& s) {
    std::lock_guard<std::mutex> lock(frame_mutex);
    if (!frame_text || s.tick > frame_tick) {
      frame_text =
          std::make_shared<const std::string>("data: " + session.state_json(s).dump() + "\n\n");
      frame_tick = s.tick;
    }
    return {frame_tick, frame_text};
  }

  // Refuses a request before any route, closing the connection after the answer (what follows
  // on it, such as a body, is not read).
  httplib::Server::HandlerResponse refuse(httplib::Response& res, int status,
                                          const std::string& error) {
    if (t_connection) t_connection->close_after_response();
    res.set_header("Connection", "close");
    send_error(res, status, error);
    return httplib::Server::HandlerResponse::Handled;
  }

  httplib::Server::HandlerResponse check(const httplib::Request& req, httplib::Response& res) {
    // No Connection (a server of another kind): no head to check, so nothing passes.
    if (!t_connection) return refuse(res, 500, "the request's head was not kept");
    const HeadCheck head = check_head(t_connection->head());
    if (head.status != 0) return refuse(res, head.status, head.error);
    if (!origin_allowed("http://" + head.host, allowed) ||
        (head.origin && !origin_allowed(*head.origin, allowed)))
      return refuse(res, 403, "refused: the request does not come from this console's page");
    // httplib decodes %00 into the path, and the file handler's stat() ends the name there:
    // "/index.html%00.js" would be served index.html.
    if (has_control_character(req.path))
      return refuse(res, 400, "the path holds a control character");
    if (t_connection->reserved() &&
        !(req.method == "POST" && (req.path == "/api/estop" || req.path == "/api/stop")))
      return refuse(res, 503,
                    "the console is at its connection limit; only /api/estop and /api/stop are "
                    "served now");
    return httplib::Server::HandlerResponse::Unhandled;
  }

  void routes() {
    svr.new_task_queue = [this] {
      return new ConnectionThreads(static_cast<size_t>(options.max_connections),
                                   kReservedConnections);
    };
    svr.set_payload_max_length(kMaxRequestBodyBytes);
    // What the Keep-Alive header tells the client (HardenedServer applies them).
    svr.set_keep_alive_max_count(kRequestsPerConnection);
    svr.set_keep_alive_timeout(kKeepAliveIdleNs / 1'000'000'000);
    svr.set_pre_routing_handler(
        [this](const httplib::Request& req, httplib::Response& res) { return check(req, res); });

    svr.Get("/api/state", [this](const httplib::Request&, httplib::Response& res) {
      send_json(res, 200, session.state_json(session.snapshot()));
    });
    svr.Get("/api/info", [this](const httplib::Request&, httplib::Response& res) {
      send_json(res, 200, session.info_json());
    });
    svr.Get("/api/stream", [this](const httplib::Request&, httplib::Response& res) {
      if (streams.fetch_add(1) >= options.max_streams) {
        streams.fetch_sub(1);
        return send_error(res, 503,
                          "too many event streams open (" + std::to_string(options.max_streams) +
                              "); close a page or try again");
      }
      auto slot = std::make_shared<StreamSlot>(streams);
      res.set_header("Cache-Control", "no-store");
      res.set_chunked_content_provider(
          "text/event-stream",
          [this, slot, last = ~uint64_t{0}](size_t, httplib::DataSink& sink) mutable {
            if (stopping.load()) return false;
            const auto s = session.snapshot();
            if (s.tick != last) {
              const auto [tick, text] = frame(s);
              last = tick;
              // A client that does not read: the write gives up after kWriteTimeoutNs.
              if (!sink.write(text->data(), text->size())) return false;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(kStreamPeriodMs));
            return !stopping.load();
          });
    });

    svr.Post("/api/start", [this](const httplib::Request& req, httplib::Response& res) {
      const auto v = parse_start(req.body, session.limits());
      if (!v.value) return send_error(res, 400, v.error);
      respond(res, session.start(*v.value));
    });
    svr.Post("/api/patient", [this](const httplib::Request& req, httplib::Response& res) {
      const auto v = parse_patient(req.body, session.limits());
      if (!v.value) return send_error(res, 400, v.error);
      respond(res, session.patient(*v.value));
    });
    svr.Post("/api/estop", [this](const httplib::Request& req, httplib::Response& res) {
      const std::string error = check_no_parameters(req.body);
      if (!error.empty()) return send_error(res, 400, error);
      // The latency the state reports runs from the request's arrival, not from this handler.
      respond(res, session.estop(t_connection ? t_connection->arrival_ns() : 0));
    });
    const auto plain = [this](const char* path, Outcome (ConsoleSession::*command)()) {
      svr.Post(path, [this, command](const httplib::Request& req, httplib::Response& res) {
        const std::string error = check_no_parameters(req.body);
        if (!error.empty()) return send_error(res, 400, error);
        respond(res, (session.*command)());
      });
    };
    plain("/api/stop", &ConsoleSession::stop);
    plain("/api/reset", &ConsoleSession::reset);

    svr.Get("/api/sessions", [this](const httplib::Request&, httplib::Response& res) {
      send_json(res, 200, session.sessions_json());
    });
    svr.Get(R"(/api/trials/(\d{1,18}))",
            [this](const httplib::Request& req, httplib::Response& res) {
              const auto j = session.trial_json(std::stoll(req.matches[1].str()));
              if (!j) return send_error(res, 404, "no such trial");
              send_json(res, 200, *j);
            });
    // The page links its icon (favicon.svg); a browser that asks for /favicon.ico anyway (a
    // route's JSON opened directly) gets "no content" rather than a 404 in its console. A
    // favicon.ico in the web root is served as a file before this.
    svr.Get("/favicon.ico",
            [](const httplib::Request&, httplib::Response& res) { res.status = 204; });
    // httplib's own refusals (no route, an oversized body, a POST without Content-Length) get
    // the contract's {"error": ...} body too.
    svr.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (res.status == 404 && req.path.rfind("/api/", 0) == 0)
        send_error(res, 404, "unknown route " + req.method + " " + req.path.substr(0, 60));
      else if (res.status == 413)
        send_error(res, 413,
                   "request body exceeds " + std::to_string(kMaxRequestBodyBytes) + " bytes");
      else if (res.body.empty() && res.status >= 400 && res.status != 404)
        send_error(res, res.status,
                   "request refused (HTTP " + std::to_string(res.status) +
                       "; a POST needs a Content-Length, 0 for no body)");
    });
    if (!svr.set_mount_point("/", options.web_root))
      throw ConfigError("--web-root", "", "cannot serve the folder " + options.web_root);
  }

  ConsoleSession& session;
  ServerOptions options;
  HardenedServer svr;
  std::vector<std::string> allowed;
  std::atomic<bool> stopping{false};
  std::atomic<int> streams{0};
  std::mutex frame_mutex;
  uint64_t frame_tick = 0;
  std::shared_ptr<const std::string> frame_text;
  int port = 0;
};

ConsoleServer::ConsoleServer(ConsoleSession& session, const ServerOptions& options)
    : impl_(std::make_unique<Impl>(session, options)) {
  in_addr addr{};
  if (inet_pton(AF_INET, options.bind_address.c_str(), &addr) != 1)
    throw ConfigError("--bind", "",
                      "expected an IPv4 address such as 127.0.0.1, got '" +
                          options.bind_address.substr(0, 40) + "'");
  if (!(options.port >= 0 && options.port <= 65535))
    throw ConfigError("--port", "", "expected 0 (any free port) to 65535");
  if (!(options.max_streams >= 1 && options.max_connections > options.max_streams))
    throw ConfigError("max_streams", "",
                      "expected 1 <= max_streams < max_connections, got " +
                          std::to_string(options.max_streams) + " and " +
                          std::to_string(options.max_connections));
  const fs::path index = fs::path(options.web_root) / "index.html";
  std::error_code ec;
  if (!fs::is_regular_file(index, ec))
    throw ConfigError("--web-root", "",
                      "the console's page is missing: no index.html in " + options.web_root +
                          " (build it with `cmake --build build --target web`, or give --web-root "
                          "DIR)");
  impl_->routes();
  auto& svr = impl_->svr;
  if (options.port == 0) {
    impl_->port = svr.bind_to_any_port(options.bind_address);
  } else {
    impl_->port = svr.bind_to_port(options.bind_address, options.port) ? options.port : -1;
  }
  if (impl_->port <= 0 || !svr.widen_backlog())
    throw ConfigError("--port", "",
                      "cannot listen on " + options.bind_address + ":" +
                          std::to_string(options.port) + " (in use, or not permitted)");
  const std::string p = std::to_string(impl_->port);
  impl_->allowed = {"http://127.0.0.1:" + p, "http://localhost:" + p};
  if (options.bind_address != "127.0.0.1")
    impl_->allowed.push_back("http://" + options.bind_address + ":" + p);
}

ConsoleServer::~ConsoleServer() {
  stop();
}

int ConsoleServer::streams() const {
  return impl_->streams.load();
}

int ConsoleServer::port() const {
  return impl_->port;
}

std::string ConsoleServer::url() const {
  return "http://" + impl_->options.bind_address + ":" + std::to_string(impl_->port) + "/";
}

void ConsoleServer::serve() {
  impl_->svr.listen_after_bind();
}

void ConsoleServer::stop() {
  impl_->stopping = true;
  impl_->svr.stop();
}

}  // namespace rehab::console
