// The palm detector's 5x5 depthwise convolutions (depthwise_convolution.hpp).
#include "depthwise_convolution.hpp"

#include <algorithm>
#include <opencv2/core/utility.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/dnn/all_layers.hpp>
#include <string>
#include <vector>

namespace handtrack {
namespace {

constexpr int kSide = 5;

// One 5x5 depthwise convolution: each channel convolved with its own kernel, zero padding.
class DepthwiseConvolution5x5 final : public cv::dnn::Layer {
 public:
  DepthwiseConvolution5x5(const cv::dnn::LayerParams& params, const cv::dnn::BaseConvolutionLayer& conv)
      : cv::dnn::Layer(params),
        stride_(static_cast<int>(conv.strides[0])),
        padTop_(static_cast<int>(conv.pads_begin[0])),
        padLeft_(static_cast<int>(conv.pads_begin[1])),
        padBottom_(static_cast<int>(conv.pads_end[0])),
        padRight_(static_cast<int>(conv.pads_end[1])),
        channels_(conv.numOutput) {
    conv.blobs[0].convertTo(weights_, CV_32F);
    bias_.assign(static_cast<size_t>(channels_), 0.f);
    if (conv.blobs.size() > 1) {  // one value a channel (isDepthwise5x5)
      cv::Mat b;
      conv.blobs[1].convertTo(b, CV_32F);
      std::copy(b.ptr<float>(), b.ptr<float>() + channels_, bias_.begin());
    }
  }

  bool getMemoryShapes(const std::vector<cv::dnn::MatShape>& inputs, const int,
                       std::vector<cv::dnn::MatShape>& outputs,
                       std::vector<cv::dnn::MatShape>&) const override {
    const cv::dnn::MatShape& in = inputs[0];
    CV_Assert(in.size() == 4 && in[1] == channels_);
    outputs.assign(1, {in[0], in[1], outSide(in[2], padTop_ + padBottom_), outSide(in[3], padLeft_ + padRight_)});
    return false;
  }

  void forward(cv::InputArrayOfArrays inputsArr, cv::OutputArrayOfArrays outputsArr,
               cv::OutputArrayOfArrays) override {
    std::vector<cv::Mat> inputs, outputs;
    inputsArr.getMatVector(inputs);
    outputsArr.getMatVector(outputs);
    const cv::Mat& x = inputs[0];
    cv::Mat& y = outputs[0];
    CV_Assert(x.type() == CV_32F && y.type() == CV_32F && x.isContinuous() && y.isContinuous());
    const int planes = x.size[0] * x.size[1];
    // A plane a task: the network's planes are 12x12 to 96x96, tens to hundreds a layer.
    cv::parallel_for_(cv::Range(0, planes), [&](const cv::Range& r) {
      std::vector<float> padded;
      for (int p = r.start; p < r.end; ++p) convolvePlane(x, y, p, padded);
    });
  }

 private:
  int outSide(int in, int pads) const { return (in + pads - kSide) / stride_ + 1; }

  // Plane p (image n, channel p % channels): copied into a zero border, then each output row
  // summed over the kernel's 25 taps, a row of the input at a time, which vectorises.
  void convolvePlane(const cv::Mat& x, cv::Mat& y, int p, std::vector<float>& padded) const {
    const int h = x.size[2], w = x.size[3], oh = y.size[2], ow = y.size[3];
    const int ph = h + padTop_ + padBottom_, pw = w + padLeft_ + padRight_;
    padded.assign(static_cast<size_t>(ph) * pw, 0.f);
    const float* src = x.ptr<float>() + static_cast<size_t>(p) * h * w;
    for (int r = 0; r < h; ++r)
      std::copy(src + static_cast<size_t>(r) * w, src + static_cast<size_t>(r + 1) * w,
                padded.begin() + static_cast<std::ptrdiff_t>((r + padTop_) * pw + padLeft_));
    const int c = p % channels_;
    const float* k = weights_.ptr<float>() + static_cast<size_t>(c) * kSide * kSide;
    float* dst = y.ptr<float>() + static_cast<size_t>(p) * oh * ow;
    for (int oy = 0; oy < oh; ++oy) {
      float* out = dst + static_cast<size_t>(oy) * ow;
      std::fill(out, out + ow, bias_[static_cast<size_t>(c)]);
      for (int ky = 0; ky < kSide; ++ky) {
        const float* row = padded.data() + static_cast<size_t>(oy * stride_ + ky) * pw;
        for (int kx = 0; kx < kSide; ++kx) {
          const float tap = k[ky * kSide + kx];
          const float* in = row + kx;
          if (stride_ == 1) {
            for (int ox = 0; ox < ow; ++ox) out[ox] += tap * in[ox];
          } else {
            for (int ox = 0; ox < ow; ++ox) out[ox] += tap * in[2 * ox];
          }
        }
      }
    }
  }

  int stride_, padTop_, padLeft_, padBottom_, padRight_, channels_;
  cv::Mat weights_;  // channels x 1 x 5 x 5
  std::vector<float> bias_;
};

bool isDepthwise5x5(const cv::dnn::LayerParams& params, const cv::dnn::BaseConvolutionLayer& conv) {
  const auto all = [](const std::vector<size_t>& v, size_t value) {
    return v.size() == 2 && v[0] == value && v[1] == value;
  };
  const cv::Mat& w = conv.blobs.empty() ? cv::Mat() : conv.blobs[0];
  return all(conv.kernel_size, kSide) && all(conv.dilations, 1) && conv.strides.size() == 2 &&
         conv.strides[0] == conv.strides[1] && (conv.strides[0] == 1 || conv.strides[0] == 2) &&
         conv.pads_begin.size() == 2 && conv.pads_end.size() == 2 && conv.padMode.empty() &&
         params.get<int>("group", 1) == conv.numOutput && w.dims == 4 && w.size[0] == conv.numOutput &&
         w.size[1] == 1 && (conv.blobs.size() < 2 || conv.blobs[1].total() == static_cast<size_t>(conv.numOutput));
}

cv::Ptr<cv::dnn::Layer> makeConvolution(cv::dnn::LayerParams& params) {
  cv::Ptr<cv::dnn::BaseConvolutionLayer> conv = cv::dnn::ConvolutionLayer::create(params);
  if (isDepthwise5x5(params, *conv)) return cv::makePtr<DepthwiseConvolution5x5>(params, *conv);
  return conv;
}

}  // namespace

FastDepthwiseScope::FastDepthwiseScope() { cv::dnn::LayerFactory::registerLayer("Convolution", makeConvolution); }

FastDepthwiseScope::~FastDepthwiseScope() { cv::dnn::LayerFactory::unregisterLayer("Convolution"); }

bool isFastDepthwise(const cv::dnn::Layer& layer) {
  return dynamic_cast<const DepthwiseConvolution5x5*>(&layer) != nullptr;
}

}  // namespace handtrack
