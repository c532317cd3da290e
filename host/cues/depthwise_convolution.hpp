// The palm detector's 5x5 depthwise convolutions, for OpenCV's DNN module. MediaPipe's palm
// network is mostly 5x5 depthwise convolutions; OpenCV 4.6 (Debian 12's) has a fast path for
// 3x3 ones only and runs these through its generic convolution, three quarters of the
// network's time (perf/RESULTS.md). This layer computes the same function plane by plane.
#pragma once
#include <opencv2/dnn/dnn.hpp>

namespace handtrack {

// While one lives, the networks OpenCV reads get this layer for every 5x5 depthwise
// convolution (stride 1 or 2, no dilation) and OpenCV's own for every other; layers made
// then keep their kind after it ends. OpenCV's layer registry is process-wide: hold one only
// while reading and setting up a network.
class FastDepthwiseScope {
 public:
  FastDepthwiseScope();
  ~FastDepthwiseScope();
  FastDepthwiseScope(const FastDepthwiseScope&) = delete;
  FastDepthwiseScope& operator=(const FastDepthwiseScope&) = delete;
};

// Whether a network's layer is this one (tests, the perf harness).
bool isFastDepthwise(const cv::dnn::Layer& layer);

}  // namespace handtrack
