#include "handtrack/mpi_rating.hpp"

#include <mpi.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdlib>
#include <cstring>

#include <opencv2/imgproc.hpp>

#include "handtrack/errors.hpp"

namespace handtrack {

namespace {

enum Command : int64_t { kStop = 0, kRate = 1, kHello = 2 };
constexpr int kSlots = 4;          // cue images the workers keep (two views, two sizes)
constexpr int kNameChars = 160;    // "host: backend" of a rank
constexpr int kRatingWordsFixed = 5;  // collision, area, edge, mix, pi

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

void bcast(void* data, int count, MPI_Datatype type, const char* what) {
  check(MPI_Bcast(data, count, type, 0, MPI_COMM_WORLD), what);
}

std::string rankName(const RatingBackend& local) {
  char host[MPI_MAX_PROCESSOR_NAME] = {};
  int len = 0;
  MPI_Get_processor_name(host, &len);
  return std::string(host, static_cast<size_t>(len)) + ": " + local.name();
}

// Every rank's name, gathered on rank 0 (collective: rank 0 after kHello, the others on it).
std::vector<std::string> gatherNames(const RatingBackend& local) {
  std::array<char, kNameChars> mine{};
  const std::string n = rankName(local).substr(0, kNameChars - 1);
  std::memcpy(mine.data(), n.data(), n.size());
  std::vector<char> all(static_cast<size_t>(kNameChars * mpiSize()));
  check(MPI_Gather(mine.data(), kNameChars, MPI_CHAR, all.data(), kNameChars, MPI_CHAR, 0, MPI_COMM_WORLD),
        "gathering the ranks' names");
  std::vector<std::string> out;
  for (int r = 0; r < mpiSize(); ++r) out.emplace_back(all.data() + static_cast<size_t>(r) * kNameChars);
  return out;
}

// A view's images and projection, as broadcast: 16 doubles, 4 ints, the sequence, then the
// skin mask as bits (a byte a pixel should it hold other values than 0 and 1) and the edge
// image within the box of its non-zero pixels. Returns the images' bytes.
double bcastView(ViewCues& v) {
  const bool root = mpiRank() == 0;
  std::array<double, 16> d{v.view.fx, v.view.fy, v.view.cx, v.view.cy};
  for (int i = 0; i < 9; ++i) d[static_cast<size_t>(4 + i)] = v.view.R(i / 3, i % 3);
  for (int i = 0; i < 3; ++i) d[static_cast<size_t>(13 + i)] = v.view.t[i];
  std::array<int64_t, 5> n{v.view.width, v.view.height, v.skinPixels, v.maxIntensity, v.sequence};
  bcast(d.data(), 16, MPI_DOUBLE, "sending a view's projection");
  bcast(n.data(), 5, MPI_INT64_T, "sending a view's size");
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
  std::array<int64_t, 5> layout{1, 0, 0, 0, 0};  // skin as bits; the edge box x, y, w, h
  if (root) {
    layout[0] = std::all_of(v.skin.data, v.skin.data + area, [](uchar c) { return c <= 1; }) ? 1 : 0;
    const cv::Rect box = cv::boundingRect(v.edge);
    layout[1] = box.x, layout[2] = box.y, layout[3] = box.width, layout[4] = box.height;
  }
  bcast(layout.data(), 5, MPI_INT64_T, "sending a view's layout");
  double bytes = 0;
  if (layout[0]) {
    std::vector<uchar> bits((area + 7) / 8, 0);
    if (root)
      for (size_t i = 0; i < area; ++i) bits[i / 8] = static_cast<uchar>(bits[i / 8] | (v.skin.data[i] << (i % 8)));
    bcast(bits.data(), static_cast<int>(bits.size()), MPI_BYTE, "sending a view's skin mask");
    if (!root)
      for (size_t i = 0; i < area; ++i) v.skin.data[i] = static_cast<uchar>(bits[i / 8] >> (i % 8) & 1);
    bytes += static_cast<double>(bits.size());
  } else {
    bcast(v.skin.data, static_cast<int>(area), MPI_BYTE, "sending a view's skin mask");
    bytes += static_cast<double>(area);
  }
  const cv::Rect box(static_cast<int>(layout[1]), static_cast<int>(layout[2]), static_cast<int>(layout[3]),
                     static_cast<int>(layout[4]));
  if (!root) v.edge.setTo(0);
  if (box.area() > 0) {
    cv::Mat1b inside = root ? cv::Mat1b(v.edge(box).clone()) : cv::Mat1b(box.size());
    bcast(inside.data, box.area(), MPI_BYTE, "sending a view's edge image");
    if (!root) inside.copyTo(v.edge(box));
    bytes += box.area();
  }
  return bytes;
}

// How many of n particles each rank rates: in proportion to its measured speed (particles
// a ms; 0 where not measured yet, and then all alike), at least kMinShare of them each, so
// that every rank goes on being measured.
constexpr double kMinShare = 0.02;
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
  const size_t w = 4 * views + kRatingWordsFixed;
  std::vector<uint32_t> out(r.size() * w);
  for (size_t i = 0; i < r.size(); ++i) {
    uint32_t* o = out.data() + i * w;
    for (size_t v = 0; v < views; ++v) {
      const CueSums& s = r[i].views[v];
      o[4 * v] = s.areaPixels, o[4 * v + 1] = s.skinHits, o[4 * v + 2] = s.edgePixels, o[4 * v + 3] = s.edgeEnergy;
    }
    const float f[kRatingWordsFixed] = {r[i].collision, r[i].area, r[i].edge, r[i].mix, r[i].pi};
    std::memcpy(o + 4 * views, f, sizeof f);
  }
  return out;
}

void unpackRatings(const uint32_t* in, size_t count, size_t views, ParticleRating* out) {
  const size_t w = 4 * views + kRatingWordsFixed;
  for (size_t i = 0; i < count; ++i) {
    const uint32_t* o = in + i * w;
    ParticleRating& r = out[i];
    r.views.resize(views);
    for (size_t v = 0; v < views; ++v) r.views[v] = {o[4 * v], o[4 * v + 1], o[4 * v + 2], o[4 * v + 3]};
    float f[kRatingWordsFixed];
    std::memcpy(f, o + 4 * views, sizeof f);
    r.collision = f[0], r.area = f[1], r.edge = f[2], r.mix = f[3], r.pi = f[4];
  }
}

// The rating of one call, every rank's part of it (collective). On rank 0 `particles`,
// `sizes` and `out` are the whole set; elsewhere they are filled here.
// msByRank (rank 0): each rank's time in its local backend.
void rateShare(RatingBackend& local, const std::vector<const ViewCues*>& views, const std::vector<int>& counts,
               bool hasSizes, const std::vector<HandState>* all, const std::vector<double>* allSizes,
               std::vector<ParticleRating>* allOut, std::vector<double>* msByRank) {
  const int ranks = mpiSize(), me = mpiRank();
  std::vector<int> displs(static_cast<size_t>(ranks));
  size_t n = 0;
  for (int r = 0; r < ranks; ++r) {
    displs[static_cast<size_t>(r)] = static_cast<int>(n);
    n += static_cast<size_t>(counts[static_cast<size_t>(r)]);
  }
  const int mine = counts[static_cast<size_t>(me)];
  // States as plain doubles, kStateDim a particle.
  std::vector<double> send(me == 0 ? n * kStateDim : 0), recv(static_cast<size_t>(mine) * kStateDim);
  if (me == 0) {
    for (size_t i = 0; i < n; ++i)
      for (int d = 0; d < kStateDim; ++d) send[i * kStateDim + static_cast<size_t>(d)] = (*all)[i][d];
  }
  std::vector<int> dc(counts), dd(displs);
  for (size_t r = 0; r < dc.size(); ++r) {
    dc[r] *= kStateDim;
    dd[r] *= kStateDim;
  }
  check(MPI_Scatterv(send.data(), dc.data(), dd.data(), MPI_DOUBLE, recv.data(), mine * kStateDim, MPI_DOUBLE, 0,
                     MPI_COMM_WORLD),
        "sending the particles");
  std::vector<HandState> part(static_cast<size_t>(mine));
  for (size_t i = 0; i < part.size(); ++i)
    for (int d = 0; d < kStateDim; ++d) part[i][d] = recv[i * kStateDim + static_cast<size_t>(d)];
  std::vector<double> sizes;
  if (hasSizes) {
    sizes.assign(static_cast<size_t>(mine), 1.0);
    check(MPI_Scatterv(me == 0 ? allSizes->data() : nullptr, counts.data(), displs.data(), MPI_DOUBLE,
                       sizes.data(), mine, MPI_DOUBLE, 0, MPI_COMM_WORLD),
          "sending the particles' sizes");
  }
  std::vector<ParticleRating> rated;
  const auto t0 = std::chrono::steady_clock::now();
  local.rate(part, views, rated, sizes);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::vector<double> times(me == 0 ? static_cast<size_t>(ranks) : 0);
  check(MPI_Gather(&ms, 1, MPI_DOUBLE, times.data(), 1, MPI_DOUBLE, 0, MPI_COMM_WORLD), "gathering the rating times");
  if (me == 0 && msByRank) *msByRank = times;
  const std::vector<uint32_t> packed = packRatings(rated, views.size());
  const int w = static_cast<int>(4 * views.size() + kRatingWordsFixed);
  std::vector<uint32_t> gathered(me == 0 ? n * static_cast<size_t>(w) : 0);
  for (size_t r = 0; r < dc.size(); ++r) {
    dc[r] = counts[r] * w;
    dd[r] = displs[r] * w;
  }
  check(MPI_Gatherv(packed.data(), mine * w, MPI_UINT32_T, gathered.data(), dc.data(), dd.data(), MPI_UINT32_T,
                    0, MPI_COMM_WORLD),
        "gathering the ratings");
  if (me == 0) {
    allOut->resize(n);
    unpackRatings(gathered.data(), n, views.size(), allOut->data());
  }
}

}  // namespace

