// --robot: which robot an experiment drives. Empty (the default) is the in-process simulated
// unit; udp://HOST:PORT is a `rehab sim-server` (or a driver speaking its protocol).
#include "common.hpp"
#include "rehab/runtime/udp_transport.hpp"

namespace rehab::cli {

void add_robot(CLI::App* app, CommonOptions& o) {
  app->add_option_function<std::string>(
         "--robot",
         [&o](const std::string& url) {
           std::string host;
           int port = 0;
           runtime::udp::parse_url(url, "--robot", host, port);
           o.robot = url;
         },
         "run against a robot across the UDP transport, e.g. udp://127.0.0.1:5600 (a `rehab "
         "sim-server`; docs/RUNTIME.md) instead of the in-process simulation")
      ->type_name("URL");
}

}  // namespace rehab::cli
