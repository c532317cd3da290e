// The MPI rating's exchange and wire format (mpi_wire.hpp).
#include "mpi_wire.hpp"

#include <algorithm>
#include <array>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "handtrack/common/errors.hpp"
#include "handtrack/rating/mpi_rating.hpp"

namespace handtrack::mpi_wire {

void* kept(const Link& link, const void* data, size_t bytes) {
  const auto* b = static_cast<const unsigned char*>(data);
  link.keep->emplace_back(b, b + bytes);
  return link.keep->back().data();
}

bool launchedByMpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"})
    if (std::getenv(v) != nullptr) return true;
  return false;
}

bool mpiRunning() {
  int up = 0, down = 0;
  MPI_Initialized(&up);
  MPI_Finalized(&down);
  return up && !down;
}

void check(int rc, const char* what) {
  if (rc == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(rc, text, &len);
  throw Error(std::string("MPI: ") + what + " failed: " + std::string(text, static_cast<size_t>(len)));
}

bool& ranksAbandoned() {
  static bool abandoned = false;
  return abandoned;
}

void finish(MPI_Request& r, const Link& link, const char* what) {
  if (!link.root) {
    check(MPI_Wait(&r, MPI_STATUS_IGNORE), what);
    return;
  }
  for (int done = 0;;) {
    check(MPI_Test(&r, &done, MPI_STATUS_IGNORE), what);
    if (done) return;
    if (Clock::now() > link.deadline) throw Silent{};
  }
}

void bcast(void* data, int count, MPI_Datatype type, const Link& link, const char* what) {
  int size = 0;
  MPI_Type_size(type, &size);
  void* buf = link.root ? kept(link, data, static_cast<size_t>(count) * static_cast<size_t>(size)) : data;
  MPI_Request r;
  check(MPI_Ibcast(buf, count, type, 0, MPI_COMM_WORLD, &r), what);
  finish(r, link, what);
}

std::string rankName(const RatingBackend& local) {
  char host[MPI_MAX_PROCESSOR_NAME] = {};
  int len = 0;
  MPI_Get_processor_name(host, &len);
  return std::string(host, static_cast<size_t>(len)) + ": " + local.name();
}

void sendName(const RatingBackend& local) {
  std::array<uint32_t, kNameChars / 4> mine{};
  const std::string n = rankName(local).substr(0, kNameChars - 1);
  std::memcpy(mine.data(), n.data(), n.size());
  check(MPI_Send(mine.data(), kNameChars / 4, MPI_UINT32_T, 0, kTagHello, MPI_COMM_WORLD), "sending this rank's name");
}

double bcastView(ViewCues& v, const Link& link) {
  const bool root = link.root;
  std::array<double, 16> d{v.view.fx, v.view.fy, v.view.cx, v.view.cy};
  for (int i = 0; i < 9; ++i) d[static_cast<size_t>(4 + i)] = v.view.R(i / 3, i % 3);
  for (int i = 0; i < 3; ++i) d[static_cast<size_t>(13 + i)] = v.view.t[i];
  std::array<int64_t, 5> n{v.view.width, v.view.height, v.skinPixels, v.maxIntensity, v.sequence};
  bcast(d.data(), 16, MPI_DOUBLE, link, "sending a view's projection");
  bcast(n.data(), 5, MPI_INT64_T, link, "sending a view's size");
  v.view.fx = d[0], v.view.fy = d[1], v.view.cx = d[2], v.view.cy = d[3];
  for (int i = 0; i < 9; ++i) v.view.R(i / 3, i % 3) = d[static_cast<size_t>(4 + i)];
  for (int i = 0; i < 3; ++i) v.view.t[i] = d[static_cast<size_t>(13 + i)];
  v.view.width = static_cast<int>(n[0]);
  v.view.height = static_cast<int>(n[1]);
  v.skinPixels = static_cast<int>(n[2]);
  v.maxIntensity = static_cast<int>(n[3]);
  v.sequence = n[4];
  const cv::Size size(v.view.width, v.view.height);
  if (v.skin.size() != size || !v.skin.isContinuous()) v.skin = cv::Mat1b(size);
  if (v.edge.size() != size || !v.edge.isContinuous()) v.edge = cv::Mat1b(size);
  const size_t area = static_cast<size_t>(size.area());
  // Skin as bits; the edge box x, y, w, h; whether there is depth, its box x, y, w, h.
  std::array<int64_t, 10> layout{1, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  if (root) {
    layout[0] = std::all_of(v.skin.data, v.skin.data + area, [](uchar c) { return c <= 1; }) ? 1 : 0;
    const cv::Rect box = cv::boundingRect(v.edge);
    layout[1] = box.x, layout[2] = box.y, layout[3] = box.width, layout[4] = box.height;
    if (!v.depth.empty()) {
      const cv::Rect at = cv::boundingRect(cv::Mat1b(v.depth == v.depth));  // NaN is unequal
      layout[5] = 1, layout[6] = at.x, layout[7] = at.y, layout[8] = at.width, layout[9] = at.height;
    }
  }
  bcast(layout.data(), 10, MPI_INT64_T, link, "sending a view's layout");
  double bytes = 0;
  if (layout[0]) {
    std::vector<uchar> bits((area + 7) / 8, 0);
    if (root)
      for (size_t i = 0; i < area; ++i) bits[i / 8] = static_cast<uchar>(bits[i / 8] | (v.skin.data[i] << (i % 8)));
    bcast(bits.data(), static_cast<int>(bits.size()), MPI_BYTE, link, "sending a view's skin mask");
    if (!root)
      for (size_t i = 0; i < area; ++i) v.skin.data[i] = static_cast<uchar>(bits[i / 8] >> (i % 8) & 1);
    bytes += static_cast<double>(bits.size());
  } else {
    bcast(v.skin.data, static_cast<int>(area), MPI_BYTE, link, "sending a view's skin mask");
    bytes += static_cast<double>(area);
  }
  const cv::Rect box(static_cast<int>(layout[1]), static_cast<int>(layout[2]), static_cast<int>(layout[3]),
                     static_cast<int>(layout[4]));
  if (!root) v.edge.setTo(0);
  if (box.area() > 0) {
    cv::Mat1b inside = root ? cv::Mat1b(v.edge(box).clone()) : cv::Mat1b(box.size());
    bcast(inside.data, box.area(), MPI_BYTE, link, "sending a view's edge image");
    if (!root) inside.copyTo(v.edge(box));
    bytes += box.area();
  }
  if (!layout[5]) {
    v.depth.release();
    return bytes;
  }
  if (!root) v.depth.create(size), v.depth.setTo(std::numeric_limits<float>::quiet_NaN());
  const cv::Rect at(static_cast<int>(layout[6]), static_cast<int>(layout[7]), static_cast<int>(layout[8]),
                    static_cast<int>(layout[9]));
  if (at.area() > 0) {
    cv::Mat1f inside = root ? cv::Mat1f(v.depth(at).clone()) : cv::Mat1f(at.size());
    bcast(inside.data, at.area(), MPI_FLOAT, link, "sending a view's depth");
    if (!root) inside.copyTo(v.depth(at));
    bytes += 4.0 * at.area();
  }
  return bytes;
}

std::vector<int> splitBySpeed(size_t n, const std::vector<double>& speed) {
  const size_t ranks = speed.size();
  const bool known = std::all_of(speed.begin(), speed.end(), [](double s) { return s > 0; });
  std::vector<double> w(ranks, 1.0);
  if (known) {
    double sum = 0;
    for (double s : speed) sum += s;
    for (size_t r = 0; r < ranks; ++r) w[r] = std::max(speed[r] / sum, kMinShare);
  }
  double total = 0;
  for (double x : w) total += x;
  std::vector<int> counts(ranks);
  double before = 0;
  for (size_t r = 0; r < ranks; ++r) {
    const auto first = static_cast<size_t>(std::llround(static_cast<double>(n) * before / total));
    before += w[r];
    const size_t last = r + 1 == ranks ? n : static_cast<size_t>(std::llround(static_cast<double>(n) * before / total));
    counts[r] = static_cast<int>(last - first);
  }
  return counts;
}

std::vector<uint32_t> packRatings(const std::vector<ParticleRating>& r, size_t views) {
  const size_t w = kSumWords * views + kRatingWordsFixed;
  std::vector<uint32_t> out(r.size() * w);
  for (size_t i = 0; i < r.size(); ++i) {
    uint32_t* o = out.data() + i * w;
    for (size_t v = 0; v < views; ++v) {
      const CueSums& s = r[i].views[v];
      uint32_t* q = o + kSumWords * v;
      q[0] = s.areaPixels, q[1] = s.skinHits, q[2] = s.edgePixels, q[3] = s.edgeEnergy;
      q[4] = s.depthPixels, q[5] = s.depthResidual;
    }
    const float f[kRatingWordsFixed] = {r[i].collision, r[i].area, r[i].edge, r[i].depth, r[i].mix, r[i].pi};
    std::memcpy(o + kSumWords * views, f, sizeof f);
  }
  return out;
}

void unpackRatings(const uint32_t* in, size_t count, size_t views, ParticleRating* out) {
  const size_t w = kSumWords * views + kRatingWordsFixed;
  for (size_t i = 0; i < count; ++i) {
    const uint32_t* o = in + i * w;
    ParticleRating& r = out[i];
    r.views.resize(views);
    for (size_t v = 0; v < views; ++v) {
      const uint32_t* q = o + kSumWords * v;
      r.views[v] = {q[0], q[1], q[2], q[3], q[4], q[5]};
    }
    float f[kRatingWordsFixed];
    std::memcpy(f, o + kSumWords * views, sizeof f);
    r.collision = f[0], r.area = f[1], r.edge = f[2], r.depth = f[3], r.mix = f[4], r.pi = f[5];
  }
}

std::vector<double> packStates(const std::vector<HandState>& p) {
  std::vector<double> out(p.size() * kStateDim);
  for (size_t i = 0; i < p.size(); ++i)
    for (int d = 0; d < kStateDim; ++d) out[i * kStateDim + static_cast<size_t>(d)] = p[i][d];
  return out;
}

std::vector<int> offsets(const std::vector<int>& counts, int scale) {
  std::vector<int> o(counts.size());
  int at = 0;
  for (size_t r = 0; r < counts.size(); ++r) {
    o[r] = at * scale;
    at += counts[r];
  }
  return o;
}

std::vector<int> scaled(std::vector<int> counts, int scale) {
  for (int& c : counts) c *= scale;
  return counts;
}

void rateWorkerShare(RatingBackend& local, const std::vector<const ViewCues*>& views, const std::vector<int>& counts,
                     bool hasSizes) {
  const Link link;
  const int mine = counts[static_cast<size_t>(mpiRank())];
  std::vector<double> recv(static_cast<size_t>(mine) * kStateDim);
  MPI_Request r;
  check(MPI_Iscatterv(nullptr, nullptr, nullptr, MPI_DOUBLE, recv.data(), mine * kStateDim, MPI_DOUBLE, 0,
                      MPI_COMM_WORLD, &r),
        "receiving the particles");
  finish(r, link, "receiving the particles");
  std::vector<HandState> part(static_cast<size_t>(mine));
  for (size_t i = 0; i < part.size(); ++i)
    for (int d = 0; d < kStateDim; ++d) part[i][d] = recv[i * kStateDim + static_cast<size_t>(d)];
  std::vector<double> sizes;
  if (hasSizes) {
    sizes.assign(static_cast<size_t>(mine), 1.0);
    check(MPI_Iscatterv(nullptr, nullptr, nullptr, MPI_DOUBLE, sizes.data(), mine, MPI_DOUBLE, 0, MPI_COMM_WORLD, &r),
          "receiving the particles' sizes");
    finish(r, link, "receiving the particles' sizes");
  }
  std::vector<ParticleRating> rated;
  const auto t0 = Clock::now();
  local.rate(part, views, rated, sizes);
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  // The answer: the ms as two words, then the ratings.
  const std::vector<uint32_t> packed = packRatings(rated, views.size());
  uint32_t msWords[2];
  std::memcpy(msWords, &ms, sizeof ms);
  std::vector<uint32_t> answer = {msWords[0], msWords[1]};
  answer.insert(answer.end(), packed.begin(), packed.end());
  check(MPI_Send(answer.data(), static_cast<int>(answer.size()), MPI_UINT32_T, 0, kTagRatings, MPI_COMM_WORLD),
        "sending the ratings");
}

}  // namespace handtrack::mpi_wire
