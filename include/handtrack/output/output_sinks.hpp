// Where a frame's result goes besides the JSON Lines file: a CSV table (spreadsheets,
// plotting) and a UDP stream of robot joint commands (one JSON datagram per frame).
#pragma once
#include <fstream>
#include <string>
#include <vector>

#include "handtrack/model/hand_state.hpp"

namespace handtrack {

// One frame's result, as every sink sees it.
struct FrameOutput {
  int frame = 0;
  double timeMs = 0;
  bool valid = false;                   // false: the tracker had lost the hand
  HandState state = HandState::Zero();  // the estimate (the last valid one when invalid)
  Keypoints keypoints = zeroKeypoints();  // mm, left camera frame
  std::string robotName;                // e.g. "gifu_hand3"
  std::vector<std::string> jointNames;  // robot joints, in order
  std::vector<double> jointDeg;         // same order; may be empty when there is no robot
};

class OutputSink {
 public:
  virtual ~OutputSink() = default;
  virtual void write(const FrameOutput& f) = 0;
};

// Header: frame, time_ms, valid, the 14 state names, kp0_x, kp0_y, kp0_z ... kp20_z, then
// the robot joint names given here. One row per frame, flushed per row so a killed run
// leaves every written row. A row with no joint angles leaves those cells empty.
class CsvSink : public OutputSink {
 public:
  // Throws handtrack::Error naming the file when it cannot be created.
  // stateDim: the DOF columns, 17 or the paper's 14 (the thumb fixed).
  explicit CsvSink(const std::string& path, std::vector<std::string> robotJointNames = {},
                   int stateDim = kStateDim);
  void write(const FrameOutput& f) override;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::vector<std::string> jointNames_;
  int stateDim_ = kStateDim;
  std::ofstream out_;
};

// A UDP destination; only a numeric IPv4 address or "localhost" is accepted.
struct UdpTarget {
  std::string host;  // as given
  std::string ipv4;  // dotted quad actually used ("localhost" -> 127.0.0.1)
  int port = 0;
};

// Parses "HOST:PORT" (the `--udp` option); throws handtrack::Error naming --udp.
UdpTarget parseUdpTarget(const std::string& text);

// One JSON datagram per frame:
//   {"frame": 12, "time_ms": 400.0, "valid": true, "robot": "gifu_hand3",
//    "joints": {"thumb_J1": 18.0, ...}}
// Hold rule, enforced here and not by the caller: a frame that is not valid (or whose
// angles are not finite) repeats the LAST VALID command with "valid": false, never zeros
// or a guessed pose, since a robot fed zeros slams its hand open. Before any valid frame
// "joints" is null. Every frame is sent, so the receiver also sees that tracking is lost.
class UdpSink : public OutputSink {
 public:
  UdpSink(const std::string& host, int port);  // throws handtrack::Error naming --udp
  explicit UdpSink(const UdpTarget& target);
  ~UdpSink() override;
  UdpSink(const UdpSink&) = delete;
  UdpSink& operator=(const UdpSink&) = delete;

  // Throws std::invalid_argument for a valid frame without joint angles (a programming
  // error: a UDP sink needs a robot), handtrack::Error when the datagram cannot be sent at
  // all (a bad socket, too long). Never waits: a receiver that is absent, unreachable or
  // slow costs the datagram (counted, the first said on stderr), never the tracking.
  void write(const FrameOutput& f) override;
  int dropped() const { return dropped_; }
  // The datagram write(f) would send, advancing the hold state the same way.
  std::string datagram(const FrameOutput& f);
  const UdpTarget& target() const { return target_; }

 private:
  UdpTarget target_;
  int fd_ = -1;
  int dropped_ = 0;
  bool haveCommand_ = false;
  std::string robotName_;
  std::vector<std::string> heldNames_;
  std::vector<double> heldDeg_;
};

}  // namespace handtrack
