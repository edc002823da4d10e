#include "rehab/runtime/udp_transport.hpp"

#include <arpa/inet.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>

#include "rehab/core/error.hpp"
#include "rehab/runtime/safety.hpp"

namespace rehab::runtime {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Text of a fixed-size field that must be NUL-terminated; false when it is not.
template <size_t N>
bool take_text(const char (&in)[N], std::string& out) {
  const size_t n = ::strnlen(in, N);
  if (n == N) return false;
  out.assign(in, n);
  return true;
}

// Time the client waits for the server to take its reset [s]: a server busy with another
// controller's episode ends it after SimServerOptions::idle_timeout_s (2 s) without commands.
constexpr double kResetTimeoutS = 5.0;
constexpr double kResetResendS = 0.1;

}  // namespace

namespace udp {

sockaddr_in make_address(const std::string& host, int port, const std::string& option) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  if (inet_pton(AF_INET, host.c_str(), &a.sin_addr) != 1)
    throw ConfigError(option, "", "'" + host + "' is not a numeric IPv4 address");
  return a;
}

int make_socket() {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) throw RunFailure(std::string("cannot create a UDP socket: ") + std::strerror(errno));
  return fd;
}

bool wait_readable(int fd, double timeout_s) {
  if (!(timeout_s > 0.0)) timeout_s = 0.0;
  pollfd p{fd, POLLIN, 0};
  timespec ts{static_cast<time_t>(timeout_s),
              static_cast<long>((timeout_s - std::floor(timeout_s)) * 1e9)};
  return ::ppoll(&p, 1, &ts, nullptr) > 0 && (p.revents & POLLIN);
}

bool header_ok(const Header& h, ssize_t got, size_t want, Type type) {
  return got == static_cast<ssize_t>(want) && h.magic == kMagic && h.version == kVersion &&
         h.type == static_cast<uint16_t>(type) && h.dofs <= static_cast<uint32_t>(kMaxJoints);
}

bool same_endpoint(const sockaddr_in& a, const sockaddr_in& b) {
  return a.sin_family == b.sin_family && a.sin_port == b.sin_port &&
         a.sin_addr.s_addr == b.sin_addr.s_addr;
}

void parse_url(const std::string& url, const std::string& option, std::string& host, int& port) {
  const std::string scheme = "udp://";
  const auto colon = url.rfind(':');
  if (url.compare(0, scheme.size(), scheme) != 0 || colon == std::string::npos ||
      colon < scheme.size())
    throw ConfigError(option, "", "'" + url + "' is not of the form udp://127.0.0.1:PORT");
  host = url.substr(scheme.size(), colon - scheme.size());
  const std::string p = url.substr(colon + 1);
  if (p.empty() || p.size() > 5 || p.find_first_not_of("0123456789") != std::string::npos ||
      std::stoi(p) < 1 || std::stoi(p) > 65535)
    throw ConfigError(option, "", "port '" + p + "' must be a whole number in 1..65535");
  port = std::stoi(p);
  make_address(host, port, option);  // validates the address
}

}  // namespace udp

// ---------------------------------------------------------------------------------------------
// The controller's end.

namespace {

// Receives one datagram into `d`; its length, or -1 when none or shorter than a header.
ssize_t receive_one(int fd, udp::Datagram& d) {
  const ssize_t r = ::recv(fd, d.bytes, sizeof d.bytes, MSG_DONTWAIT);
  return r >= static_cast<ssize_t>(sizeof(udp::Header)) ? r : -1;
}

}  // namespace

UdpRobot::UdpRobot(const model::DeviceConfig& cfg, const std::string& url)
    : cfg_(cfg), n_(cfg.dofs), m_(static_cast<int>(cfg.task_axes.size())) {
  std::string host;
  int port = 0;
  udp::parse_url(url, "--robot", host, port);
  const sockaddr_in to = udp::make_address(host, port, "--robot");
  fd_ = udp::make_socket();
  if (::connect(fd_, reinterpret_cast<const sockaddr*>(&to), sizeof to) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd_);
    throw RunFailure("cannot reach " + url + ": " + why);
  }
  // The window: a frame more than the watchdog's periods after the last is a gap the
  // supervisor trips on (kMeasurementGap / kStaleMeasurement); twice that and one more is
  // beyond any sequence a working transport delivers.
  window_ = 2 * static_cast<uint64_t>(std::ceil(cfg.safety.watchdog_s / cfg.control_period_s)) + 1;
  meas_.q.setZero(n_);
  meas_.current.setZero(n_);
  meas_.joint_torque.setZero(n_);
  truth_.q.setZero(n_);
  truth_.qd.setZero(n_);
  truth_.qdd.setZero(n_);
  truth_.friction_effort.setZero(n_);
  truth_.ee_position.setZero(m_);
  truth_.ee_velocity.setZero(m_);
  truth_.ee_external_force.setZero(m_);
  // A session number the server has not seen from this client: time and address based (it
  // tells this client's episodes apart; the server's token is what authenticates them).
  session_ = static_cast<uint32_t>(Clock::now().time_since_epoch().count() ^
                                   reinterpret_cast<uintptr_t>(this));
}

