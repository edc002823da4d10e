// The UDP transport: a controller in one process, the simulated device in another
// (`rehab sim-server`, task/sim_server.hpp), one datagram each way per control tick on loopback.
// This file is the controller's end and the protocol both ends share; it is the same code on
// hardware (a driver speaking the protocol in place of the sim-server) and includes nothing of
// sim/.
//
// Protocol (version 2; fixed-size datagrams, host byte order, so both ends must run on the same
// machine, which loopback implies):
//  - the controller sends kReset with a fresh session number and the start configuration (and,
//    for its next episode, the token of its running one); the server checks the start (finite,
//    within safety.joint_position_min/max: otherwise kRefuse), binds the episode to the
//    sender's address and port, draws a random 64-bit token, answers kAccept (session, token and
//    the unit it simulates: device name and "seed N"), places its robot at the start at rest
//    and starts its clock;
//  - every control period the server sends kMeasurement (sequence number k = the tick, the
//    measurement's time stamp, every channel the device has, and, as a simulation extension, the
//    plant's truth for the controller's log and scoring); the controller answers with kCommand
//    carrying the same sequence number and the token;
//  - the server applies the newest command it holds at each tick (zero-order hold: a lost command
//    keeps the last one); its drive watchdog switches the actuators to the safe state (zero
//    current, torque or velocity) when no command came for safety.watchdog_s, latched until the
//    next kReset;
//  - kBye (with the token) ends the episode.
// The server drops and counts every datagram that is not of the running episode: another
// address or port, another session, a wrong token, a command for a frame it has not sent or
// older than the newest it holds. The controller accepts a frame only from the server it
// connected to, of its session and token, and with a sequence number within a window of the
// expected one (UdpRobot::sequence_window()); a number outside it is a transport fault, which
// trips the supervisor. Datagrams of the wrong size, magic, version or number of joints are
// dropped (and counted). Non-finite values are carried as they are: judging them is the safety
// supervisor's job, not the transport's.
#pragma once

#include <netinet/in.h>
#include <sys/types.h>

#include <cstdint>
#include <cstring>
#include <string>

#include "rehab/core/robot_io.hpp"
#include "rehab/core/simulation_hook.hpp"
#include "rehab/model/device.hpp"

namespace rehab::runtime {

class SafetySupervisor;

namespace udp {

inline constexpr uint32_t kMagic = 0x42414852u;  // "RHAB"
inline constexpr uint16_t kVersion = 2;
enum class Type : uint16_t {
  kReset = 1,
  kMeasurement = 2,
  kCommand = 3,
  kBye = 4,
  kAccept = 5,
  kRefuse = 6
};

struct Header {
  uint32_t magic = kMagic;
  uint16_t version = kVersion;
  uint16_t type = 0;
  uint32_t session = 0;
  uint32_t dofs = 0;
  uint64_t seq = 0;
  /// The episode's token, drawn by the server (kAccept) and carried by every datagram of the
  /// episode after it; a kReset carries the sender's running episode's token, or 0.
  uint64_t token = 0;
  double t = 0.0;  ///< measurement time stamp [s] (kMeasurement), else 0
};

struct ResetPacket {
  Header h;
  double q0[kMaxJoints] = {};
};

/// The server's answer to an accepted kReset: the episode's token and the unit it simulates.
struct AcceptPacket {
  Header h;
  char device[64] = {};  ///< the device's name, NUL-terminated
  char unit[64] = {};    ///< the unit's identity ("seed N" for a simulated unit), NUL-terminated
};

/// The server's answer to a kReset it refused.
struct RefusePacket {
  enum Reason : uint32_t { kStartNotFinite = 1, kStartOutOfRange = 2 };
  Header h;
  uint32_t reason = 0;
  int32_t joint = -1;
  double value = 0.0, lo = 0.0, hi = 0.0;  ///< the start position and the joint's range
};

struct MeasurementPacket {
  Header h;
  uint8_t has_current = 0, has_joint_torque = 0, has_wrench = 0, wrench_in_base = 0;
  uint32_t task_dims = 0;
  double q[kMaxJoints] = {}, current[kMaxJoints] = {}, joint_torque[kMaxJoints] = {};
  double wrench_t = 0.0, force[3] = {}, torque[3] = {};
  // Simulation extension: the plant's truth (evaluation only; a real driver sends zeros).
  double true_q[kMaxJoints] = {}, true_qd[kMaxJoints] = {}, friction_effort[kMaxJoints] = {};
  double ee_position[kMaxTask] = {}, ee_velocity[kMaxTask] = {}, ee_external_force[kMaxTask] = {};
};

struct CommandPacket {
  Header h;
  uint32_t mode = 0;  ///< Command::Mode
  uint32_t reserved = 0;
  double value[kMaxJoints] = {};
};

/// A receive buffer for any datagram of the protocol, larger than the largest: a datagram that
/// fills it is of no type (recv cuts it to the buffer, whose size no type has).
struct Datagram {
  alignas(8) unsigned char bytes[sizeof(MeasurementPacket) + 8];
  Header header() const { return as<Header>(); }
  template <class Packet>
  Packet as() const {
    static_assert(sizeof(Packet) < sizeof(bytes));
    Packet p;
    std::memcpy(&p, bytes, sizeof p);
    return p;
  }
};

/// "udp://A.B.C.D:PORT" -> address and port; ConfigError naming `option` otherwise.
void parse_url(const std::string& url, const std::string& option, std::string& host, int& port);

// The socket plumbing both ends share.
/// A numeric IPv4 address and port; ConfigError naming `option` for anything else.
sockaddr_in make_address(const std::string& host, int port, const std::string& option);
/// A UDP socket (close-on-exec); RunFailure when none can be made.
int make_socket();
/// Waits until `fd` is readable or `timeout_s` passes; true if readable.
bool wait_readable(int fd, double timeout_s);
/// A datagram of `got` bytes is a well-formed `type` of `want` bytes (magic, version, joints).
bool header_ok(const Header& h, ssize_t got, size_t want, Type type);
/// The same address and port.
bool same_endpoint(const sockaddr_in& a, const sockaddr_in& b);
/// `text` into `out` (NUL-terminated, cut to fit).
template <size_t N>
void put_text(char (&out)[N], const std::string& text) {
  const size_t n = text.size() < N - 1 ? text.size() : N - 1;
  for (size_t i = 0; i < N; ++i) out[i] = i < n ? text[i] : '\0';
}

}  // namespace udp

/// The unit a robot is: its device's name and the unit's identity ("seed N" for a simulated
/// unit, a serial number for hardware). A calibration is valid for the unit it was made on.
struct UnitIdentity {
  std::string device;
  std::string unit;
  /// "cbm-motus seed 3"; empty when unknown.
  std::string text() const { return device.empty() ? unit : device + " " + unit; }
};

/// The controller's end: a RobotIO whose robot is a `rehab sim-server` (or any server speaking
/// the protocol), and the simulation hook that carries the server's truth to the log.
class UdpRobot final : public RobotIO, public core::SimulationHook {
 public:
  /// Opens a socket towards `url` ("udp://127.0.0.1:PORT"). Throws ConfigError for a bad URL,
  /// RunFailure when no socket can be made.
  UdpRobot(const model::DeviceConfig& cfg, const std::string& url);
  ~UdpRobot() override;
  UdpRobot(const UdpRobot&) = delete;
  UdpRobot& operator=(const UdpRobot&) = delete;