MpiEnvironment::MpiEnvironment(int& argc, char**& argv) {
  if (!launchedByMpi()) return;
  int provided = 0;
  // Only the tracking thread calls MPI.
  check(MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided), "initialisation");
}

MpiEnvironment::~MpiEnvironment() {
  if (mpiRunning()) MPI_Finalize();
}

int mpiRank() {
  if (!mpiRunning()) return 0;
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}

int mpiSize() {
  if (!mpiRunning()) return 1;
  int n = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}

MpiRatingBackend::MpiRatingBackend(std::unique_ptr<RatingBackend> local)
    : local_(std::move(local)), sent_(kSlots), speed_(static_cast<size_t>(mpiSize()), 0.0) {
  std::array<int64_t, 4> h{kHello, 0, 0, 0};
  bcast(h.data(), 4, MPI_INT64_T, "greeting the ranks");
  ranks_ = gatherNames(*local_);
}

MpiRatingBackend::~MpiRatingBackend() = default;

std::string MpiRatingBackend::name() const {
  std::string s = "mpi: " + std::to_string(ranks_.size()) + " ranks (";
  const std::vector<int> permille = splitBySpeed(1000, speed_);
  for (size_t r = 0; r < ranks_.size(); ++r) {
    char pct[32];
    std::snprintf(pct, sizeof pct, ", %.1f %%", permille[r] / 10.0);
    s += (r ? "; " : "") + std::string("rank ") + std::to_string(r) + " " + ranks_[r] + pct;
  }
  char tail[160];
  std::snprintf(tail, sizeof tail, "); %d ratings, %.2f ms and %.0f kB of communication a rating",
                ratings_, ratings_ ? commMs_ / ratings_ : 0.0, ratings_ ? bytes_ / ratings_ / 1000.0 : 0.0);
  return s + tail;
}

