// Rating configuration probability (paper IV.D): the cue sums of each particle in each view,
// and their combination into pi_n by eq. 5. A backend computes the sums; how they become
// pi is shared host code, so every backend rates identically.
#pragma once
#include <cstdint>
#include <memory>
#include <optional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "handtrack/model/collision.hpp"
#include "handtrack/model/hand_model.hpp"
#include "handtrack/camera/stereo_camera.hpp"
#include "handtrack/rating/z_buffer.hpp"

namespace handtrack {

// What the rating needs of one camera's preprocessed frame.
struct ViewCues {
  PinholeView view;       // undistorted, processing resolution
  cv::Mat1b skin;         // Phi^a: 1 skin, 0 not
  cv::Mat1b edge;         // Phi^e: mask-cut gradient magnitude, 0..255
  int skinPixels = 0;     // |Phi^a|
  int maxIntensity = 255; // MaxIntensity of eq. 4
  // Changes whenever the images do (CueExtractor counts its frames); -1 = unknown. Lets a
  // device backend upload a frame's images once however often it rates them.
  int64_t sequence = -1;
  // The depth cue's evidence: the stereo depth (mm, along this view's axis) of the skin
  // where it was measured (stereo_matching.hpp), NaN elsewhere; empty: no depth cue.
  cv::Mat1f depth;
};

// Integer sums of one particle in one view. Integers, so that every backend must agree
// exactly, whatever its summation order.
struct CueSums {
  uint32_t areaPixels = 0;  // |Pi^a|: pixels the visible model covers (outline included)
  uint32_t skinHits = 0;    // mu^a: those of them that are skin (eq. 1)
  uint32_t edgePixels = 0;  // |Pi^e|: visible outline pixels
  uint32_t edgeEnergy = 0;  // sum of Phi^e[i]^2 over the outline (eq. 4 numerator)
  uint32_t depthPixels = 0;    // visible model pixels with a measured depth
  uint32_t depthResidual = 0;  // sum of their |measured - model| depth, capped (0.1 mm)
  bool operator==(const CueSums&) const = default;
};

struct RatingParams {
  float lambda = 30.f;           // eq. 5: pi lies in [exp(-lambda), 1]
  float weightEdge = 0.35f;      // omega[0]
  float weightArea = 0.55f;      // omega[1]
  float weightCollision = 0.10f; // omega[2]
  // The depth cue's weight, beside the paper's three: it counts only where a rated view has
  // a measured depth (ViewCues::depth), and the weights are normalised over those in play.
  float weightDepth = 0.2f;
  ZBufferParams zbuffer;
  CollisionParams collision;
};

struct ParticleRating {
  std::vector<CueSums> views;  // one per rated view
  float collision = 1.f;       // pi^coll
  float area = 0.f;            // pi^a, mean over the rated views
  float edge = 0.f;            // pi^e, mean over the rated views
  float depth = 0.f;           // the depth cue over the rated views with depth (0 without)
  float mix = 0.f;             // omega-weighted cue mix in [0, 1], the exponent of eq. 5
  float pi = 0.f;              // eq. 5 (not normalised)
};

// Eq. 3 and 4 for one view.
// rowStep: that of the z-buffer lattice the sums were counted on.
float areaCue(const CueSums& s, const ViewCues& v, int rowStep = 1);
float edgeCue(const CueSums& s, const ViewCues& v);
// The depth cue: 1 - the mean capped depth residual over the cap, summed over the views
// with a measured depth; 0 where the model shows none of them. nullopt: no view has depth.
std::optional<float> depthCue(const std::vector<CueSums>& sums,
                              const std::vector<const ViewCues*>& views, float capMm);
// Fills area, edge and pi of r from its sums and collision (eq. 3-5), weights normalised.
void combineRating(const std::vector<const ViewCues*>& views, const RatingParams& p,
                   ParticleRating& r);

class RatingBackend {
 public:
  virtual ~RatingBackend() = default;
  virtual std::string name() const = 0;
  // Rates every particle in every given view (one, or both).
  // `out` is resized to particles.size(). `sizes`: each particle's hand size factor
  // (HandModel::segments), the tracker's fit of the user's hand; empty: all 1.
  virtual void rate(const std::vector<HandState>& particles,
                    const std::vector<const ViewCues*>& views,
                    std::vector<ParticleRating>& out, const std::vector<double>& sizes = {}) = 0;
  // Rates only the listed (particle, view) pairs, pair p being particle p / views.size() in
  // view p % views.size(): out[i].views[v] holds the sums of pair (i, v) where listed and
  // zero elsewhere, out[i].collision the collision cue of every particle with a listed pair;
  // area, edge, mix and pi are left to the caller, who knows which views it rated (the
  // second-view cascade of the tracker). The default rates each view's particles through
  // rate(); backends that keep every view's images loaded between calls override it.
  virtual void ratePairs(const std::vector<HandState>& particles,
                         const std::vector<const ViewCues*>& views, const std::vector<uint32_t>& pairs,
                         std::vector<ParticleRating>& out, const std::vector<double>& sizes = {});
  // Rates with this hand model from the next call on (the tracker's fit of the user's hand
  // shape): every backend holds its own copy of the geometry.
  virtual void setModel(const HandModel& model) = 0;
};

// Particle n's size factor: sizes[n], or 1 when sizes is empty. Throws unless sizes is empty
// or holds one per particle.
double sizeOf(const std::vector<double>& sizes, size_t n);
void checkSizes(const std::vector<double>& sizes, size_t particles);

// Which views of each particle `pairs` lists (RatingBackend::ratePairs), as bit masks.
std::vector<uint32_t> listedViews(size_t particles, size_t views, const std::vector<uint32_t>& pairs);

// The plain single-threaded C++ implementation: the oracle every other backend is tested
// against. Clarity over speed.
class ReferenceBackend final : public RatingBackend {
 public:
  ReferenceBackend(HandModel model, RatingParams params);
  std::string name() const override { return "cpu-reference"; }
  void rate(const std::vector<HandState>& particles, const std::vector<const ViewCues*>& views,
            std::vector<ParticleRating>& out, const std::vector<double>& sizes = {}) override;
  void ratePairs(const std::vector<HandState>& particles, const std::vector<const ViewCues*>& views,
                 const std::vector<uint32_t>& pairs, std::vector<ParticleRating>& out,
                 const std::vector<double>& sizes = {}) override;
  void setModel(const HandModel& model) override { model_ = model; }

  // Rates particles [begin, end) into out[begin, end); out must already be sized.
  void rateRange(const std::vector<HandState>& particles, const std::vector<const ViewCues*>& views,
                 size_t begin, size_t end, std::vector<ParticleRating>& out,
                 const std::vector<double>& sizes = {});

  // The sums of one particle in one view, with its z-buffer (tests, overlays).
  CueSums rateView(const Segments& segs, const ViewCues& v, ZBuffer& zbuf) const;

 private:
  HandModel model_;
  RatingParams params_;
  ZBuffer scratch_;
};

}  // namespace handtrack