  int dofs() const override { return n_; }
  /// The next measurement frame, waiting at most safety.watchdog_s for it. With nothing new in
  /// that time it returns the last frame unchanged: the supervisor sees a measurement that stopped
  /// advancing and trips (communication loss). Older frames queued behind a newer one are skipped.
  /// After a transport fault (a sequence number outside the window) it trips the attached
  /// supervisor (TripCause::kTransportFault) and returns the last good frame unchanged from then
  /// on, so that a supervisor not attached trips too (the frame stops advancing).
  const Measurements& read() override;
  /// Sends the command for the last frame read (its sequence number).
  void write(const Command& cmd) override;
  /// Starts an episode: asks the server to place its robot at q0, resent every 100 ms, and waits
  /// (<= 5 s: a server busy with another controller's episode takes it 2 s after that one's
  /// last command) for its acceptance and first frame. Throws RunFailure when the server does
  /// not answer, refuses the start (naming the joint) or its first frame is out of sequence.
  void reset(const VecJ& q0) override;
  const core::Truth& truth() const override { return truth_; }
  /// The server runs on its own clock: nothing to do.
  void advance() override {}
  /// Ends the episode on the server (kBye).
  void bye();
  /// The supervisor that a transport fault trips (the episode's); null: none.
  void attach_supervisor(SafetySupervisor* safety) { safety_ = safety; }

  /// The unit the server said it is (kAccept of the last reset); empty before a reset.
  const UnitIdentity& unit_identity() const { return unit_; }
  /// A frame is taken when its sequence number is above the last one by at most this many
  /// (frames lost in between are counted); one within this many behind is an old duplicate and
  /// dropped; anything else is a transport fault. 2 x the watchdog's periods + 1: a longer gap
  /// trips the supervisor's watchdog checks first.
  uint64_t sequence_window() const { return window_; }
  /// The transport fault, if any (not real-time: for the report after the episode).
  std::string fault() const;

  uint64_t frames() const { return frames_; }      ///< measurement frames received
  uint64_t frames_lost() const { return lost_; }   ///< gaps in the sequence numbers
  uint64_t stale_reads() const { return stale_; }  ///< read() calls that found nothing new
  uint64_t dropped() const { return dropped_; }    ///< datagrams not of this episode, duplicates

 private:
  bool receive(double timeout_s);
  /// Takes `p` when it is this episode's next frame (true); drops it, or latches a transport
  /// fault when its sequence number lies outside the window.
  bool take_frame(const udp::MeasurementPacket& p);

  model::DeviceConfig cfg_;
  int n_ = 0, m_ = 0;
  int fd_ = -1;
  uint64_t window_ = 1;
  uint32_t session_ = 0;
  uint64_t token_ = 0;
  bool accepted_ = false;  ///< the server accepted this session (token_ is its)
  uint64_t seq_ = 0;
  bool have_frame_ = false;
  bool pending_ = false;  ///< a frame received but not yet returned by read()
  bool faulted_ = false, fault_tripped_ = false;
  uint64_t fault_seq_ = 0, fault_expected_ = 0;
  double last_t_ = 0.0;  ///< time stamp of the last frame returned
  uint64_t frames_ = 0, lost_ = 0, stale_ = 0, dropped_ = 0;
  SafetySupervisor* safety_ = nullptr;
  UnitIdentity unit_;
  Measurements meas_;
  core::Truth truth_;
  udp::Datagram in_;
  udp::MeasurementPacket rx_;
  udp::CommandPacket tx_;
};

}  // namespace rehab::runtime
