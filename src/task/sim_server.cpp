#include "rehab/task/sim_server.hpp"

#include <arpa/inet.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <deque>
#include <iostream>
#include <random>

#include "rehab/core/error.hpp"
#include "rehab/core/random.hpp"
#include "rehab/sim/plant_truth.hpp"
#include "rehab/sim/simulated_robot.hpp"

namespace rehab::task {
namespace {

using Clock = std::chrono::steady_clock;
namespace udp = runtime::udp;

}  // namespace

struct SimServer::Impl {
  Impl(const model::Device& dev, const SimServerOptions& o)
      : cfg(dev.config),
        opt(o),
        plant(dev.config, sim::draw_unit(dev, o.seed), o.seed),
        loss(o.seed, core::kStreamTransportLoss) {}
  model::DeviceConfig cfg;
  SimServerOptions opt;
  sim::SimulatedRobot plant;
  core::RandomStream loss;
  std::random_device entropy;  ///< the episodes' tokens: unpredictable, unlike the seeded streams
  int fd = -1;
  // The running episode: who opened it and its token.
  sockaddr_in peer{};
  uint32_t session = 0;
  uint64_t token = 0;
  udp::AcceptPacket accept;
  struct Delayed {
    Clock::time_point release;
    udp::MeasurementPacket packet;
  };
  std::deque<Delayed> delayed;

  bool drop() { return opt.loss > 0.0 && loss.uniform() < opt.loss; }
  bool blackout(double t) const {
    return opt.blackout_at_s >= 0.0 && t >= opt.blackout_at_s &&
           t < opt.blackout_at_s + opt.blackout_ms * 1e-3;
  }
  uint64_t draw_token() {
    uint64_t t = 0;
    while (t == 0) t = (static_cast<uint64_t>(entropy()) << 32) ^ entropy();  // 0: "none"
    return t;
  }
  template <class Packet>
  bool send_to(const Packet& p, const sockaddr_in& to) {
    return ::sendto(fd, &p, sizeof p, MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&to),
                    sizeof to) == static_cast<ssize_t>(sizeof p);
  }
  void send_to_peer(const udp::MeasurementPacket& p, SimServerStats& st) {
    if (send_to(p, peer)) ++st.frames_sent;
  }
  /// A start the plant can take: every joint finite and within its range; else the refusal.
  bool start_ok(const udp::ResetPacket& r, udp::RefusePacket& no) const {
    const auto& lim = cfg.safety;
    for (int j = 0; j < cfg.dofs; ++j) {
      const double q = r.q0[j];
      const bool finite = std::isfinite(q);
      if (finite && q >= lim.joint_position_min[j] && q <= lim.joint_position_max[j]) continue;
      no.h.type = static_cast<uint16_t>(udp::Type::kRefuse);
      no.h.session = r.h.session;
      no.h.dofs = static_cast<uint32_t>(cfg.dofs);
      no.reason = finite ? udp::RefusePacket::kStartOutOfRange : udp::RefusePacket::kStartNotFinite;
      no.joint = j;
      no.value = q;
      no.lo = lim.joint_position_min[j];
      no.hi = lim.joint_position_max[j];
      return false;
    }
    return true;
  }
  void pack(udp::MeasurementPacket& p, uint64_t seq, const Measurements& m) const {
    const sim::Truth& tr = plant.truth();
    const int n = cfg.dofs, mt = static_cast<int>(cfg.task_axes.size());
    p = udp::MeasurementPacket{};
    p.h.type = static_cast<uint16_t>(udp::Type::kMeasurement);
    p.h.session = session;
    p.h.token = token;
    p.h.dofs = static_cast<uint32_t>(n);
    p.h.seq = seq;
    p.h.t = m.t;
    p.has_current = m.has_current;
    p.has_joint_torque = m.has_joint_torque;
    p.has_wrench = m.has_wrench;
    p.wrench_in_base = m.wrench.frame == Wrench::Frame::kBase;
    p.task_dims = static_cast<uint32_t>(mt);
    for (int j = 0; j < n; ++j) {
      p.q[j] = m.q[j];
      if (m.has_current) p.current[j] = m.current[j];
      if (m.has_joint_torque) p.joint_torque[j] = m.joint_torque[j];
      p.true_q[j] = tr.q[j];
      p.true_qd[j] = tr.qd[j];
      p.friction_effort[j] = tr.friction_effort[j];
    }
    p.wrench_t = m.wrench.t;
    for (int a = 0; a < 3; ++a) {
      p.force[a] = m.wrench.force[a];
      p.torque[a] = m.wrench.torque[a];
    }
    for (int a = 0; a < mt; ++a) {
      p.ee_position[a] = tr.ee_position[a];
      p.ee_velocity[a] = tr.ee_velocity[a];
      p.ee_external_force[a] = tr.ee_external_force[a];
    }
  }
};

