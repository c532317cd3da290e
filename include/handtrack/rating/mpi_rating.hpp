// Rating across machines through MPI (the paper's cluster, V.C): rank 0 reads the frames,
// makes the cue images and runs the filter; every rating it sends each rank its slice of the
// particles, in proportion to the rank's measured speed (and the cue images whenever they
// change), and gathers the ratings. Ranks
// 1..N-1 rate with their own local backend (OpenCL or CPU) until rank 0 says stop. Each
// particle's rating is independent of the split, so the estimates are those of one process.
// Built only with MPI (HANDTRACK_MPI); `mpirun -np N handtrack track ...` uses it.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "handtrack/rating/rating_backend.hpp"

namespace handtrack {

// MPI for this process: initialised when it was launched by mpirun (or another MPI
// launcher), finalised at scope end. Outside a launcher nothing is touched: one process.
class MpiEnvironment {
 public:
  MpiEnvironment(int& argc, char**& argv);
  ~MpiEnvironment();  // finish(1) unless finished
  // Ends MPI and returns `code`; when a rank was given up on, ends every rank with
  // MPI_Abort(code) instead (MPI_Finalize would wait for it), and does not return.
  int finish(int code);
  MpiEnvironment(const MpiEnvironment&) = delete;
  MpiEnvironment& operator=(const MpiEnvironment&) = delete;
};

// The launch this process is part of: rank and number of ranks (0 and 1 without MPI).
int mpiRank();
int mpiSize();
// This rank's place among the ranks on its own machine (0 without MPI). Collective: every
// rank calls it.
int mpiLocalRank();

// Rank 0's side: rates through `local` and ranks 1..N-1, the particles split in proportion
// to each rank's measured speed (evenly until every rank has been timed). A rank that does
// not answer within `timeoutS` is named on stderr, and rank 0 rates everything alone from
// then on (the estimates do not depend on the split); the process then ends with MPI_Abort
// (with the program's exit status) instead of waiting for that rank in MPI_Finalize.
class MpiRatingBackend final : public RatingBackend {
 public:
  MpiRatingBackend(std::unique_ptr<RatingBackend> local, double timeoutS);
  ~MpiRatingBackend() override;
  // "mpi: N ranks (host: backend, share, ...)", with the communication time so far; or that
  // rank 0 rates alone, and since when.
  std::string name() const override;
  void rate(const std::vector<HandState>& particles, const std::vector<const ViewCues*>& views,
            std::vector<ParticleRating>& out, const std::vector<double>& sizes = {}) override;
  // Rank 0's own backend now; the other ranks with the next rating.
  void setModel(const HandModel& model) override;
  // Communication so far (rank 0: sending, receiving, waiting beyond its own share).
  double communicationMs() const { return commMs_; }
  double communicationBytes() const { return bytes_; }
  struct Exchange;

 private:
  struct ViewSlot {
    const uchar* data = nullptr;
    int64_t sequence = -2;
  };
  void giveUp(std::unique_ptr<Exchange> x, const char* what, double waitedS);
  void keepAfterError(std::unique_ptr<Exchange> x);

  std::unique_ptr<RatingBackend> local_;
  std::vector<std::string> ranks_;  // "host: backend" of each rank
  std::vector<ViewSlot> sent_;      // what each view slot of the workers holds
  int nextSlot_ = 0;
  std::vector<double> speed_;       // particles a ms each rank rated at, smoothed (0: not yet)
  double timeoutS_;
  double commMs_ = 0;
  double bytes_ = 0;
  int ratings_ = 0;
  std::string pendingModel_;  // YAML of a model the other ranks have not been sent yet
  std::vector<std::unique_ptr<Exchange>> abandoned_;  // exchanges MPI may still touch
  std::string abandonedNote_;                         // who stopped answering, and when
};

// Ranks 1..N-1: rates what rank 0 sends with `local` until it says stop (or ends).
void serveRatings(RatingBackend& local);

// Rank 0: tells the other ranks to stop (once; also when no rating was ever asked for).
// Ranks that do not take it within `timeoutS` are ended by MPI_Abort at exit.
void stopRatingRanks(double timeoutS);

}  // namespace handtrack
