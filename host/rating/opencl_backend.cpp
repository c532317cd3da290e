#include "handtrack/rating/opencl_backend.hpp"

#define CL_HPP_ENABLE_EXCEPTIONS
#define CL_HPP_TARGET_OPENCL_VERSION 120
#define CL_HPP_MINIMUM_OPENCL_VERSION 120
#include <CL/opencl.hpp>
#include <algorithm>

#include <cstdio>
#include <cstdlib>

#include "handtrack/rating/row_masks.hpp"
#include "handtrack/common/text_files.hpp"
#include "handtrack_kernels.hpp"

namespace handtrack {
namespace {

constexpr int kSegFloats = 16;

std::string readKernel(const std::string& dir, const std::string& name, std::string_view embedded) {
  if (dir.empty()) return std::string(embedded);
  return readTextFile(dir + "/" + name, "kernel source");
}

// Runs f, turning an OpenCL C++ binding error into an OpenClError naming the call.
template <typename F>
auto checked(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const cl::Error& e) {
    throw OpenClError(e.what(), e.err());
  }
}

std::vector<double> packGeometry(const HandModel& model) {
  const HandGeometry& g = model.geometry();
  std::vector<double> p = {g.scale, model.side() == HandSide::kLeft ? -1.0 : 1.0};
  for (const FingerGeometry& f : g.fingers) {
    p.insert(p.end(), {f.palmBase.x(), f.palmBase.y(), f.palmBase.z(), f.mcp.x(), f.mcp.y(),
                       f.mcp.z(), f.palmRadii[0], f.palmRadii[1]});
  }
  for (const auto& pt : g.thumb.points) p.insert(p.end(), {pt.x(), pt.y(), pt.z()});
  p.insert(p.end(), g.thumb.radii.begin(), g.thumb.radii.end());
  for (const FingerGeometry& f : g.fingers) {
    p.insert(p.end(), {f.mcp.x(), f.mcp.y(), f.mcp.z(), f.splay, f.lengths[0], f.lengths[1],
                       f.lengths[2], f.radii[0], f.radii[1], f.radii[2], f.radii[3]});
  }
  const ThumbAxes& a = model.thumbAxes();
  for (const Eigen::Vector3d& v : {a.cmcAbd, a.cmcFlex, a.mcpFlex}) p.insert(p.end(), {v.x(), v.y(), v.z()});
  p.push_back(g.thumb.ipRatio);
  p.push_back(model.tracksThumb() ? 1.0 : 0.0);
  return p;  // 105 values, the layout documented in kernels/fk_project.cl
}

void packView(const PinholeView& v, std::vector<double>& out) {
  out.insert(out.end(), {v.fx, v.fy, v.cx, v.cy});
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out.push_back(v.R(r, c));
  out.insert(out.end(), {v.t.x(), v.t.y(), v.t.z()});
}

std::string deviceType(cl_device_type t) {
  if (t & CL_DEVICE_TYPE_GPU) return "GPU";
  if (t & CL_DEVICE_TYPE_CPU) return "CPU";
  if (t & CL_DEVICE_TYPE_ACCELERATOR) return "accelerator";
  return "other";
}

struct Found {
  OpenClDeviceInfo info;
  cl::Device device;
};

std::vector<Found> discover() {
  std::vector<cl::Platform> platforms;
  try {
    cl::Platform::get(&platforms);
  } catch (const cl::Error& e) {
    // The ICD loader reports "no platform" as an error from clGetPlatformIDs.
    if (e.err() == CL_PLATFORM_NOT_FOUND_KHR || e.err() == CL_INVALID_VALUE) platforms.clear();
    else throw OpenClError(e.what(), e.err());
  }
  if (platforms.empty())
    throw Error("no OpenCL platform found (install an OpenCL driver, e.g. Debian's pocl-opencl-icd)");
  std::vector<Found> out;
  for (size_t p = 0; p < platforms.size(); ++p) {
    std::vector<cl::Device> devices;
    try {
      platforms[p].getDevices(CL_DEVICE_TYPE_ALL, &devices);
    } catch (const cl::Error&) {
      continue;  // a platform without devices
    }
    for (size_t d = 0; d < devices.size(); ++d) {
      OpenClDeviceInfo i;
      i.platform = static_cast<int>(p);
      i.device = static_cast<int>(d);
      i.platformName = platforms[p].getInfo<CL_PLATFORM_NAME>();
      i.deviceName = devices[d].getInfo<CL_DEVICE_NAME>();
      i.version = devices[d].getInfo<CL_DEVICE_VERSION>();
      i.type = deviceType(devices[d].getInfo<CL_DEVICE_TYPE>());
      i.computeUnits = devices[d].getInfo<CL_DEVICE_MAX_COMPUTE_UNITS>();
      i.globalMemBytes = devices[d].getInfo<CL_DEVICE_GLOBAL_MEM_SIZE>();
      i.fp64 = devices[d].getInfo<CL_DEVICE_EXTENSIONS>().find("cl_khr_fp64") != std::string::npos;
      out.push_back({i, devices[d]});
    }
  }
  if (out.empty()) throw Error("OpenCL platforms found, but no OpenCL device");
  return out;
}

Found choose(const std::string& spec, int rotation = 0) {
  const std::vector<Found> all = discover();
  if (spec.empty()) return all[static_cast<size_t>(std::max(rotation, 0)) % all.size()];
  const bool digits = spec.find_first_not_of("0123456789") == std::string::npos;
  if (digits) {
    const size_t n = std::stoul(spec);
    if (n < all.size()) return all[n];
  }
  const size_t colon = spec.find(':');
  if (colon != std::string::npos && spec.find_first_not_of("0123456789:") == std::string::npos) {
    const int p = std::stoi(spec.substr(0, colon)), d = std::stoi(spec.substr(colon + 1));
    for (const Found& f : all)
      if (f.info.platform == p && f.info.device == d) return f;
  }
  for (const Found& f : all)
    if (!digits && (f.info.deviceName.find(spec) != std::string::npos ||
                    f.info.platformName.find(spec) != std::string::npos))
      return f;
  std::string known;
  for (const Found& f : all)
    known += "\n  " + std::to_string(f.info.platform) + ":" + std::to_string(f.info.device) + " " +
             f.info.platformName + " / " + f.info.deviceName;
  throw Error("--device '" + spec + "': no such OpenCL device; there are:" + known);
}

}  // namespace