void MpiRatingBackend::rate(const std::vector<HandState>& particles, const std::vector<const ViewCues*>& views,
                            std::vector<ParticleRating>& out, const std::vector<double>& sizes) {
  checkSizes(sizes, particles.size());
  if (views.size() > 2) throw Error("MPI rating: at most two views a rating");
  const auto t0 = std::chrono::steady_clock::now();
  // Which worker slot holds each view; views not held yet are sent.
  std::array<int64_t, 4> slot{-1, -1, 0, 0};  // slot of view 0, 1; new flags
  std::array<bool, kSlots> used{};
  for (size_t v = 0; v < views.size(); ++v)
    for (int k = 0; k < kSlots; ++k)
      if (sent_[static_cast<size_t>(k)].data == views[v]->skin.data && views[v]->sequence >= 0 &&
          sent_[static_cast<size_t>(k)].sequence == views[v]->sequence && !used[static_cast<size_t>(k)]) {
        slot[v] = k;
        used[static_cast<size_t>(k)] = true;
        break;
      }
  for (size_t v = 0; v < views.size(); ++v) {
    if (slot[v] >= 0) continue;
    for (int k = 0; k < kSlots && slot[v] < 0; ++k) {
      const int s = (nextSlot_ + k) % kSlots;
      if (!used[static_cast<size_t>(s)]) slot[v] = s;
    }
    nextSlot_ = (static_cast<int>(slot[v]) + 1) % kSlots;
    used[static_cast<size_t>(slot[v])] = true;
    slot[2 + v] = 1;
    sent_[static_cast<size_t>(slot[v])] = {views[v]->skin.data, views[v]->sequence};
  }
  const std::vector<int> counts = splitBySpeed(particles.size(), speed_);
  std::array<int64_t, 4> h{kRate, static_cast<int64_t>(particles.size()), static_cast<int64_t>(views.size()),
                           sizes.empty() ? 0 : 1};
  bcast(h.data(), 4, MPI_INT64_T, "asking for a rating");
  bcast(slot.data(), 4, MPI_INT64_T, "naming the views");
  for (size_t v = 0; v < views.size(); ++v)
    if (slot[2 + v]) {
      ViewCues copy = *views[v];
      if (!copy.skin.isContinuous()) copy.skin = copy.skin.clone();
      if (!copy.edge.isContinuous()) copy.edge = copy.edge.clone();
      bytes_ += bcastView(copy) * (mpiSize() - 1);
    }
  const double setupMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const auto t1 = std::chrono::steady_clock::now();
  std::vector<int64_t> counts64(counts.begin(), counts.end());
  bcast(counts64.data(), static_cast<int>(counts64.size()), MPI_INT64_T, "sending the shares");
  std::vector<double> ms;
  rateShare(*local_, views, counts, !sizes.empty(), &particles, &sizes, &out, &ms);
  const double shareMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
  // Beyond rank 0's own part: sending, receiving and waiting for the slowest rank.
  commMs_ += setupMs + shareMs - ms[0];
  // Each rank's speed, smoothed over the ratings, sets its next share.
  for (size_t r = 0; r < speed_.size(); ++r)
    if (counts[r] > 0 && ms[r] > 0) {
      const double s = counts[r] / ms[r];
      speed_[r] = speed_[r] > 0 ? 0.8 * speed_[r] + 0.2 * s : s;
    }
  const double n = static_cast<double>(particles.size());
  bytes_ += n * (kStateDim * 8.0 + (sizes.empty() ? 0 : 8.0) + 4.0 * (4 * views.size() + kRatingWordsFixed)) *
            (mpiSize() - 1) / mpiSize();
  ++ratings_;
}

