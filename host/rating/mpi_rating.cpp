#include "handtrack/rating/mpi_rating.hpp"

#include <mpi.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "handtrack/common/errors.hpp"
#include "mpi_wire.hpp"

namespace handtrack {

using namespace mpi_wire;

namespace {
constexpr int kSlots = 4;  // cue images the workers keep (two views, two sizes)
}  // namespace

MpiEnvironment::MpiEnvironment(int& argc, char**& argv) {
  if (!launchedByMpi()) return;
  int provided = 0;
  // Only the tracking thread calls MPI.
  check(MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided), "initialisation");
}

MpiEnvironment::~MpiEnvironment() { finish(1); }

int MpiEnvironment::finish(int code) {
  if (!mpiRunning()) return code;
  // A rank given up on would hold MPI_Finalize for good; everything is written by now, and
  // the exit status is what the program's own would have been.
  if (ranksAbandoned()) MPI_Abort(MPI_COMM_WORLD, code);
  MPI_Finalize();
  return code;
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

int mpiLocalRank() {
  if (!mpiRunning()) return 0;
  MPI_Comm node;
  check(MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &node),
        "finding the ranks of this machine");
  int r = 0;
  MPI_Comm_rank(node, &r);
  MPI_Comm_free(&node);
  return r;
}

// Rank 0's receive of every worker's answer, kept (with everything sent in the same
// exchange) for as long as MPI may write into it: for good, once the worker is given up on.
struct MpiRatingBackend::Exchange {
  std::vector<std::vector<unsigned char>> keep;
  std::vector<std::vector<uint32_t>> answers;
  std::vector<MPI_Request> requests;  // one a worker (index 0: rank 0, unused)
  std::vector<int> counts, displs, stateCounts, stateDispls;
};