SimServer::SimServer(const model::Device& dev, const SimServerOptions& options) {
  if (!(options.loss >= 0.0 && options.loss < 1.0))
    throw ConfigError("--loss", "", "must lie in [0, 1)");
  sockaddr_in a = udp::make_address(options.bind, options.port, "--bind");
  impl_ = new Impl(dev, options);
  auto& im = *impl_;
  unit_ = {dev.config.name, "seed " + std::to_string(options.seed)};
  im.accept.h.type = static_cast<uint16_t>(udp::Type::kAccept);
  im.accept.h.dofs = static_cast<uint32_t>(dev.config.dofs);
  udp::put_text(im.accept.device, unit_.device);
  udp::put_text(im.accept.unit, unit_.unit);
  // No SO_REUSEADDR: with it a second socket could bind the same port and take the episode's
  // datagrams (UDP has no TIME_WAIT that would need it).
  im.fd = udp::make_socket();
  if (::bind(im.fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
    const std::string why = std::strerror(errno);
    ::close(im.fd);
    delete impl_;
    impl_ = nullptr;
    throw RunFailure("cannot listen on udp://" + options.bind + ":" + std::to_string(options.port) +
                     ": " + why);
  }
  socklen_t len = sizeof a;
  ::getsockname(im.fd, reinterpret_cast<sockaddr*>(&a), &len);
  port_ = ntohs(a.sin_port);
  stats_.round_trip_us.reserve(options.round_trip_capacity);
}

SimServer::~SimServer() {
  if (impl_) {
    if (impl_->fd >= 0) ::close(impl_->fd);
    delete impl_;
  }
}

void SimServer::serve(const std::atomic<bool>& stop) {
  auto& im = *impl_;
  const int n = im.cfg.dofs;
  const double T = im.cfg.control_period_s;
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(T));
  const auto delay = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(im.opt.delay_ms * 1e-3));
  Command cmd, safe;
  cmd.mode = safe.mode = im.cfg.native_command_mode();
  cmd.value.setZero(n);
  safe.value.setZero(n);
  udp::Datagram buf;
  struct {
    udp::Header h;
    udp::ResetPacket reset;
    udp::CommandPacket command;
  } rx;

  // Reads one datagram; returns its type (0 for none or a bad one) and records its source.
  auto take = [&](sockaddr_in& from) -> uint16_t {
    socklen_t len = sizeof from;
    const ssize_t r = ::recvfrom(im.fd, buf.bytes, sizeof buf.bytes, MSG_DONTWAIT,
                                 reinterpret_cast<sockaddr*>(&from), &len);
    if (r <= 0) return 0;
    if (r < static_cast<ssize_t>(sizeof(udp::Header))) {
      ++stats_.bad_datagrams;
      return 0;
    }
    rx.h = buf.header();
    const bool dofs_ok = rx.h.dofs == static_cast<uint32_t>(n);
    if (udp::header_ok(rx.h, r, sizeof(udp::ResetPacket), udp::Type::kReset) && dofs_ok) {
      rx.reset = buf.as<udp::ResetPacket>();
      return rx.h.type;
    }
    if (udp::header_ok(rx.h, r, sizeof(udp::CommandPacket), udp::Type::kCommand) && dofs_ok) {
      rx.command = buf.as<udp::CommandPacket>();
      if (rx.command.mode <= static_cast<uint32_t>(Command::Mode::kJointVelocity)) return rx.h.type;
    }
    if (udp::header_ok(rx.h, r, sizeof(udp::Header), udp::Type::kBye)) return rx.h.type;
    ++stats_.bad_datagrams;
    return 0;
  };

  // A reset waiting to be served: one taken while idle, or the running client's next episode.
  bool have_reset = false;
  sockaddr_in reset_from{};
  udp::ResetPacket reset;
  while (!stop.load()) {
    if (im.opt.episodes > 0 && stats_.episodes >= static_cast<uint64_t>(im.opt.episodes)) return;
    if (!have_reset) {
      // Idle: wait for a controller's kReset; anything else belongs to no episode.
      if (!udp::wait_readable(im.fd, 0.1)) continue;
      const uint16_t type = take(reset_from);
      if (type == 0) continue;
      if (type != static_cast<uint16_t>(udp::Type::kReset)) {
        ++stats_.foreign_dropped;
        continue;
      }
      reset = rx.reset;
    }
    have_reset = false;
    udp::RefusePacket refusal;
    if (!im.start_ok(reset, refusal)) {
      ++stats_.resets_refused;
      im.send_to(refusal, reset_from);
      continue;
    }
    // The episode is the sender's, under a token drawn for it.
    im.peer = reset_from;
    im.session = reset.h.session;
    im.token = im.draw_token();
    im.accept.h.session = im.session;
    im.accept.h.token = im.token;
    im.send_to(im.accept, im.peer);
    VecJ q0(n);
    for (int j = 0; j < n; ++j) q0[j] = reset.q0[j];
    im.plant.reset(q0);
    im.delayed.clear();
    cmd.value.setZero();
    ++stats_.episodes;
    bool drive_stopped = false, next_episode = false;
    const auto start = Clock::now();
    auto last_command = start;
    uint64_t newest_seq = 0;
    for (uint64_t k = 0; !stop.load() && !next_episode; ++k) {
      const Measurements& meas = im.plant.read();
      const double t = meas.t;
      const bool dark = im.blackout(t);
      udp::MeasurementPacket out;
      im.pack(out, k, meas);
      if (dark || im.drop())
        ++stats_.frames_dropped;
      else if (im.opt.delay_ms > 0.0)
        im.delayed.push_back({Clock::now() + delay, out});
      else
        im.send_to_peer(out, stats_);
      const auto sent_at = Clock::now();
      ++stats_.ticks;
      // Until this tick's deadline: deliver delayed frames, take commands.
      const auto deadline = start + static_cast<Clock::rep>(k + 1) * period;  // signed: the
      // differences below must be able to go negative
      if (Clock::now() > deadline) ++stats_.late_ticks;
      for (;;) {
        while (!im.delayed.empty() && im.delayed.front().release <= Clock::now()) {
          im.send_to_peer(im.delayed.front().packet, stats_);
          im.delayed.pop_front();
        }
        auto until = deadline;
        if (!im.delayed.empty() && im.delayed.front().release < until)
          until = im.delayed.front().release;
        const double wait = std::chrono::duration<double>(until - Clock::now()).count();
        if (wait <= 0.0 && Clock::now() >= deadline) break;
        if (!udp::wait_readable(im.fd, wait)) continue;
        sockaddr_in src{};
        const uint16_t type = take(src);
        if (type == 0) continue;
        const bool from_peer = udp::same_endpoint(src, im.peer);
        if (type == static_cast<uint16_t>(udp::Type::kReset)) {
          if (from_peer && rx.h.session == im.session) {
            im.send_to(im.accept, im.peer);  // the client did not get the acceptance: again
            continue;
          }
          if (from_peer && rx.h.token == im.token) {
            // The same client's next episode (it restarted): serve it at once.
            reset_from = src;
            reset = rx.reset;
            have_reset = next_episode = true;
            break;
          }
          ++stats_.foreign_dropped;  // another controller's, or a forged one
          continue;
        }
        if (!from_peer || rx.h.session != im.session || rx.h.token != im.token) {
          ++stats_.foreign_dropped;
          continue;
        }
        if (type == static_cast<uint16_t>(udp::Type::kBye)) {
          next_episode = true;
          break;
        }
        if (dark || im.drop()) {
          ++stats_.commands_dropped;
          continue;
        }
        // A command answers a frame sent (seq <= k) and is not older than the one held.
        if (rx.command.h.seq > k || rx.command.h.seq < newest_seq) {
          ++stats_.commands_stale;
          continue;
        }
        newest_seq = rx.command.h.seq;
        if (newest_seq == k && im.opt.delay_ms <= 0.0 &&
            stats_.round_trip_us.size() < stats_.round_trip_us.capacity())
          stats_.round_trip_us.push_back(
              std::chrono::duration<double, std::micro>(Clock::now() - sent_at).count());
        cmd.mode = static_cast<Command::Mode>(rx.command.mode);
        for (int j = 0; j < n; ++j) cmd.value[j] = rx.command.value[j];
        last_command = Clock::now();
        ++stats_.commands;
      }
      // The drive's own watchdog: no command for safety.watchdog_s -> actuators to zero,
      // latched for the rest of the episode.
      const double silent = std::chrono::duration<double>(Clock::now() - last_command).count();
      if (!drive_stopped && silent > im.cfg.safety.watchdog_s) {
        drive_stopped = true;
        ++stats_.watchdog_stops;
        std::cerr << "sim-server: drive watchdog at t = " << t << " s: no command for "
                  << silent * 1e3 << " ms; actuators to zero until the next reset\n";
      }
      im.plant.write(drive_stopped ? safe : cmd);
      for (int s = 0; s < im.plant.substeps(); ++s) im.plant.step();
      if (silent > im.opt.idle_timeout_s) break;  // the controller is gone
    }
  }
}

}  // namespace rehab::task
