// `rehab sim-server`: the simulated device as a process of its own, served over UDP at its
// control rate (task/sim_server.hpp, runtime/udp_transport.hpp), with injectable loss, delay and
// blackout. A controller reaches it with `--robot udp://127.0.0.1:PORT`.
#include <atomic>
#include <csignal>
#include <iostream>
#include <memory>

#include "common.hpp"
#include "rehab/task/sim_server.hpp"

namespace rehab::cli {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_stop_signal(int) {
  g_stop.store(true);
}

}  // namespace

void register_sim_server(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "sim-server",
      "run the simulated device (the unit --seed draws) as its own process, served over UDP at "
      "its control rate on the wall clock: one measurement datagram per tick out, one command "
      "datagram per tick in (docs/RUNTIME.md); the drive's watchdog zeroes the actuators when "
      "commands stop for safety.watchdog_s. Experiments reach it with --robot "
      "udp://127.0.0.1:PORT. Stops on SIGINT/SIGTERM or after --episodes");
  auto o = std::make_shared<CommonOptions>();
  auto port = std::make_shared<std::optional<double>>();
  auto loss = std::make_shared<std::optional<double>>();
  auto delay = std::make_shared<std::optional<double>>();
  auto blackout_at = std::make_shared<std::optional<double>>();
  auto blackout_ms = std::make_shared<std::optional<double>>();
  auto episodes = std::make_shared<std::optional<double>>();
  auto bind = std::make_shared<std::string>("127.0.0.1");
  sub->add_option("--device", o->device, "built-in device name or path to a device folder")
      ->capture_default_str();
  sub->add_option("--set", o->sets, "override a device parameter: KEY=VALUE (repeatable)");
  add_seed(sub, o->seed);
  add_number(sub, "--port", *port, "UDP port to listen on, 1..65535 (0: any free port)", 0, 65535)
      ->required();
  sub->add_option("--bind", *bind, "numeric IPv4 address to listen on")->capture_default_str();
  add_number(sub, "--loss", *loss,
             "fraction of datagrams dropped in each direction, 0 to 0.5 (default 0)", 0.0, 0.5);
  add_number(sub, "--delay-ms", *delay,
             "one-way delay of the measurement datagrams [ms], 0 to 1000 (default 0)", 0.0, 1e3);
  add_number(sub, "--blackout-at", *blackout_at,
             "episode time at which every datagram is dropped [s], 0 to 600", 0.0, 600.0);
  add_number(sub, "--blackout-ms", *blackout_ms, "length of the blackout [ms], 0 to 60000", 0.0,
             6e4);
  add_number(sub, "--episodes", *episodes,
             "serve this many episodes, then exit (default: until SIGINT/SIGTERM)", 1.0, 1e6);
  sub->callback([=] {
    if (blackout_at->has_value() != blackout_ms->has_value())
      throw ConfigError("--blackout-at", "", "--blackout-at and --blackout-ms go together");
    for (const auto* v : {port.get(), episodes.get()})
      if (*v && **v != std::floor(**v))
        throw ConfigError(v == port.get() ? "--port" : "--episodes", "", "must be a whole number");
    const auto dev = load(*o);
    task::SimServerOptions so;
    so.bind = *bind;
    so.port = static_cast<int>(**port);
    so.loss = loss->value_or(0.0);
    so.delay_ms = delay->value_or(0.0);
    so.blackout_at_s = blackout_at->value_or(-1.0);
    so.blackout_ms = blackout_ms->value_or(0.0);
    so.episodes = static_cast<int>(episodes->value_or(0.0));
    so.seed = o->seed;
    // A port in use or an address that is not this machine's is for the user to change, as in
    // `rehab serve`: exit 2, found before anything runs (README, exit codes).
    std::unique_ptr<task::SimServer> listening;
    try {
      listening = std::make_unique<task::SimServer>(dev, so);
    } catch (const RunFailure& e) {
      throw ConfigError("--port", "", e.what());
    }
    task::SimServer& server = *listening;
    std::signal(SIGINT, on_stop_signal);
    std::signal(SIGTERM, on_stop_signal);
    // The unit it simulates, as each client is told it (UdpRobot::unit_identity()).
    std::cout << "sim-server: unit " << server.unit_identity().text() << " on udp://" << so.bind
              << ":" << server.port() << " at " << 1.0 / dev.config.control_period_s << " Hz"
              << std::endl;
    server.serve(g_stop);
    const auto& st = server.stats();
    std::cout << "sim-server: " << st.episodes << " episodes, " << st.ticks << " ticks, "
              << st.frames_sent << " frames sent, " << st.frames_dropped << " dropped, "
              << st.commands << " commands, " << st.commands_dropped << " dropped, "
              << st.late_ticks << " late ticks, " << st.watchdog_stops << " watchdog stops, "
              << st.foreign_dropped << " foreign datagrams dropped, " << st.commands_stale
              << " stale commands, " << st.resets_refused << " resets refused, " << st.bad_datagrams
              << " malformed" << std::endl;
  });
}

}  // namespace rehab::cli
