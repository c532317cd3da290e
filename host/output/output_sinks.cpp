#include "handtrack/output/output_sinks.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string_view>

#include "handtrack/common/errors.hpp"

namespace handtrack {
namespace {

// Enough digits to round-trip a millimetre or degree value without noise in the table.
std::string cell(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

// Cells are appended one by one: GCC 12 warns falsely (-Wrestrict) on "," + std::string.
void addCell(std::string& row, std::string_view v) {
  row += ',';
  row += v;
}

std::string csvHeader(const std::vector<std::string>& jointNames, int stateDim) {
  std::string h = "frame,time_ms,valid";
  for (int i = 0; i < stateDim; ++i) addCell(h, stateName(i));
  for (int k = 0; k < kNumKeypoints; ++k)
    for (const char* axis : {"_x", "_y", "_z"}) addCell(h, "kp" + std::to_string(k) + axis);
  for (const std::string& n : jointNames) addCell(h, n);
  return h;
}

void checkJoints(const FrameOutput& f, const std::vector<std::string>& expected,
                 const char* who) {
  if (!f.jointNames.empty() && f.jointNames != expected)
    throw std::invalid_argument(std::string(who) + ": frame's robot joints differ from the "
                                                   "sink's joint names");
  if (!f.jointDeg.empty() && f.jointDeg.size() != expected.size())
    throw std::invalid_argument(std::string(who) + ": " + std::to_string(f.jointDeg.size()) +
                                " joint angles for " + std::to_string(expected.size()) +
                                " joint names");
}

bool allFinite(const std::vector<double>& v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

[[noreturn]] void badUdp(const std::string& text, const std::string& why) {
  throw Error("--udp '" + text + "': " + why +
              " (expected HOST:PORT with a numeric IPv4 address or localhost, e.g. "
              "127.0.0.1:9000)");
}

}  // namespace

CsvSink::CsvSink(const std::string& path, std::vector<std::string> robotJointNames, int stateDim)
    : path_(path), jointNames_(std::move(robotJointNames)), stateDim_(stateDim), out_(path) {
  if (!out_) throwFileError(path_, "", "cannot create CSV file");
  out_ << csvHeader(jointNames_, stateDim_) << '\n' << std::flush;
}

void CsvSink::write(const FrameOutput& f) {
  checkJoints(f, jointNames_, "CsvSink");
  std::string row = std::to_string(f.frame);
  addCell(row, cell(f.timeMs));
  addCell(row, f.valid ? "1" : "0");
  for (int i = 0; i < stateDim_; ++i) addCell(row, cell(f.state[i]));
  for (const Eigen::Vector3d& p : f.keypoints)
    for (int a = 0; a < 3; ++a) addCell(row, cell(p[a]));
  for (size_t j = 0; j < jointNames_.size(); ++j)
    addCell(row, f.jointDeg.empty() ? std::string() : cell(f.jointDeg[j]));
  out_ << row << '\n' << std::flush;
  if (!out_) throwFileError(path_, "", "write failed");
}

UdpTarget parseUdpTarget(const std::string& text) {
  const size_t colon = text.rfind(':');
  if (colon == std::string::npos) badUdp(text, "no ':' before the port");
  UdpTarget t;
  t.host = text.substr(0, colon);
  const std::string port = text.substr(colon + 1);
  if (port.empty() || port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos)
    badUdp(text, "port '" + port + "' is not a number");
  t.port = std::stoi(port);
  if (t.port < 1 || t.port > 65535) badUdp(text, "port must be 1 to 65535");
  t.ipv4 = t.host == "localhost" ? "127.0.0.1" : t.host;
  in_addr addr{};
  if (inet_pton(AF_INET, t.ipv4.c_str(), &addr) != 1)
    badUdp(text, "host '" + t.host + "' is not a numeric IPv4 address or localhost");
  return t;
}

UdpSink::UdpSink(const std::string& host, int port)
    : UdpSink(parseUdpTarget(host + ":" + std::to_string(port))) {}

UdpSink::UdpSink(const UdpTarget& target) : target_(target) {
  fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
  if (fd_ < 0)
    throw Error("--udp " + target_.host + ":" + std::to_string(target_.port) +
                ": cannot create a UDP socket (" + std::strerror(errno) + ")");
}

UdpSink::~UdpSink() {
  if (fd_ >= 0) ::close(fd_);
}

std::string UdpSink::datagram(const FrameOutput& f) {
  const bool valid = f.valid && !f.jointDeg.empty() && allFinite(f.jointDeg);
  if (f.valid && f.jointDeg.empty())
    throw std::invalid_argument("UdpSink: a valid frame carries no robot joint angles");
  if (f.jointDeg.size() != f.jointNames.size() && !f.jointDeg.empty())
    throw std::invalid_argument("UdpSink: joint names and angles differ in count");
  if (valid) {
    haveCommand_ = true;
    robotName_ = f.robotName;
    heldNames_ = f.jointNames;
    heldDeg_ = f.jointDeg;
  }
  nlohmann::ordered_json j;
  j["frame"] = f.frame;
  j["time_ms"] = f.timeMs;
  j["valid"] = valid;
  j["robot"] = haveCommand_ ? robotName_ : f.robotName;
  if (haveCommand_) {
    nlohmann::ordered_json joints = nlohmann::ordered_json::object();
    for (size_t i = 0; i < heldNames_.size(); ++i) joints[heldNames_[i]] = heldDeg_[i];
    j["joints"] = std::move(joints);
  } else {
    j["joints"] = nullptr;
  }
  return j.dump();
}

void UdpSink::write(const FrameOutput& f) {
  const std::string msg = datagram(f);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(target_.port));
  inet_pton(AF_INET, target_.ipv4.c_str(), &addr.sin_addr);
  const ssize_t n = ::sendto(fd_, msg.data(), msg.size(), MSG_DONTWAIT,
                             reinterpret_cast<const sockaddr*>(&addr), sizeof addr);
  if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS || errno == ECONNREFUSED ||
                errno == EHOSTUNREACH || errno == ENETUNREACH || errno == EHOSTDOWN || errno == ENETDOWN)) {
    if (dropped_++ == 0)
      std::fprintf(stderr, "\nhandtrack: warning: --udp %s:%d: frame %d not sent (%s); tracking goes on, "
                           "later drops are counted\n", target_.host.c_str(), target_.port, f.frame,
                   std::strerror(errno));
    return;
  }
  if (n != static_cast<ssize_t>(msg.size()))
    throw Error("--udp " + target_.host + ":" + std::to_string(target_.port) +
                ": sending frame " + std::to_string(f.frame) + " failed (" +
                (n < 0 ? std::strerror(errno) : "short write") + ")");
}

}  // namespace handtrack
