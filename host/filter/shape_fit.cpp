// The user's hand shape, fitted while tracking (shape_fit.hpp).
#include "handtrack/filter/shape_fit.hpp"

#include <algorithm>
#include <cmath>

namespace handtrack {

double shapeEvidence(const std::vector<float>& mixes, double lambda) {
  if (mixes.empty()) return -INFINITY;
  // log sum exp(-lambda (1 - mix)), from the largest term: the terms span e^-lambda.
  double best = -INFINITY;
  for (const float m : mixes) best = std::max(best, -lambda * (1.0 - m));
  double sum = 0.0;
  for (const float m : mixes) sum += std::exp(-lambda * (1.0 - m) - best);
  return best + std::log(sum);
}

}  // namespace handtrack
