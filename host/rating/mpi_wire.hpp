// What the MPI rating's two sides share (host/rating/): the commands and tags of the
// exchange, how a rank waits on it, and the wire format of views, particles and ratings.
// Internal to the library; the API is handtrack/rating/mpi_rating.hpp.
#pragma once
#include <mpi.h>

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "handtrack/rating/rating_backend.hpp"

namespace handtrack::mpi_wire {

enum Command : int64_t { kStop = 0, kRate = 1, kHello = 2, kModel = 3 };
constexpr int kNameChars = 160;    // "host: backend" of a rank
constexpr int kRatingWordsFixed = 6;  // collision, area, edge, depth, mix, pi
using Clock = std::chrono::steady_clock;

// How a rank takes part in an exchange. Rank 0 never waits past `deadline` (it throws
// Silent), and sends from copies kept in `keep`, since an operation it gave up on may still
// read its buffer. The other ranks wait as long as it takes: rank 0 ends them.
struct Link {
  bool root = false;
  Clock::time_point deadline{};
  std::vector<std::vector<unsigned char>>* keep = nullptr;
};
struct Silent {};  // rank 0 waited past its deadline

// Point-to-point message tags.
constexpr int kTagHello = 11, kTagRatings = 12, kTagStopped = 13;
constexpr double kMinShare = 0.02;  // splitBySpeed's least share of a rank
constexpr size_t kSumWords = 6;  // CueSums' fields

// Whether an MPI launcher started this process, and whether MPI is initialised and not
// finalised.
bool launchedByMpi();
bool mpiRunning();

// Throws handtrack::Error with MPI's text where rc is not MPI_SUCCESS.
void check(int rc, const char* what);

// Whether rank 0 gave up on a rank that stopped answering. MPI_COMM_WORLD is state of the
// process, and so is this: from then on nothing waits on that rank, and the end is
// MPI_Abort (MPI_Finalize would wait for it).
bool& ranksAbandoned();

// Completes r: waits (a worker), or polls until link.deadline and throws Silent (rank 0).
void finish(MPI_Request& r, const Link& link, const char* what);

// The root's copy of `bytes` bytes at `data`, alive as long as `link.keep`.
void* kept(const Link& link, const void* data, size_t bytes);

// Non-blocking on both sides (a blocking collective matches no non-blocking one).
void bcast(void* data, int count, MPI_Datatype type, const Link& link, const char* what);

// "host: backend" of this rank.
std::string rankName(const RatingBackend& local);

// A worker's answer to kHello: its name, to rank 0.
void sendName(const RatingBackend& local);

// A view's images and projection, as broadcast: 16 doubles, 4 ints, the sequence, then the
// skin mask as bits (a byte a pixel should it hold other values than 0 and 1), the edge
// image within the box of its non-zero pixels and the measured depth within the box of its
// measured pixels (if it has one). Returns the images' bytes.
double bcastView(ViewCues& v, const Link& link);

// How many of n particles each rank rates: in proportion to its measured speed (particles
// a ms; 0 where not measured yet, and then all alike), at least kMinShare of them each, so
// that every rank goes on being measured.
std::vector<int> splitBySpeed(size_t n, const std::vector<double>& speed);

// Ratings as words, kSumWords a view then kRatingWordsFixed for each particle, and back.
std::vector<uint32_t> packRatings(const std::vector<ParticleRating>& r, size_t views);
void unpackRatings(const uint32_t* in, size_t count, size_t views, ParticleRating* out);

// States as plain doubles, kStateDim a particle.
std::vector<double> packStates(const std::vector<HandState>& p);

// Displacements of counts (each times scale) for a scatter or gather, and the counts scaled.
std::vector<int> offsets(const std::vector<int>& counts, int scale);
std::vector<int> scaled(std::vector<int> counts, int scale);

// A worker's part of one rating: its share of the particles (and sizes) from rank 0's
// scatter, rated locally, sent back to rank 0 with the time the local backend took.
void rateWorkerShare(RatingBackend& local, const std::vector<const ViewCues*>& views, const std::vector<int>& counts,
                     bool hasSizes);

}  // namespace handtrack::mpi_wire