namespace {

using Exchange = MpiRatingBackend::Exchange;

void postAnswers(Exchange& x, const std::vector<size_t>& words, int tag) {
  const size_t ranks = words.size();
  x.answers.resize(ranks);
  x.requests.assign(ranks, MPI_REQUEST_NULL);
  for (size_t r = 1; r < ranks; ++r) {
    x.answers[r].assign(words[r], 0);
    check(MPI_Irecv(x.answers[r].data(), static_cast<int>(words[r]), MPI_UINT32_T, static_cast<int>(r), tag,
                    MPI_COMM_WORLD, &x.requests[r]),
          "waiting for a rank's answer");
  }
}

// Waits for every answer until the deadline; then throws Silent (those not in are the
// ranks that did not answer: their requests are not MPI_REQUEST_NULL).
void awaitAnswers(Exchange& x, Clock::time_point deadline) {
  for (;;) {
    bool all = true;
    for (MPI_Request& r : x.requests) {
      if (r == MPI_REQUEST_NULL) continue;
      int done = 0;
      check(MPI_Test(&r, &done, MPI_STATUS_IGNORE), "waiting for a rank's answer");
      all = all && done;
    }
    if (all) return;
    if (Clock::now() > deadline) throw Silent{};
  }
}

std::string silentRanks(const Exchange& x, const std::vector<std::string>& names) {
  std::string s;
  for (size_t r = 1; r < x.requests.size(); ++r)
    if (x.requests[r] != MPI_REQUEST_NULL)
      s += (s.empty() ? "" : ", ") + std::string("rank ") + std::to_string(r) +
           (r < names.size() && !names[r].empty() ? " (" + names[r] + ")" : "");
  return s;
}

Clock::time_point after(double seconds) {
  return Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

}  // namespace

MpiRatingBackend::MpiRatingBackend(std::unique_ptr<RatingBackend> local, double timeoutS)
    : local_(std::move(local)),
      sent_(kSlots),
      speed_(static_cast<size_t>(mpiSize()), 0.0),
      timeoutS_(timeoutS) {
  ranks_.assign(static_cast<size_t>(mpiSize()), "");
  ranks_[0] = rankName(*local_);
  auto x = std::make_unique<Exchange>();
  postAnswers(*x, std::vector<size_t>(ranks_.size(), kNameChars / 4), kTagHello);
  // The workers built their backends meanwhile; a cold kernel cache can take a minute.
  const double waitS = std::max(timeoutS_, 60.0);
  const Link link{true, after(waitS), &x->keep};
  try {
    std::array<int64_t, 4> h{kHello, 0, 0, 0};
    bcast(h.data(), 4, MPI_INT64_T, link, "greeting the ranks");
    awaitAnswers(*x, link.deadline);
  } catch (const Silent&) {
    giveUp(std::move(x), "did not answer the greeting", waitS);
    return;
  } catch (...) {
    keepAfterError(std::move(x));
    throw;
  }
  for (size_t r = 1; r < ranks_.size(); ++r) {
    const char* c = reinterpret_cast<const char*>(x->answers[r].data());
    ranks_[r] = std::string(c, strnlen(c, kNameChars));
  }
}

MpiRatingBackend::~MpiRatingBackend() {
  // MPI may still write into what was given up on, until MPI_Abort ends the process.
  for (auto& x : abandoned_) static_cast<void>(x.release());
}

void MpiRatingBackend::keepAfterError(std::unique_ptr<Exchange> x) {
  // Requests of this exchange may still be pending: its buffers must outlive them, and
  // MPI_Finalize would wait for them, so the end is MPI_Abort.
  abandoned_.push_back(std::move(x));
  ranksAbandoned() = true;
}

void MpiRatingBackend::giveUp(std::unique_ptr<Exchange> x, const char* what, double waitedS) {
  const std::string who = silentRanks(*x, ranks_);
  char waited[32];
  std::snprintf(waited, sizeof waited, "%.3g s", waitedS);
  abandonedNote_ = who + " " + what + " within " + waited + (ratings_ > 0 ? " at rating " + std::to_string(ratings_ + 1) : "");
  std::fprintf(stderr,
               "\nhandtrack: warning: MPI %s; rating on rank 0 alone from now on (the estimates do not depend on "
               "the split; the run ends with MPI_Abort, which ends the other ranks)\n",
               abandonedNote_.c_str());
  abandoned_.push_back(std::move(x));
  ranksAbandoned() = true;
}

std::string MpiRatingBackend::name() const {
  if (!abandonedNote_.empty()) return "mpi: rank 0 alone (" + abandonedNote_ + "), " + local_->name();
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

void MpiRatingBackend::setModel(const HandModel& model) {
  local_->setModel(model);
  if (mpiSize() > 1 && !ranksAbandoned()) pendingModel_ = model.toYaml();
}

void MpiRatingBackend::rate(const std::vector<HandState>& particles, const std::vector<const ViewCues*>& views,
                            std::vector<ParticleRating>& out, const std::vector<double>& sizes) {
  checkSizes(sizes, particles.size());
  if (views.size() > 2) throw Error("MPI rating: at most two views a rating");
  if (ranksAbandoned()) {
    local_->rate(particles, views, out, sizes);
    return;
  }
  const auto t0 = Clock::now();
  auto x = std::make_unique<Exchange>();
  const Link link{true, after(timeoutS_), &x->keep};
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
  }
  x->counts = splitBySpeed(particles.size(), speed_);
  const size_t w = kSumWords * views.size() + kRatingWordsFixed;
  std::vector<size_t> answerWords;
  for (int c : x->counts) answerWords.push_back(2 + static_cast<size_t>(c) * w);
  postAnswers(*x, answerWords, kTagRatings);
  double ms0 = 0;
  const char* stage = "did not take the request";
  try {
    if (!pendingModel_.empty()) {
      // A hand model set since the last rating (the tracker's shape fit) goes first, as YAML.
      std::array<int64_t, 4> m{kModel, static_cast<int64_t>(pendingModel_.size()), 0, 0};
      bcast(m.data(), 4, MPI_INT64_T, link, "sending the hand model");
      bcast(pendingModel_.data(), static_cast<int>(pendingModel_.size()), MPI_CHAR, link, "sending the hand model");
      bytes_ += static_cast<double>(pendingModel_.size()) * (mpiSize() - 1);
      pendingModel_.clear();
    }
    std::array<int64_t, 4> h{kRate, static_cast<int64_t>(particles.size()), static_cast<int64_t>(views.size()),
                             sizes.empty() ? 0 : 1};
    bcast(h.data(), 4, MPI_INT64_T, link, "asking for a rating");
    bcast(slot.data(), 4, MPI_INT64_T, link, "naming the views");
    for (size_t v = 0; v < views.size(); ++v)
      if (slot[2 + v]) {
        ViewCues copy = *views[v];
        if (!copy.skin.isContinuous()) copy.skin = copy.skin.clone();
        if (!copy.edge.isContinuous()) copy.edge = copy.edge.clone();
        bytes_ += bcastView(copy, link) * (mpiSize() - 1);
        // Held by the workers once sent (a view given up on half-way is sent again).
        sent_[static_cast<size_t>(slot[v])] = {views[v]->skin.data, views[v]->sequence};
      }
    std::vector<int64_t> counts64(x->counts.begin(), x->counts.end());
    bcast(counts64.data(), static_cast<int>(counts64.size()), MPI_INT64_T, link, "sending the shares");
    // Rank 0 keeps its own share (MPI_IN_PLACE) and rates it while the others rate theirs.
    x->stateCounts = scaled(x->counts, kStateDim);
    x->stateDispls = offsets(x->counts, kStateDim);
    x->displs = offsets(x->counts, 1);
    const std::vector<double> states = packStates(particles);
    void* stateBuf = kept(link, states.data(), states.size() * sizeof(double));
    MPI_Request r;
    check(MPI_Iscatterv(stateBuf, x->stateCounts.data(), x->stateDispls.data(), MPI_DOUBLE, MPI_IN_PLACE, 0,
                        MPI_DOUBLE, 0, MPI_COMM_WORLD, &r),
          "sending the particles");
    finish(r, link, "sending the particles");
    if (!sizes.empty()) {
      void* sizeBuf = kept(link, sizes.data(), sizes.size() * sizeof(double));
      check(MPI_Iscatterv(sizeBuf, x->counts.data(), x->displs.data(), MPI_DOUBLE, MPI_IN_PLACE, 0, MPI_DOUBLE, 0,
                          MPI_COMM_WORLD, &r),
            "sending the particles' sizes");
      finish(r, link, "sending the particles' sizes");
    }
    const size_t mine = static_cast<size_t>(x->counts[0]);
    const std::vector<HandState> part(particles.begin(), particles.begin() + static_cast<std::ptrdiff_t>(mine));
    const std::vector<double> partSizes =
        sizes.empty() ? std::vector<double>{} : std::vector<double>(sizes.begin(), sizes.begin() + static_cast<std::ptrdiff_t>(mine));
    std::vector<ParticleRating> rated;
    const auto tr = Clock::now();
    local_->rate(part, views, rated, partSizes);
    ms0 = std::chrono::duration<double, std::milli>(Clock::now() - tr).count();
    // The wait for the answers starts now: rank 0 made no MPI progress while it rated.
    stage = "did not answer";
    awaitAnswers(*x, after(timeoutS_));
    out.resize(particles.size());
    std::copy(rated.begin(), rated.end(), out.begin());
  } catch (const Silent&) {
    giveUp(std::move(x), stage, timeoutS_);
    local_->rate(particles, views, out, sizes);
    return;
  } catch (...) {
    keepAfterError(std::move(x));
    throw;
  }
  for (size_t r = 1; r < x->answers.size(); ++r)
    unpackRatings(x->answers[r].data() + 2, static_cast<size_t>(x->counts[r]), views.size(),
                  out.data() + x->displs[r]);
  // Beyond rank 0's own part: sending, receiving and waiting for the slowest rank.
  commMs_ += std::chrono::duration<double, std::milli>(Clock::now() - t0).count() - ms0;
  // Each rank's speed, smoothed over the ratings, sets its next share.
  for (size_t r = 0; r < speed_.size(); ++r) {
    double ms = ms0;
    if (r > 0) std::memcpy(&ms, x->answers[r].data(), sizeof ms);
    if (x->counts[r] > 0 && ms > 0) {
      const double s = x->counts[r] / ms;
      speed_[r] = speed_[r] > 0 ? 0.8 * speed_[r] + 0.2 * s : s;
    }
  }
  const double n = static_cast<double>(particles.size());
  bytes_ += n * (kStateDim * 8.0 + (sizes.empty() ? 0 : 8.0) + 4.0 * w) * (mpiSize() - 1) / mpiSize();
  ++ratings_;
}

void serveRatings(RatingBackend& local) {
  const Link link;
  std::vector<ViewCues> slots(kSlots);
  for (;;) {
    std::array<int64_t, 4> h{};
    bcast(h.data(), 4, MPI_INT64_T, link, "waiting for rank 0");
    if (h[0] == kStop) {
      // Said back, so that rank 0 knows every rank will reach MPI_Finalize.
      uint32_t done = 1;
      check(MPI_Send(&done, 1, MPI_UINT32_T, 0, kTagStopped, MPI_COMM_WORLD), "saying this rank stopped");
      return;
    }
    if (h[0] == kHello) {
      sendName(local);
      continue;
    }
    if (h[0] == kModel) {
      std::string text(static_cast<size_t>(h[1]), '\0');
      bcast(text.data(), static_cast<int>(text.size()), MPI_CHAR, link, "receiving the hand model");
      local.setModel(HandModel::fromYaml(text, "the hand model from rank 0"));
      continue;
    }
    std::array<int64_t, 4> slot{};
    bcast(slot.data(), 4, MPI_INT64_T, link, "receiving the views' names");
    const size_t nViews = static_cast<size_t>(h[2]);
    for (size_t v = 0; v < nViews; ++v)
      if (slot[2 + v]) bcastView(slots[static_cast<size_t>(slot[v])], link);
    std::vector<const ViewCues*> views;
    for (size_t v = 0; v < nViews; ++v) views.push_back(&slots[static_cast<size_t>(slot[v])]);
    std::vector<int64_t> counts64(static_cast<size_t>(mpiSize()));
    bcast(counts64.data(), static_cast<int>(counts64.size()), MPI_INT64_T, link, "receiving the shares");
    const std::vector<int> counts(counts64.begin(), counts64.end());
    rateWorkerShare(local, views, counts, h[3] != 0);
  }
}

void stopRatingRanks(double timeoutS) {
  if (mpiSize() <= 1 || mpiRank() != 0 || ranksAbandoned()) return;
  // Kept past a timeout: MPI may still touch it.
  auto* x = new Exchange();
  postAnswers(*x, std::vector<size_t>(static_cast<size_t>(mpiSize()), 1), kTagStopped);
  const Link link{true, after(timeoutS), &x->keep};
  try {
    std::array<int64_t, 4> h{kStop, 0, 0, 0};
    bcast(h.data(), 4, MPI_INT64_T, link, "telling the ranks to stop");
    awaitAnswers(*x, link.deadline);
    delete x;
  } catch (const Silent&) {
    std::fprintf(stderr, "handtrack: warning: MPI %s did not take the stop within %.3g s; ending them\n",
                 silentRanks(*x, {}).c_str(), timeoutS);
    ranksAbandoned() = true;
  }
}

}  // namespace handtrack