OpenClError::OpenClError(const std::string& call, int code)
    : Error("OpenCL call " + call + " failed with " + openClErrorName(code) + " (" +
            std::to_string(code) + ")"),
      code_(code) {}

std::string openClErrorName(int code) {
  switch (code) {
#define NAME(c) case c: return #c;
    NAME(CL_SUCCESS) NAME(CL_DEVICE_NOT_FOUND) NAME(CL_DEVICE_NOT_AVAILABLE)
    NAME(CL_COMPILER_NOT_AVAILABLE) NAME(CL_MEM_OBJECT_ALLOCATION_FAILURE)
    NAME(CL_OUT_OF_RESOURCES) NAME(CL_OUT_OF_HOST_MEMORY) NAME(CL_BUILD_PROGRAM_FAILURE)
    NAME(CL_INVALID_VALUE) NAME(CL_INVALID_DEVICE) NAME(CL_INVALID_CONTEXT)
    NAME(CL_INVALID_COMMAND_QUEUE) NAME(CL_INVALID_MEM_OBJECT) NAME(CL_INVALID_BUILD_OPTIONS)
    NAME(CL_INVALID_PROGRAM) NAME(CL_INVALID_PROGRAM_EXECUTABLE) NAME(CL_INVALID_KERNEL_NAME)
    NAME(CL_INVALID_KERNEL) NAME(CL_INVALID_ARG_INDEX) NAME(CL_INVALID_ARG_VALUE)
    NAME(CL_INVALID_ARG_SIZE) NAME(CL_INVALID_KERNEL_ARGS) NAME(CL_INVALID_WORK_DIMENSION)
    NAME(CL_INVALID_WORK_GROUP_SIZE) NAME(CL_INVALID_WORK_ITEM_SIZE)
    NAME(CL_INVALID_GLOBAL_OFFSET) NAME(CL_INVALID_BUFFER_SIZE) NAME(CL_INVALID_OPERATION)
    NAME(CL_INVALID_GLOBAL_WORK_SIZE) NAME(CL_PLATFORM_NOT_FOUND_KHR)
#undef NAME
    default: return "OpenCL error";
  }
}