UdpRobot::~UdpRobot() {
  if (fd_ >= 0) ::close(fd_);
}

std::string UdpRobot::fault() const {
  if (!faulted_) return "";
  return "frame sequence number " + std::to_string(fault_seq_) + " where " +
         std::to_string(fault_expected_) + " was expected (window " + std::to_string(window_) + ")";
}

bool UdpRobot::take_frame(const udp::MeasurementPacket& p) {
  if (!accepted_ || p.h.session != session_ || p.h.token != token_) {
    ++dropped_;  // another episode's (or an unauthenticated) frame
    return false;
  }
  const uint64_t expected = have_frame_ ? seq_ + 1 : 0;
  if (have_frame_ && p.h.seq <= seq_ && seq_ - p.h.seq < window_) {
    ++dropped_;  // a duplicate, or overtaken by a newer frame
    return false;
  }
  if (p.h.seq < expected || p.h.seq - expected >= window_) {
    faulted_ = true;
    fault_seq_ = p.h.seq;
    fault_expected_ = expected;
    return false;
  }
  lost_ += p.h.seq - expected;
  rx_ = p;
  seq_ = p.h.seq;
  have_frame_ = true;
  return true;
}

bool UdpRobot::receive(double timeout_s) {
  // Takes every datagram waiting (and waits for the first up to timeout_s); keeps the newest
  // frame of this episode. False after a transport fault.
  const auto t0 = Clock::now();
  bool got_new = false;
  udp::Datagram& d = in_;
  while (!faulted_) {
    const double left = got_new ? 0.0 : timeout_s - seconds_since(t0);
    if (!udp::wait_readable(fd_, left)) return got_new;
    const ssize_t r = receive_one(fd_, d);
    if (r < 0) continue;
    if (!udp::header_ok(d.header(), r, sizeof(udp::MeasurementPacket), udp::Type::kMeasurement) ||
        d.header().dofs != static_cast<uint32_t>(n_)) {
      ++dropped_;  // a repeated kAccept, or a malformed datagram
      continue;
    }
    if (take_frame(d.as<udp::MeasurementPacket>())) got_new = true;
  }
  return false;
}

const Measurements& UdpRobot::read() {
  if (pending_) {
    pending_ = false;
  } else if (!faulted_ && !receive(cfg_.safety.watchdog_s)) {
    if (!faulted_) {
      ++stale_;
      return meas_;  // nothing new: the supervisor sees a frame that stopped advancing
    }
  }
  if (faulted_) {
    // A transport fault: the last good frame from now on, and the supervisor told why.
    if (safety_ && !fault_tripped_)
      safety_->trip_external(TripCause::kTransportFault, static_cast<double>(fault_seq_),
                             static_cast<double>(fault_expected_), last_t_);
    fault_tripped_ = true;
    return meas_;
  }
  ++frames_;
  const auto& p = rx_;
  meas_.t = p.h.t;
  meas_.has_current = p.has_current != 0;
  meas_.has_joint_torque = p.has_joint_torque != 0;
  meas_.has_wrench = p.has_wrench != 0;
  for (int j = 0; j < n_; ++j) {
    meas_.q[j] = p.q[j];
    meas_.current[j] = p.current[j];
    meas_.joint_torque[j] = p.joint_torque[j];
    truth_.q[j] = p.true_q[j];
    truth_.qd[j] = p.true_qd[j];
    truth_.friction_effort[j] = p.friction_effort[j];
  }
  meas_.wrench.frame = p.wrench_in_base ? Wrench::Frame::kBase : Wrench::Frame::kSensor;
  meas_.wrench.t = p.wrench_t;
  for (int a = 0; a < 3; ++a) {
    meas_.wrench.force[a] = p.force[a];
    meas_.wrench.torque[a] = p.torque[a];
  }
  for (int a = 0; a < m_; ++a) {
    truth_.ee_position[a] = p.ee_position[a];
    truth_.ee_velocity[a] = p.ee_velocity[a];
    truth_.ee_external_force[a] = p.ee_external_force[a];
  }
  truth_.t = p.h.t;
  last_t_ = p.h.t;
  return meas_;
}

