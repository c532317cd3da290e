#include "handtrack/camera/stereo_source.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <iterator>
#include <thread>
#include <utility>
#include <vector>
#include <opencv2/imgcodecs.hpp>

#include "handtrack/common/errors.hpp"
#include "handtrack/camera/sequence_io.hpp"

namespace handtrack {
namespace {

// A sequence folder's frame: PNG only. The signature is checked before decoding because
// cv::imread picks its decoder by the bytes, not the name, and some of OpenCV's decoders
// abort the process on bad input (GDCM's DICOM reader asserts: found by fuzzing).
cv::Mat readImage(const std::string& path) {
  static const unsigned char kPng[] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::ifstream in(path, std::ios::binary);
  const std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() < 8 || !std::equal(kPng, kPng + 8, bytes.begin())) return {};
  // The size its header states, checked before OpenCV allocates it.
  const std::optional<cv::Size> stated = statedImageSize(bytes);
  if (!stated || !plausibleImageSize(*stated)) return {};
  try {
    return cv::imdecode(bytes, cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    return {};
  }
}

}  // namespace

std::optional<cv::Size> statedImageSize(const std::vector<unsigned char>& b) {
  auto be16 = [&b](size_t i) { return b[i] << 8 | b[i + 1]; };
  auto be32 = [&b](size_t i) { return static_cast<long long>(b[i]) << 24 | b[i + 1] << 16 | b[i + 2] << 8 | b[i + 3]; };
  auto le32 = [&b](size_t i) {
    return static_cast<int32_t>(static_cast<uint32_t>(b[i]) | static_cast<uint32_t>(b[i + 1]) << 8 |
                                static_cast<uint32_t>(b[i + 2]) << 16 | static_cast<uint32_t>(b[i + 3]) << 24);
  };
  auto size = [](long long w, long long h) -> std::optional<cv::Size> {
    if (w <= 0 || h <= 0 || w > INT32_MAX || h > INT32_MAX) return std::nullopt;
    return cv::Size(static_cast<int>(w), static_cast<int>(h));
  };
  static const unsigned char kPng[] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (b.size() >= 24 && std::equal(kPng, kPng + 8, b.begin()) && std::equal(b.begin() + 12, b.begin() + 16, "IHDR"))
    return size(be32(16), be32(20));
  if (b.size() >= 26 && b[0] == 'B' && b[1] == 'M') {
    // OS/2's 12-byte header holds 16-bit sizes; the others 32-bit, a negative height meaning
    // rows stored top-down.
    if (le32(14) == 12) return size(b[18] | b[19] << 8, b[20] | b[21] << 8);
    const long long h = le32(22);
    return size(le32(18), h < 0 ? -h : h);
  }
  if (b.size() >= 4 && b[0] == 0xFF && b[1] == 0xD8) {
    // Markers up to the first start-of-frame (SOF0-15, not DHT C4, JPG C8, DAC CC).
    for (size_t i = 2; i + 9 < b.size();) {
      if (b[i] != 0xFF) return std::nullopt;
      const int m = b[i + 1];
      if (m == 0xFF) {
        ++i;
        continue;
      }
      if (m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC) return size(be16(i + 7), be16(i + 5));
      if (m == 0xD8 || (m >= 0xD0 && m <= 0xD7) || m == 0x01) {
        i += 2;
        continue;
      }
      i += 2 + static_cast<size_t>(be16(i + 2));
    }
  }
  return std::nullopt;
}

bool plausibleImageSize(cv::Size s) {
  return s.width > 0 && s.height > 0 && s.width <= kMaxImageSide && s.height <= kMaxImageSide &&
         static_cast<long long>(s.width) * s.height <= kMaxImagePixels;
}

namespace {

class SequenceDirSource final : public StereoSource {
 public:
  explicit SequenceDirSource(std::string dir) : dir_(std::move(dir)) {
    if (!std::filesystem::is_directory(std::filesystem::path(dir_) / "left") ||
        !std::filesystem::is_directory(std::filesystem::path(dir_) / "right"))
      throw Error(dir_ + ": not a stereo sequence folder (needs left/ and right/)");
    // The last frame number present in either view; gaps inside are unreadable frames.
    for (const auto& e : std::filesystem::directory_iterator(std::filesystem::path(dir_) / "left")) {
      const std::string stem = e.path().stem().string();
      if (e.path().extension() == ".png" && !stem.empty() &&
          stem.find_first_not_of("0123456789") == std::string::npos)
        count_ = std::max(count_, std::stoi(stem) + 1);
    }
    if (count_ == 0) throw Error(dir_ + "/left: no frames (expected 000000.png, 000001.png, ...)");
  }
  ReadStatus read(StereoFrame& out) override {
    if (next_ >= count_) return ReadStatus::kEnd;
    out.index = next_++;
    out.left = readImage(framePath(dir_, 0, out.index));
    out.right = readImage(framePath(dir_, 1, out.index));
    return out.left.empty() || out.right.empty() ? ReadStatus::kSkipped : ReadStatus::kFrame;
  }
  std::string describe() const override { return dir_; }
  int frameCount() const override { return count_; }

