// The therapist console's HTTP server (docs/CONSOLE.md, "The HTTP contract"): the page's static
// files and the JSON routes over a ConsoleSession, on cpp-httplib. It binds to one address
// (127.0.0.1 unless told otherwise) and refuses with 403 any request whose Origin header is
// present and is not the page's own (http://127.0.0.1:PORT, http://localhost:PORT, or the bound
// address), and any whose Host is not one of those (DNS rebinding). Request bodies over
// kMaxRequestBodyBytes get 413; a malformed or out-of-range command 400 with {"error": ...}, and
// nothing changes.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "rehab/console/session.hpp"

namespace rehab::console {

struct ServerOptions {
  std::string bind_address = "127.0.0.1";  ///< an IPv4 address literal
  int port = 8080;                         ///< 0: any free port
  std::string web_root;                    ///< the folder with the page's index.html
};

/// The page's files: core::share_dir()/web, i.e. <install root>/share/rehab/web (the build
/// tree mirrors the install tree, so both use the same path).
std::string web_root_beside_executable();

/// Whether a request's Origin (or Host, given as "http://" + host) is one of `allowed`; an
/// absent header (empty) is allowed (a same-origin GET or a non-browser client).
bool origin_allowed(const std::string& origin, const std::vector<std::string>& allowed);

class ConsoleServer {
 public:
  /// Checks the web root (ConfigError naming the folder when its index.html is missing) and
  /// binds (ConfigError when the address or port cannot be bound).
  ConsoleServer(ConsoleSession& session, const ServerOptions& options);
  ~ConsoleServer();
  ConsoleServer(const ConsoleServer&) = delete;
  ConsoleServer& operator=(const ConsoleServer&) = delete;

  int port() const;
  /// http://ADDRESS:PORT/
  std::string url() const;
  /// Serves until stop() (from another thread or a signal-waiting thread).
  void serve();
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rehab::console