void UdpRobot::write(const Command& cmd) {
  tx_.h.type = static_cast<uint16_t>(udp::Type::kCommand);
  tx_.h.session = session_;
  tx_.h.token = token_;
  tx_.h.dofs = static_cast<uint32_t>(n_);
  tx_.h.seq = seq_;
  tx_.h.t = meas_.t;
  tx_.mode = static_cast<uint32_t>(cmd.mode);
  for (int j = 0; j < n_ && j < cmd.value.size(); ++j) tx_.value[j] = cmd.value[j];
  // A full socket buffer or a refused datagram is a lost command: the server's hold and
  // watchdog handle it, as a lost datagram on a wire.
  (void)::send(fd_, &tx_, sizeof tx_, MSG_DONTWAIT);
}

void UdpRobot::reset(const VecJ& q0) {
  ++session_;
  have_frame_ = pending_ = accepted_ = faulted_ = fault_tripped_ = false;
  unit_ = UnitIdentity{};
  udp::ResetPacket r;
  r.h.type = static_cast<uint16_t>(udp::Type::kReset);
  r.h.session = session_;
  r.h.token = token_;  // the running episode's, so that the server lets this client start anew
  r.h.dofs = static_cast<uint32_t>(n_);
  for (int j = 0; j < n_; ++j) r.q0[j] = q0[j];
  udp::Datagram& d = in_;
  const auto t0 = Clock::now();
  double next_send = 0.0;
  while (seconds_since(t0) < kResetTimeoutS) {
    if (seconds_since(t0) >= next_send) {
      (void)::send(fd_, &r, sizeof r, 0);
      next_send += kResetResendS;
    }
    if (!udp::wait_readable(fd_, next_send - seconds_since(t0))) continue;
    const ssize_t got = receive_one(fd_, d);
    if (got < 0) continue;
    const udp::Header h = d.header();
    if (h.session != session_) {
      ++dropped_;
      continue;
    }
    if (udp::header_ok(h, got, sizeof(udp::RefusePacket), udp::Type::kRefuse)) {
      const auto no = d.as<udp::RefusePacket>();
      const std::string joint = no.joint >= 0 && no.joint < n_
                                    ? cfg_.joint_names[static_cast<size_t>(no.joint)]
                                    : std::to_string(no.joint);
      throw RunFailure("the sim-server refused the start position: joint " + joint + " at " +
                       std::to_string(no.value) +
                       (no.reason == udp::RefusePacket::kStartNotFinite
                            ? " is not finite"
                            : " lies outside its range [" + std::to_string(no.lo) + ", " +
                                  std::to_string(no.hi) + "]"));
    }
    if (udp::header_ok(h, got, sizeof(udp::AcceptPacket), udp::Type::kAccept) && !accepted_) {
      const auto ok = d.as<udp::AcceptPacket>();
      UnitIdentity unit;
      if (!take_text(ok.device, unit.device) || !take_text(ok.unit, unit.unit)) {
        ++dropped_;
        continue;
      }
      unit_ = unit;
      token_ = h.token;
      accepted_ = true;
      continue;
    }
    if (udp::header_ok(h, got, sizeof(udp::MeasurementPacket), udp::Type::kMeasurement) &&
        h.dofs == static_cast<uint32_t>(n_)) {
      if (take_frame(d.as<udp::MeasurementPacket>())) {
        pending_ = true;  // the loop's first read() returns this frame
        return;
      }
      if (faulted_) throw RunFailure("the sim-server's first frame is out of sequence: " + fault());
      continue;
    }
    ++dropped_;
  }
  throw RunFailure("the sim-server did not answer within " +
                   std::to_string(static_cast<int>(kResetTimeoutS)) +
                   " s (is `rehab sim-server` running on that port? one busy with another "
                   "controller takes a new one 2 s after that one's last command)");
}

void UdpRobot::bye() {
  udp::Header h;
  h.type = static_cast<uint16_t>(udp::Type::kBye);
  h.session = session_;
  h.token = token_;
  h.dofs = static_cast<uint32_t>(n_);
  (void)::send(fd_, &h, sizeof h, MSG_DONTWAIT);
}

}  // namespace rehab::runtime