 private:
  std::string dir_;
  int count_ = 0;
  int next_ = 0;
};

cv::VideoCapture openCapture(const std::string& what) {
  cv::VideoCapture cap;
  try {
    cap.open(what);
  } catch (const cv::Exception&) {
  }
  if (!cap.isOpened()) throw Error(what + ": cannot open as a video or image pattern");
  return cap;
}

class VideoPairSource final : public StereoSource {
 public:
  VideoPairSource(const std::string& l, const std::string& r)
      : names_(l + " + " + r), left_(openCapture(l)), right_(openCapture(r)) {
    const double n = left_.get(cv::CAP_PROP_FRAME_COUNT);
    count_ = n > 0 ? static_cast<int>(n) : -1;
  }
  ReadStatus read(StereoFrame& out) override {
    const bool l = left_.grab(), r = right_.grab();
    if (!l || !r) return ReadStatus::kEnd;
    out.index = next_++;
    left_.retrieve(out.left);
    right_.retrieve(out.right);
    return out.left.empty() || out.right.empty() ? ReadStatus::kSkipped : ReadStatus::kFrame;
  }
  std::string describe() const override { return names_; }
  int frameCount() const override { return count_; }

 private:
  std::string names_;
  cv::VideoCapture left_, right_;
  int count_ = -1;
  int next_ = 0;
};

class SideBySideSource final : public StereoSource {
 public:
  explicit SideBySideSource(const std::string& v) : name_(v), cap_(openCapture(v)) {
    const double n = cap_.get(cv::CAP_PROP_FRAME_COUNT);
    count_ = n > 0 ? static_cast<int>(n) : -1;
  }
  ReadStatus read(StereoFrame& out) override {
    if (!cap_.read(frame_)) return ReadStatus::kEnd;
    out.index = next_++;
    if (frame_.empty() || frame_.cols % 2 != 0) return ReadStatus::kSkipped;
    const int w = frame_.cols / 2;
    out.left = frame_(cv::Rect(0, 0, w, frame_.rows)).clone();
    out.right = frame_(cv::Rect(w, 0, w, frame_.rows)).clone();
    return ReadStatus::kFrame;
  }
  std::string describe() const override { return name_ + " (side by side)"; }
  int frameCount() const override { return count_; }

 private:
  std::string name_;
  cv::VideoCapture cap_;
  cv::Mat frame_;
  int count_ = -1;
  int next_ = 0;
};

class CameraPairSource final : public StereoSource {
 public:
  CameraPairSource(int l, int r) : l_(l), r_(r), left_(l), right_(r) {
    if (!left_.isOpened()) throw Error("camera " + std::to_string(l) + ": cannot open");
    if (!right_.isOpened()) throw Error("camera " + std::to_string(r) + ": cannot open");
  }
  ReadStatus read(StereoFrame& out) override {
    // grab() both first so the two exposures are as close in time as the driver allows.
    const bool gl = left_.grab(), gr = right_.grab();
    out.index = next_++;
    problem_.clear();
    // A camera that stops delivering is the same as a bad frame until it happens too
    // often in a row; the caller decides when that is fatal.
    if (!gl || !gr) return skip(!gl, !gr, "delivered no frame");
    left_.retrieve(out.left);
    right_.retrieve(out.right);
    if (out.left.empty() || out.right.empty()) return skip(out.left.empty(), out.right.empty(), "delivered an empty frame");
    return ReadStatus::kFrame;
  }
  std::string describe() const override {
    return "cameras " + std::to_string(l_) + " and " + std::to_string(r_);
  }
  std::string problem() const override { return problem_; }

