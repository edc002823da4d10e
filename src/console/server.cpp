#include "rehab/console/server.hpp"

#include <arpa/inet.h>
#include <httplib.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <thread>

#include "rehab/core/error.hpp"
#include "rehab/core/resources.hpp"

namespace fs = std::filesystem;

namespace rehab::console {
namespace {

/// How often the event stream looks for a new snapshot [ms]: 50 Hz, twice a 25 Hz display's
/// frame rate, so a state is at most this old (plus transport) when it leaves.
constexpr int kStreamPeriodMs = 20;
/// HTTP worker threads: the event streams hold one each while a page is open.
constexpr size_t kWorkerThreads = 16;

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

  void routes() {
    svr.new_task_queue = [] { return new httplib::ThreadPool(kWorkerThreads); };
    svr.set_payload_max_length(kMaxRequestBodyBytes);
    svr.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      const std::string host = req.get_header_value("Host");
      if (!origin_allowed(req.get_header_value("Origin"), allowed) ||
          !origin_allowed(host.empty() ? "" : "http://" + host, allowed)) {
        send_error(res, 403, "refused: the request does not come from this console's page");
        return httplib::Server::HandlerResponse::Handled;
      }
      return httplib::Server::HandlerResponse::Unhandled;
    });

    svr.Get("/api/state", [this](const httplib::Request&, httplib::Response& res) {
      send_json(res, 200, session.state_json(session.snapshot()));
    });
    svr.Get("/api/info", [this](const httplib::Request&, httplib::Response& res) {
      send_json(res, 200, session.info_json());
    });
    svr.Get("/api/stream", [this](const httplib::Request&, httplib::Response& res) {
      res.set_header("Cache-Control", "no-store");
      res.set_chunked_content_provider(
          "text/event-stream",
          [this, last = ~uint64_t{0}](size_t, httplib::DataSink& sink) mutable {
            if (stopping.load()) return false;
            const auto s = session.snapshot();
            if (s.tick != last) {
              last = s.tick;
              const std::string msg = "data: " + session.state_json(s).dump() + "\n\n";
              if (!sink.write(msg.data(), msg.size())) return false;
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
    const auto plain = [this](const char* path, Outcome (ConsoleSession::*command)()) {
      svr.Post(path, [this, command](const httplib::Request& req, httplib::Response& res) {
        const std::string error = check_no_parameters(req.body);
        if (!error.empty()) return send_error(res, 400, error);
        respond(res, (session.*command)());
      });
    };
    plain("/api/stop", &ConsoleSession::stop);
    plain("/api/estop", &ConsoleSession::estop);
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
  httplib::Server svr;
  std::vector<std::string> allowed;
  std::atomic<bool> stopping{false};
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
  if (impl_->port <= 0)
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