std::vector<OpenClDeviceInfo> listOpenClDevices() {
  std::vector<OpenClDeviceInfo> out;
  for (const Found& f : checked([] { return discover(); })) out.push_back(f.info);
  return out;
}

OpenClDeviceInfo chooseOpenClDevice(const std::string& spec) {
  return checked([&] { return choose(spec); }).info;
}

struct OpenClBackend::Impl {
  HandModel model;
  RatingParams params;
  OpenClOptions options;
  OpenClDeviceInfo info;
  cl::Context context;
  cl::CommandQueue queue;
  cl::Program program;
  cl::Kernel fk, raster;
  int wg = 64;
  int bandRows = 0;  // 0: the image height, one work-item per (particle, view)
  int maskWords = 16;  // words a row mask holds in the kernels (HT_MAX_WORDS)
  cl::Buffer geometry, views, particles, outlines, collision, cueBits, edgeEnergy, depth, sums, pairs;
  size_t capacityParticles = 0, capacityViews = 0;
  cv::Size imageSize;
  // Which cue images are on the device: re-uploaded only when they change.
  std::vector<const uchar*> uploadedSkin;
  std::vector<int64_t> uploadedSequence;
  std::vector<double> hostParticles, hostViews, packedParticles, packedViews;
  // The outlines on the device are those of hostParticles in hostViews: a second call on
  // the same particles (the tracker's second view) rates from them without kinematics.
  bool outlinesCurrent = false;
  std::vector<uint32_t> hostPairs;
  std::vector<uint32_t> hostSums;
  std::vector<float> hostCollision;
  std::vector<RowCues> hostRowCues;  // kept alive until the non-blocking writes finish

  Impl(const HandModel& m, const RatingParams& p, const OpenClOptions& o) : model(m), params(p), options(o) {
    if (options.kernelDir.empty())
      if (const char* dir = std::getenv("HANDTRACK_KERNEL_DIR")) options.kernelDir = dir;
    const Found f = checked([&] { return choose(o.device, o.deviceRotation); });
    info = f.info;
    if (!info.fp64)
      throw Error("OpenCL device '" + info.deviceName +
                  "' lacks double precision (cl_khr_fp64), which fk_project.cl needs");
    checked([&] {
      context = cl::Context(f.device);
      queue = cl::CommandQueue(context, f.device);
      return 0;
    });
    // A CPU has few cores, each rating whole views (no atomics); a GPU wants thousands of
    // work-items, so each rates a band of rows (perf/RESULTS.md).
    wg = o.workGroupSize > 0 ? o.workGroupSize : (info.type == "CPU" ? 8 : 64);
    bandRows = o.bandRows > 0 ? o.bandRows : (info.type == "CPU" ? 0 : 8);
    if (o.maxImageWidth < 0 || o.maxImageWidth > kMaxRowMaskWidth)
      throw Error("OpenCL backend: image width limit " + std::to_string(o.maxImageWidth) +
                  " is not 0 (the most, " + std::to_string(kMaxRowMaskWidth) + ") or 1.." +
                  std::to_string(kMaxRowMaskWidth));
    maskWords = o.maxImageWidth > 0 ? (o.maxImageWidth + 63) / 64 : kMaxRowMaskWidth / 64;
    build(f.device);
    const std::vector<double> g = packGeometry(model);
    geometry = checked([&] {
      return cl::Buffer(context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, g.size() * sizeof(double),
                        const_cast<double*>(g.data()));
    });
  }

  void setModel(const HandModel& m) {
    model = m;
    const std::vector<double> g = packGeometry(model);
    checked([&] {
      queue.enqueueWriteBuffer(geometry, CL_TRUE, 0, g.size() * sizeof(double), g.data());
      return 0;
    });
    outlinesCurrent = false;  // they are the old geometry's
  }

