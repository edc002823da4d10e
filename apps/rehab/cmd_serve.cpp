// `rehab serve`: the therapist console in the browser (docs/CONSOLE.md). Runs the simulated
// device's power-on calibration, then the console session (device, controller, supervisor and
// simulated person in the real-time loop) and the HTTP server on 127.0.0.1 until SIGINT or
// SIGTERM. Prints the URL it serves on stdout once it listens.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <pthread.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iostream>
#include <thread>

#include "common.hpp"
#include "rehab/console/server.hpp"
#include "rehab/console/session.hpp"
#include "rehab/core/error.hpp"
#include "rehab/experiments/zollo/calibration.hpp"
#include "rehab/model/device_schema.hpp"

namespace rehab::cli {
namespace {

/// Binds a TCP socket to --bind:--port and closes it again, so that a port in use or an address
/// that is not this machine's is refused (exit 2) now, not after the seconds of the power-on
/// calibration; the console's server binds for good once the session exists. SO_REUSEADDR as
/// the server sets it: a closed connection's TIME_WAIT does not hold the port.
void check_listen(const std::string& address, int port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  if (inet_pton(AF_INET, address.c_str(), &a.sin_addr) != 1)
    throw ConfigError(
        "--bind", "",
        "expected an IPv4 address such as 127.0.0.1, got '" + address.substr(0, 40) + "'");
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return;  // the server's own bind reports it
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  const bool bound = ::bind(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0;
  const int e = errno;
  ::close(fd);
  if (!bound)
    throw ConfigError("--port", "",
                      "cannot listen on " + address + ":" + std::to_string(port) + ": " +
                          (e == EADDRINUSE      ? std::string("the port is in use")
                           : e == EADDRNOTAVAIL ? std::string("not an address of this machine")
                           : e == EACCES        ? std::string("not permitted (a port below 1024?)")
                                                : std::string(std::strerror(e))));
}

}  // namespace

void register_serve(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "serve",
      "the therapist console: serves a web page on 127.0.0.1 and runs the simulated device in "
      "the real-time loop with the safety supervisor; the page shows the exercise to scale and "
      "live charts, starts and stops exercises, has an emergency stop, lets the mouse play the "
      "patient and browses the session records (docs/CONSOLE.md)");
  auto o = std::make_shared<CommonOptions>();
  sub->add_option("--device", o->device, "built-in device name or path to a device folder")
      ->capture_default_str();
  sub->add_option("--set", o->sets,
                  "override a parameter by its dotted path (repeatable; docs/CONFIG.md)");
  add_seed(sub, o->seed);
  auto* db = sub->add_option("--db", o->db,
                             "session database (SQLite) that records each finished exercise as "
                             "a trial; default: the default file (docs/SESSIONS.md)")
                 ->type_name("PATH");
  auto* no_db = sub->add_flag("--no-db", o->no_db, "record nothing");
  db->excludes(no_db);
  o->subject = "sim";
  sub->add_option("--calibration", o->calibration,
                  "the unit's calibration record (calibration.json of `rehab identify`, with "
                  "force-current); without it the power-on calibration runs first");
  auto port = std::make_shared<std::optional<uint64_t>>();
  add_whole(sub, "--port", *port, "TCP port, 0 (any free port) to 65535 (default 8080)", 0, 65535);
  auto bind = std::make_shared<std::string>("127.0.0.1");
  sub->add_option("--bind", *bind, "IPv4 address to listen on")->capture_default_str();
  auto no_realtime = std::make_shared<bool>(false);
  sub->add_flag("--no-realtime", *no_realtime,
                "do not ask for SCHED_FIFO and mlockall for the control thread");
  auto web_root = std::make_shared<std::string>();
  sub->add_option("--web-root", *web_root,
                  "folder of the page's built files (default: ../share/rehab/web beside the "
                  "executable)");
  sub->callback([o, port, bind, web_root, no_realtime] {
    check_listen(*bind, static_cast<int>(port->value_or(8080)));
    const auto dev = load(*o);
    model::require_features(dev,
                            {"velocity_estimate", "impedance", "clock", "endpoint_subject",
                             "console", "zollo_calibration"},
                            "serve");
    console::ServerOptions so;
    so.bind_address = *bind;
    so.port = static_cast<int>(port->value_or(8080));
    so.web_root = web_root->empty() ? console::web_root_beside_executable() : *web_root;
    console::SessionOptions opt;
    opt.seed = o->seed;
    opt.db_path = session_db_of(*o);
    opt.subject = o->subject;
    opt.command_line = command_line();
    opt.realtime = !*no_realtime;

    // SIGINT and SIGTERM are taken by one waiting thread (blocked in every other thread, which
    // inherit the mask): the server then stops cleanly and stores a running trial.
    sigset_t stop_signals;
    sigemptyset(&stop_signals);
    sigaddset(&stop_signals, SIGINT);
    sigaddset(&stop_signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

    if (o->calibration.empty())
      std::cerr << "rehab serve: power-on calibration of " << dev.config.name << " (seed "
                << o->seed << ") ..." << std::endl;
    check_calibration_unit(*o, dev.config.name);
    const auto cal = experiments::obtain_calibration(dev, o->seed, o->calibration, true);
    console::ConsoleSession session(dev, cal, opt);
    console::ConsoleServer server(session, so);
    session.start_threads();
    std::cout << "rehab serve: " << server.url() << std::endl;
    if (!opt.db_path.empty())
      std::cerr << "rehab serve: recording trials in " << opt.db_path << "\n";
    std::thread waiter([&server, stop_signals] {
      int sig = 0;
      sigwait(&stop_signals, &sig);
      server.stop();
    });
    server.serve();
    // serve() returns after stop(); a failed listen returns at once: wake the waiter either way.
    kill(getpid(), SIGTERM);
    waiter.join();
    session.stop_threads();
    std::cerr << "rehab serve: stopped (" << session.trials_saved() << " trials stored)"
              << std::endl;
  });
}

}  // namespace rehab::cli