void serveRatings(RatingBackend& local) {
  std::vector<ViewCues> slots(kSlots);
  for (;;) {
    std::array<int64_t, 4> h{};
    bcast(h.data(), 4, MPI_INT64_T, "waiting for rank 0");
    if (h[0] == kStop) return;
    if (h[0] == kHello) {
      gatherNames(local);
      continue;
    }
    std::array<int64_t, 4> slot{};
    bcast(slot.data(), 4, MPI_INT64_T, "receiving the views' names");
    const size_t nViews = static_cast<size_t>(h[2]);
    for (size_t v = 0; v < nViews; ++v)
      if (slot[2 + v]) bcastView(slots[static_cast<size_t>(slot[v])]);
    std::vector<const ViewCues*> views;
    for (size_t v = 0; v < nViews; ++v) views.push_back(&slots[static_cast<size_t>(slot[v])]);
    std::vector<int64_t> counts64(static_cast<size_t>(mpiSize()));
    bcast(counts64.data(), static_cast<int>(counts64.size()), MPI_INT64_T, "receiving the shares");
    const std::vector<int> counts(counts64.begin(), counts64.end());
    rateShare(local, views, counts, h[3] != 0, nullptr, nullptr, nullptr, nullptr);
  }
}

void stopRatingRanks() {
  if (mpiSize() <= 1 || mpiRank() != 0) return;
  std::array<int64_t, 4> h{kStop, 0, 0, 0};
  MPI_Bcast(h.data(), 4, MPI_INT64_T, 0, MPI_COMM_WORLD);
}

}  // namespace handtrack