  void build(const cl::Device& device) {
    const std::string source =
        readKernel(options.kernelDir, "z_buffer_rows.h", embedded::z_buffer_rows_h) + "\n" +
        readKernel(options.kernelDir, "fk_project.cl", embedded::fk_project_cl) + "\n" +
        readKernel(options.kernelDir, "rate_rows.cl", embedded::rate_rows_cl);
    // Correctly rounded division and square root, no contraction: the float outlines and
    // depths then match the C++ reference bit for bit, and so do the integer sums.
    std::string flags = "-cl-fp32-correctly-rounded-divide-sqrt";
    // A work-item rating a band of rows keeps the spans of at most 8 segments over the band
    // (and the row above and below it), not a whole view's: little private memory, as a GPU
    // wants. The spans beyond are cut row by row, with the same result.
    if (bandRows > 0) flags += " -DHT_MAX_SPANS=" + std::to_string(8 * (bandRows + 2));
    flags += " -DHT_MAX_WORDS=" + std::to_string(maskWords);
    if (options.verbose)
      std::fprintf(stderr, "handtrack: OpenCL device %s / %s (%u compute units); building kernels%s%s...\n",
                   info.platformName.c_str(), info.deviceName.c_str(), info.computeUnits,
                   options.kernelDir.empty() ? "" : " from ", options.kernelDir.c_str());
    program = checked([&] { return cl::Program(context, source); });
    try {
      program.build({device}, flags.c_str());
    } catch (const cl::Error& e) {
      const std::string log = program.getBuildInfo<CL_PROGRAM_BUILD_LOG>(device);
      throw Error("OpenCL device '" + info.deviceName + "' failed to build the kernels (" +
                  openClErrorName(e.err()) + "):\n" + log);
    }
    checked([&] {
      fk = cl::Kernel(program, "fk_project");
      raster = cl::Kernel(program, "rate_rows");
      return 0;
    });
  }

  // Buffers grow to the largest batch seen and are then reused: no allocation per frame.
  void reserve(size_t n, size_t nViews, cv::Size size) {
    if (n <= capacityParticles && nViews <= capacityViews && size == imageSize) return;
    if (size.width > 64 * maskWords)
      throw Error("OpenCL backend on '" + info.deviceName + "' was built for images up to " +
                  std::to_string(64 * maskWords) + " pixels wide; these are " + std::to_string(size.width));
    capacityParticles = std::max(n, capacityParticles);
    capacityViews = std::max(nViews, capacityViews);
    const size_t pv = capacityParticles * capacityViews;
    checked([&] {
      particles = cl::Buffer(context, CL_MEM_READ_ONLY, capacityParticles * (kStateDim + 1) * sizeof(double));
      views = cl::Buffer(context, CL_MEM_READ_ONLY, capacityViews * 16 * sizeof(double));
      outlines = cl::Buffer(context, CL_MEM_READ_WRITE, pv * kNumSegments * kSegFloats * sizeof(float));
      collision = cl::Buffer(context, CL_MEM_WRITE_ONLY, capacityParticles * sizeof(float));
      const size_t rows = static_cast<size_t>(size.height);
      cueBits = cl::Buffer(context, CL_MEM_READ_ONLY, capacityViews * rows * kCueRowWords * sizeof(uint64_t));
      const size_t pixels = capacityViews * rows * static_cast<size_t>(size.width);
      edgeEnergy = cl::Buffer(context, CL_MEM_READ_ONLY, pixels * sizeof(uint16_t));
      depth = cl::Buffer(context, CL_MEM_READ_ONLY, pixels * sizeof(float));
      sums = cl::Buffer(context, CL_MEM_WRITE_ONLY, pv * kCueSums * sizeof(uint32_t));
      pairs = cl::Buffer(context, CL_MEM_READ_ONLY, pv * sizeof(uint32_t));
      return 0;
    });
    outlinesCurrent = false;
    imageSize = size;
    uploadedSkin.assign(capacityViews, nullptr);
    hostRowCues.assign(capacityViews, {});
    uploadedSequence.assign(capacityViews, -2);
  }

