// The therapist console's HTTP server (docs/CONSOLE.md, "The HTTP contract"): the page's static
// files and the JSON routes over a ConsoleSession, on cpp-httplib. It binds to one address
// (127.0.0.1 unless told otherwise). Before any route it checks the request's head as received
// (not httplib's lenient parse): exactly one non-empty Host that is one of the page's own
// (http://127.0.0.1:PORT, http://localhost:PORT, or the bound address; else 400 when missing,
// empty or repeated, 403 when foreign: DNS rebinding), at most one Origin, which when present is
// non-empty and one of those (else 403), a Content-Length of digits only (else 400), a path
// without control characters (an encoded NUL: 400). Request bodies over kMaxRequestBodyBytes get
// 413; a malformed or out-of-range command 400 with {"error": ...}, and nothing changes.
// Threads (docs/CONSOLE.md, "Threads and the e-stop path"): every connection has a thread of its
// own up to max_connections, plus a few reserved ones that serve only POST /api/estop and
// /api/stop; at most max_streams event streams at once (503 beyond); a request must arrive whole
// within 2 s and a blocked write gives up after 2 s, so neither viewers nor slow or silent clients
// make the emergency stop wait.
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
  /// Event streams (GET /api/stream) open at once; one more is answered 503.
  int max_streams = 128;
  /// Connections served at once, each on its own thread (> max_streams, so streams cannot take
  /// them all); beyond it a few reserved threads serve only the e-stop and stop, then new
  /// connections wait for a thread.
  int max_connections = 256;
};

/// The page's files: core::share_dir()/web, i.e. <install root>/share/rehab/web (the build
/// tree mirrors the install tree, so both use the same path).
std::string web_root_beside_executable();

/// Whether a request's Origin (or Host, given as "http://" + host) is one of `allowed`; an
/// absent header (empty) is allowed (a same-origin GET or a non-browser client). The server
/// calls it only for a header that is present and non-empty (an empty one is refused before).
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
  /// Event streams being served now.
  int streams() const;
  /// Serves until stop() (from another thread or a signal-waiting thread).
  void serve();
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rehab::console
