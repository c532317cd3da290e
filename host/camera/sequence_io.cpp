#include "handtrack/camera/sequence_io.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <unistd.h>
#include <algorithm>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "handtrack/common/errors.hpp"

namespace handtrack {

nlohmann::json stateToJson(const HandState& s, int dims) {
  nlohmann::json j = nlohmann::json::object();
  for (int i = 0; i < dims; ++i) j[std::string(stateName(i))] = s[i];
  return j;
}

HandState stateFromJson(const nlohmann::json& j, const std::string& where, int* dims) {
  if (!j.is_object()) throw Error(where + ": key 'state': not an object");
  HandState s = HandState::Zero();
  // The paper's 14 are always there; the thumb's three come all together or not at all.
  const bool thumb = j.contains(std::string(stateName(kThumbCmcAbd)));
  const int n = thumb ? kStateDim : kPaperStateDim;
  for (int i = 0; i < n; ++i) {
    const std::string name(stateName(i));
    auto it = j.find(name);
    if (it == j.end() || !it->is_number())
      throw Error(where + ": key 'state." + name + "': missing or not a number");
    s[i] = it->get<double>();
  }
  if (dims) *dims = n;
  return s;
}

nlohmann::json toJson(const FrameRecord& r) {
  nlohmann::json j = r.extra;
  j["frame"] = r.frame;
  j["time_ms"] = r.timeMs;
  j["valid"] = r.valid;
  if (r.hasState) j["state"] = stateToJson(r.state, r.stateDim);
  nlohmann::json kp = nlohmann::json::array();
  for (const auto& p : r.keypoints) kp.push_back({p.x(), p.y(), p.z()});
  j["keypoints_mm"] = kp;
  if (!r.phase.empty()) {
    j["phase"] = r.phase;
    j["transition"] = {r.fromPosture, r.toPosture};
  }
  return j;
}

FrameRecord frameRecordFromJson(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) throw Error(where + ": not a JSON object");
  FrameRecord r;
  for (const auto& [key, value] : j.items()) {
    if (key == "frame") {
      if (!value.is_number_integer()) throw Error(where + ": key 'frame': not an integer");
      r.frame = value.get<int>();
    } else if (key == "time_ms") {
      if (!value.is_number()) throw Error(where + ": key 'time_ms': not a number");
      r.timeMs = value.get<double>();
    } else if (key == "valid") {
      if (!value.is_boolean()) throw Error(where + ": key 'valid': not true/false");
      r.valid = value.get<bool>();
    } else if (key == "state") {
      r.state = stateFromJson(value, where, &r.stateDim);
    } else if (key == "keypoints_mm") {
      if (!value.is_array() || value.size() != kNumKeypoints)
        throw Error(where + ": key 'keypoints_mm': expected 21 points");
      for (int k = 0; k < kNumKeypoints; ++k) {
        const auto& p = value[static_cast<size_t>(k)];
        if (!p.is_array() || p.size() != 3 || !p[0].is_number() || !p[1].is_number() ||
            !p[2].is_number())
          throw Error(where + ": key 'keypoints_mm[" + std::to_string(k) + "]': expected [x,y,z]");
        r.keypoints[static_cast<size_t>(k)] = {p[0].get<double>(), p[1].get<double>(),
                                               p[2].get<double>()};
      }
    } else if (key == "phase") {
      if (!value.is_string()) throw Error(where + ": key 'phase': not a string");
      r.phase = value.get<std::string>();
    } else if (key == "transition") {
      if (!value.is_array() || value.size() != 2 || !value[0].is_number_integer() ||
          !value[1].is_number_integer())
        throw Error(where + ": key 'transition': expected [from, to]");
      r.fromPosture = value[0].get<int>();
      r.toPosture = value[1].get<int>();
    } else {
      r.extra[key] = value;
    }
  }
  if (!j.contains("frame")) throw Error(where + ": key 'frame': missing");
  if (!j.contains("keypoints_mm")) throw Error(where + ": key 'keypoints_mm': missing");
  r.hasState = j.contains("state");
  return r;
}

std::vector<FrameRecord> readJsonLines(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open for reading");
  std::vector<FrameRecord> records;
  std::string line;
  int lineNo = 0;
  while (std::getline(in, line)) {
    ++lineNo;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = path + ":" + std::to_string(lineNo);
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (const nlohmann::json::exception& e) {  // syntax, or a number out of range
      throw Error(where + ": not valid JSON (" + e.what() + ")");
    }
    records.push_back(namingSource(where, [&] { return frameRecordFromJson(j, where); }));
  }
  return records;
}

JsonLinesWriter::JsonLinesWriter(const std::string& path)
    : path_(path), fd_(::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644)) {
  if (fd_ < 0) throw Error(path + ": cannot open for writing (" + std::strerror(errno) + ")");
}