  // The kernel reads the cue images as row masks (row_masks.hpp), built here once per frame.
  void uploadCues(const std::vector<const ViewCues*>& vs) {
    for (size_t v = 0; v < vs.size(); ++v) {
      const ViewCues& c = *vs[v];
      if (c.skin.size() != imageSize || c.edge.size() != imageSize)
        throw Error("OpenCL backend: all views' cue images must be of one size");
      if (c.sequence >= 0 && uploadedSkin[v] == c.skin.data && uploadedSequence[v] == c.sequence) continue;
      RowCues& r = hostRowCues[v];
      computeRowCues(c, r);
      const size_t bits = r.cueBits.size() * sizeof(uint64_t), e2 = r.edgeEnergy.size() * sizeof(uint16_t);
      const size_t d = r.depth.size() * sizeof(float);
      checked([&] {
        queue.enqueueWriteBuffer(cueBits, CL_FALSE, v * bits, bits, r.cueBits.data());
        queue.enqueueWriteBuffer(edgeEnergy, CL_FALSE, v * e2, e2, r.edgeEnergy.data());
        // Read only where the cue bits mark a measured depth: a view without stays unsent.
        if (!c.depth.empty()) queue.enqueueWriteBuffer(depth, CL_FALSE, v * d, d, r.depth.data());
        return 0;
      });
      uploadedSkin[v] = c.skin.data;
      uploadedSequence[v] = c.sequence;
    }
  }

  void rate(const std::vector<HandState>& ps, const std::vector<const ViewCues*>& vs,
            std::vector<ParticleRating>& out, const std::vector<double>& sizes) {
    std::vector<uint32_t>& all = allPairs;
    all.resize(ps.size() * vs.size());
    for (size_t p = 0; p < all.size(); ++p) all[p] = static_cast<uint32_t>(p);
    ratePairs(ps, vs, all, out, sizes);
    for (ParticleRating& r : out) combineRating(vs, params, r);
  }
  std::vector<uint32_t> allPairs;

  // Kinematics, projection and collision of every particle in every view, unless the
  // device already holds them for these particles and views.
  void project(const std::vector<HandState>& ps, const std::vector<const ViewCues*>& vs,
               const std::vector<double>& sizes) {
    // The state, then the size factor (fk_project.cl's PARTICLE_DOUBLES).
    constexpr size_t stride = kStateDim + 1;
    packedParticles.resize(ps.size() * stride);
    for (size_t n = 0; n < ps.size(); ++n) {
      for (int i = 0; i < kStateDim; ++i) packedParticles[n * stride + static_cast<size_t>(i)] = ps[n][i];
      packedParticles[n * stride + kStateDim] = sizeOf(sizes, n);
    }
    packedViews.clear();
    for (const ViewCues* v : vs) packView(v->view, packedViews);
    if (outlinesCurrent && packedParticles == hostParticles && packedViews == hostViews) return;
    hostParticles.swap(packedParticles);
    hostViews.swap(packedViews);
    checked([&] {
      queue.enqueueWriteBuffer(particles, CL_FALSE, 0, hostParticles.size() * sizeof(double), hostParticles.data());
      queue.enqueueWriteBuffer(views, CL_FALSE, 0, hostViews.size() * sizeof(double), hostViews.data());
      fk.setArg(0, particles);
      fk.setArg(1, geometry);
      fk.setArg(2, views);
      fk.setArg(3, static_cast<int>(ps.size()));
      fk.setArg(4, static_cast<int>(vs.size()));
      fk.setArg(5, static_cast<double>(params.collision.toleranceMm));
      fk.setArg(6, static_cast<double>(params.collision.scaleMm));
      fk.setArg(7, outlines);
      fk.setArg(8, collision);
      queue.enqueueNDRangeKernel(fk, cl::NullRange, cl::NDRange(ps.size()));
      return 0;
    });
    outlinesCurrent = true;
  }