 private:
  ReadStatus skip(bool leftBad, bool rightBad, const std::string& what) {
    problem_ = leftBad && rightBad ? "cameras " + std::to_string(l_) + " and " + std::to_string(r_)
             : "camera " + std::to_string(leftBad ? l_ : r_) + (leftBad ? " (left)" : " (right)");
    problem_ += " " + what;
    return ReadStatus::kSkipped;
  }
  std::string problem_;
  int l_, r_;
  cv::VideoCapture left_, right_;
  int next_ = 0;
};

}  // namespace

std::unique_ptr<StereoSource> openSequenceDir(const std::string& dir) {
  return std::make_unique<SequenceDirSource>(dir);
}
std::unique_ptr<StereoSource> openVideoPair(const std::string& l, const std::string& r) {
  return std::make_unique<VideoPairSource>(l, r);
}
std::unique_ptr<StereoSource> openSideBySide(const std::string& v) {
  return std::make_unique<SideBySideSource>(v);
}
std::unique_ptr<StereoSource> openCameraPair(int l, int r) {
  return std::make_unique<CameraPairSource>(l, r);
}

namespace {

class ReadAheadSource final : public StereoSource {
 public:
  ReadAheadSource(std::unique_ptr<StereoSource> inner, int timeoutMs)
      : inner_(std::move(inner)), timeoutMs_(timeoutMs) {}
  ~ReadAheadSource() override {
    // The inner source outlives its last read; a read abandoned after a timeout keeps it
    // alive on its own thread instead (it may never return).
    if (pending_ && !abandoned_) pending_->done.wait();
  }
  ReadStatus read(StereoFrame& out) override {
    if (!pending_) start();
    std::shared_ptr<Pending> p = pending_;
    if (timeoutMs_ > 0 &&
        p->done.wait_for(std::chrono::milliseconds(timeoutMs_)) != std::future_status::ready) {
      abandoned_ = true;
      char waited[32];
      std::snprintf(waited, sizeof(waited), "%.1f s", timeoutMs_ / 1000.0);
      throw Error(inner_->describe() + ": no frame within " + waited +
                  " (a camera stopped delivering or was unplugged)");
    }
    p->done.get();  // rethrows the read's error
    out = std::move(p->frame);
    problem_ = inner_->problem();
    if (p->status != ReadStatus::kEnd) start();
    return p->status;
  }
  std::string describe() const override { return inner_->describe(); }
  int frameCount() const override { return inner_->frameCount(); }
  std::string problem() const override { return problem_; }

 private:
  struct Pending {
    ReadStatus status = ReadStatus::kEnd;
    StereoFrame frame;
    std::shared_future<void> done;
  };
  void start() {
    auto p = std::make_shared<Pending>();
    auto promise = std::make_shared<std::promise<void>>();
    p->done = promise->get_future().share();
    // A detached thread holding the source and the slot, so that a read that never returns
    // can be left behind.
    std::thread([source = inner_, p, promise] {
      try {
        p->status = source->read(p->frame);
        promise->set_value();
      } catch (...) {
        promise->set_exception(std::current_exception());
      }
    }).detach();
    pending_ = std::move(p);
  }
  std::shared_ptr<StereoSource> inner_;
  int timeoutMs_;
  std::shared_ptr<Pending> pending_;
  bool abandoned_ = false;
  std::string problem_;
};

}  // namespace

std::unique_ptr<StereoSource> readAhead(std::unique_ptr<StereoSource> inner, int timeoutMs) {
  return std::make_unique<ReadAheadSource>(std::move(inner), timeoutMs);
}

}  // namespace handtrack