JsonLinesWriter::~JsonLinesWriter() {
  if (fd_ >= 0) ::close(fd_);
}

void JsonLinesWriter::write(const nlohmann::json& j) {
  const std::string line = j.dump() + '\n';
  size_t done = 0;
  while (done < line.size()) {  // more than one write only when the disk fills up
    const ssize_t n = ::write(fd_, line.data() + done, line.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw Error(path_ + ": write failed (" + std::strerror(n < 0 ? errno : ENOSPC) + ")");
    done += static_cast<size_t>(n);
  }
}

std::string framePath(const std::string& dir, int view, int frame) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.png", frame);
  return (std::filesystem::path(dir) / (view == 0 ? "left" : "right") / name).string();
}

SequenceWriter::SequenceWriter(const std::string& dir, const StereoCamera* camera) : dir_(dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  for (const char* view : {"left", "right"}) {
    fs::create_directories(fs::path(dir) / view, ec);
    if (ec) throw Error(dir + "/" + view + ": cannot create (" + ec.message() + ")");
  }
  if (fs::exists(framePath(dir, 0, 0)) || fs::exists(framePath(dir, 1, 0)))
    throw Error(dir + ": already holds a sequence (left/000000.png); give an empty or new folder");
  if (camera) camera->save((fs::path(dir) / "calib.yml").string());
  const std::string times = (fs::path(dir) / "timestamps.csv").string();
  times_.open(times, std::ios::trunc);
  if (!times_) throw Error(times + ": cannot open for writing");
  times_ << "frame,source_frame,time_ms\n" << std::flush;
}

void SequenceWriter::write(const cv::Mat& left, const cv::Mat& right, int sourceFrame, double timeMs) {
  if (left.empty() || right.empty()) throw Error(dir_ + ": an empty image is not written (frame " +
                                                 std::to_string(sourceFrame) + " of the source)");
  // Fast PNG compression: a live camera's frames must be written at its rate.
  const std::vector<int> params = {cv::IMWRITE_PNG_COMPRESSION, 1};
  const std::string paths[2] = {framePath(dir_, 0, written_), framePath(dir_, 1, written_)};
  const cv::Mat* images[2] = {&left, &right};
  for (int v = 1; v >= 0; --v) {
    const std::string tmp = paths[v] + ".tmp.png";
    bool ok = false;
    try {
      ok = cv::imwrite(tmp, *images[v], params);
    } catch (const cv::Exception&) {
    }
    std::error_code ec;
    if (ok) std::filesystem::rename(tmp, paths[v], ec);
    if (!ok || ec) {
      std::error_code ignored;
      std::filesystem::remove(tmp, ignored);
      throw Error(paths[v] + ": cannot write" + (ec ? " (" + ec.message() + ")" : ""));
    }
  }
  char line[96];
  std::snprintf(line, sizeof(line), "%d,%d,%.3f\n", written_, sourceFrame, timeMs);
  times_ << line << std::flush;
  if (!times_) throw Error(dir_ + "/timestamps.csv: write failed");
  ++written_;
}

SequenceRecorder::SequenceRecorder(const std::string& dir, const StereoCamera* camera, size_t maxQueued)
    : writer_(dir, camera), maxQueued_(std::max<size_t>(maxQueued, 1)), thread_([this] { run(); }) {}

SequenceRecorder::~SequenceRecorder() {
  try {
    finish();
  } catch (const std::exception&) {
  }
}

void SequenceRecorder::rethrow() {
  if (error_) std::rethrow_exception(error_);
}

void SequenceRecorder::push(const cv::Mat& left, const cv::Mat& right, int sourceFrame, double timeMs) {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [this] { return queue_.size() < maxQueued_ || error_; });
  rethrow();
  queue_.push_back({left.clone(), right.clone(), sourceFrame, timeMs});
  changed_.notify_all();
}

int SequenceRecorder::finish() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closing_ = true;
    changed_.notify_all();
  }
  if (thread_.joinable()) thread_.join();
  std::lock_guard<std::mutex> lock(mutex_);
  rethrow();
  return writer_.written();
}

void SequenceRecorder::run() {
  for (;;) {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [this] { return !queue_.empty() || closing_; });
    if (queue_.empty() || error_) return;
    Item item = std::move(queue_.front());
    queue_.pop_front();
    changed_.notify_all();
    lock.unlock();
    try {
      writer_.write(item.left, item.right, item.sourceFrame, item.timeMs);
    } catch (...) {
      std::lock_guard<std::mutex> relock(mutex_);
      error_ = std::current_exception();
      changed_.notify_all();
      return;
    }
  }
}

int countSequenceFrames(const std::string& dir) {
  int n = 0;
  while (std::filesystem::exists(framePath(dir, 0, n))) ++n;
  return n;
}

}  // namespace handtrack