  void ratePairs(const std::vector<HandState>& ps, const std::vector<const ViewCues*>& vs,
                 const std::vector<uint32_t>& list, std::vector<ParticleRating>& out,
                 const std::vector<double>& sizes) {
    checkSizes(sizes, ps.size());
    out.resize(ps.size());
    const std::vector<uint32_t> listed = listedViews(ps.size(), vs.size(), list);
    for (ParticleRating& r : out) {
      r.views.assign(vs.size(), CueSums{});
      r.collision = 1.f;
    }
    if (ps.empty() || vs.empty() || list.empty()) return;
    reserve(ps.size(), vs.size(), vs[0]->skin.size());
    const int numViews = static_cast<int>(vs.size());
    const int numPV = static_cast<int>(ps.size()) * numViews;
    hostSums.resize(static_cast<size_t>(numPV) * kCueSums);
    hostCollision.resize(ps.size());
    hostPairs = list;
    uploadCues(vs);
    project(ps, vs, sizes);
    checked([&] {
      queue.enqueueWriteBuffer(pairs, CL_FALSE, 0, hostPairs.size() * sizeof(uint32_t), hostPairs.data());
      const int band = bandRows > 0 ? bandRows : imageSize.height;
      const size_t bands = static_cast<size_t>((imageSize.height + band - 1) / band);
      if (bands > 1) queue.enqueueFillBuffer(sums, 0u, 0, hostSums.size() * sizeof(uint32_t));
      raster.setArg(0, outlines);
      raster.setArg(1, cueBits);
      raster.setArg(2, edgeEnergy);
      raster.setArg(3, depth);
      raster.setArg(4, imageSize.width);
      raster.setArg(5, imageSize.height);
      raster.setArg(6, numViews);
      raster.setArg(7, pairs);
      raster.setArg(8, static_cast<int>(hostPairs.size()));
      raster.setArg(9, params.zbuffer.edgeDepthGapMm);
      raster.setArg(10, params.zbuffer.depthCapMm);
      raster.setArg(11, rowShift(params.zbuffer));
      raster.setArg(12, band);
      raster.setArg(13, sums);
      const size_t items = hostPairs.size() * bands;
      const size_t local = static_cast<size_t>(wg);
      queue.enqueueNDRangeKernel(raster, cl::NullRange, cl::NDRange((items + local - 1) / local * local),
                                 cl::NDRange(local));
      queue.enqueueReadBuffer(sums, CL_FALSE, 0, hostSums.size() * sizeof(uint32_t), hostSums.data());
      queue.enqueueReadBuffer(collision, CL_TRUE, 0, hostCollision.size() * sizeof(float), hostCollision.data());
      return 0;
    });
    for (size_t n = 0; n < ps.size(); ++n) {
      if (listed[n] == 0u) continue;
      ParticleRating& r = out[n];
      for (size_t v = 0; v < vs.size(); ++v) {
        if (!((listed[n] >> v) & 1u)) continue;
        const uint32_t* s = &hostSums[(n * vs.size() + v) * kCueSums];
        r.views[v] = {s[0], s[1], s[2], s[3], s[4], s[5]};
      }
      r.collision = hostCollision[n];
    }
  }
};

OpenClBackend::OpenClBackend(const HandModel& model, const RatingParams& params,
                             const OpenClOptions& options)
    : impl_(std::make_unique<Impl>(model, params, options)) {}

OpenClBackend::~OpenClBackend() = default;

std::string OpenClBackend::name() const {
  return "opencl (" + impl_->info.platformName + " / " + impl_->info.deviceName + ")";
}

void OpenClBackend::rate(const std::vector<HandState>& particles,
                         const std::vector<const ViewCues*>& views, std::vector<ParticleRating>& out,
                         const std::vector<double>& sizes) {
  impl_->rate(particles, views, out, sizes);
}

void OpenClBackend::setModel(const HandModel& model) { impl_->setModel(model); }

void OpenClBackend::ratePairs(const std::vector<HandState>& particles,
                              const std::vector<const ViewCues*>& views,
                              const std::vector<uint32_t>& pairs, std::vector<ParticleRating>& out,
                              const std::vector<double>& sizes) {
  impl_->ratePairs(particles, views, pairs, out, sizes);
}

const std::vector<uint32_t>& OpenClBackend::lastSums() const { return impl_->hostSums; }

}  // namespace handtrack
