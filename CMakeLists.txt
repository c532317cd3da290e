cmake_minimum_required(VERSION 3.20)
project(handtrack VERSION 0.1.0 LANGUAGES CXX)

option(HANDTRACK_BUILD_TESTS "Build the GoogleTest suites" ON)
option(HANDTRACK_BUILD_BENCHMARKS "Build the Google Benchmark perf harness" ON)
option(HANDTRACK_FUZZ "Build the libFuzzer targets in fuzz/ (clang only)" OFF)
# MPI rating across ranks (host/rating/mpi_rating.cpp): AUTO uses it when MPI is found.
set(HANDTRACK_MPI AUTO CACHE STRING "Rate across MPI ranks: ON, OFF or AUTO (when found)")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

# -DHANDTRACK_SANITIZE=address,undefined (any comma list the compiler knows): every target
# built and linked with those sanitizers, frame pointers kept for their stack traces.
set(HANDTRACK_SANITIZE "" CACHE STRING "comma list of sanitizers to build with (e.g. address,undefined)")
if(HANDTRACK_SANITIZE)
  add_compile_options(-fsanitize=${HANDTRACK_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${HANDTRACK_SANITIZE})
endif()
if(HANDTRACK_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "HANDTRACK_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # Coverage instrumentation everywhere; only the fuzz targets link libFuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio highgui calib3d dnn)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(OpenCL REQUIRED)
find_package(Threads REQUIRED)

include(cmake/Warnings.cmake)
include(cmake/EmbedFiles.cmake)

# Files the binary carries: the default hand model and configuration.
embed_files(handtrack_embedded
  NAMESPACE handtrack::embedded
  FILES config/hand_default.yml config/tracker_default.yml config/gifu_hand3.yml)

# The OpenCL kernels, carried by the binary (HANDTRACK_KERNEL_DIR or --kernel-dir loads
# them from kernels/ instead, while developing them).
embed_files(handtrack_kernels
  NAMESPACE handtrack::embedded
  FILES kernels/z_buffer_rows.h kernels/fk_project.cl kernels/rate_rows.cl)

add_library(handtrack_core STATIC
  # common/
  host/common/errors.cpp
  host/common/text_files.cpp
  host/common/stage_timings.cpp
  host/common/stop_signal.cpp
  # camera/
  host/camera/stereo_camera.cpp
  host/camera/stereo_calibration.cpp
  host/camera/sequence_io.cpp
  host/camera/stereo_source.cpp
  # cues/
  host/cues/stereo_matching.cpp
  host/cues/cue_images.cpp
  host/cues/skin_model.cpp
  host/cues/wrist_cut.cpp
  host/cues/hand_detector.cpp
  host/cues/palm_detector.cpp
  host/cues/depthwise_convolution.cpp
  host/cues/pixel_budget.cpp
  # model/
  host/model/hand_state.cpp
  host/model/hand_model.cpp
  host/model/round_cone.cpp
  host/model/collision.cpp
  # rating/
  host/rating/z_buffer.cpp
  host/rating/row_masks.cpp
  host/rating/rating_backend.cpp
  host/rating/parallel_backend.cpp
  host/rating/warm_start_backend.cpp
  host/rating/opencl_backend.cpp
  # filter/
  host/filter/stereo_depth_check.cpp
  host/filter/shape_fit.cpp
  host/filter/size_check.cpp
  host/filter/refinement.cpp
  host/filter/tracker_config.cpp
  host/filter/particle_set.cpp
  host/filter/partitioned_resampler.cpp
  host/filter/tracker.cpp
  host/filter/tracker_prediction.cpp
  host/filter/tracker_hand_size.cpp
  # output/
  host/output/robot_hand.cpp
  host/output/one_euro_filter.cpp
  host/output/output_sinks.cpp
  host/output/overlay.cpp
  # synth/
  host/synth/renderer.cpp
  host/synth/motion.cpp
  host/synth/synthetic_sequence.cpp
  host/synth/workload.cpp
  # eval/
  host/eval/evaluation.cpp
  host/eval/error_statistics.cpp
  host/eval/convergence.cpp
  host/eval/report.cpp
  host/eval/plots.cpp
  # cli/
  host/cli/live_tracker.cpp
  host/cli/track_session.cpp
)
target_include_directories(handtrack_core PUBLIC include PRIVATE kernels)
target_link_libraries(handtrack_core
  PUBLIC ${OpenCV_LIBS} Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE handtrack_embedded handtrack_kernels OpenCL::OpenCL)
handtrack_warnings(handtrack_core)
# The palm detector's network (models/, Apache-2.0) is read from the source tree, or from
# where `cmake --install` puts it.
target_compile_definitions(handtrack_core PRIVATE
  HANDTRACK_MODEL_DIR="${CMAKE_CURRENT_SOURCE_DIR}/models"
  HANDTRACK_INSTALL_MODEL_DIR="${CMAKE_INSTALL_PREFIX}/share/handtrack/models")

if(NOT HANDTRACK_MPI STREQUAL "OFF")
  if(HANDTRACK_MPI STREQUAL "ON")
    find_package(MPI REQUIRED COMPONENTS CXX)
  else()
    find_package(MPI QUIET COMPONENTS CXX)
  endif()
endif()
set(HANDTRACK_HAVE_MPI ${MPI_CXX_FOUND})
if(HANDTRACK_HAVE_MPI)
  target_sources(handtrack_core PRIVATE host/rating/mpi_rating.cpp host/rating/mpi_wire.cpp)
  target_link_libraries(handtrack_core PUBLIC MPI::MPI_CXX)
  target_compile_definitions(handtrack_core PUBLIC HANDTRACK_HAVE_MPI=1)
  message(STATUS "handtrack: MPI rating enabled")
else()
  message(STATUS "handtrack: MPI rating disabled")
endif()

add_executable(handtrack host/cli/main.cpp host/cli/commands.cpp host/cli/camera_commands.cpp)
target_link_libraries(handtrack PRIVATE handtrack_core CLI11::CLI11)
handtrack_warnings(handtrack)

# The Python module (python/): `import handtrack` from build/python, or installed by
# `pip install .` (setup.py drives this build). Not in a sanitizer build: the interpreter
# is not built with the sanitizers' runtime.
option(HANDTRACK_PYTHON "Build the Python module (pybind11)" ON)
if(HANDTRACK_PYTHON AND NOT HANDTRACK_SANITIZE AND NOT HANDTRACK_FUZZ)
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG QUIET)
  if(Python3_FOUND AND pybind11_FOUND)
    # The static libraries go into a shared module.
    set_target_properties(handtrack_core handtrack_embedded handtrack_kernels PROPERTIES POSITION_INDEPENDENT_CODE ON)
    set(HANDTRACK_PYTHON_DIR "${CMAKE_BINARY_DIR}/python/handtrack")
    pybind11_add_module(_handtrack python/src/handtrack_module.cpp)
    target_link_libraries(_handtrack PRIVATE handtrack_core handtrack_embedded)
    target_compile_definitions(_handtrack PRIVATE HANDTRACK_VERSION="${PROJECT_VERSION}")
    set_target_properties(_handtrack PROPERTIES LIBRARY_OUTPUT_DIRECTORY "${HANDTRACK_PYTHON_DIR}")
    configure_file(python/handtrack/__init__.py "${HANDTRACK_PYTHON_DIR}/__init__.py" COPYONLY)
    message(STATUS "handtrack: Python module enabled (${HANDTRACK_PYTHON_DIR})")
  else()
    message(STATUS "handtrack: Python module disabled (pybind11 or Python 3 development files not found)")
  endif()
endif()

if(HANDTRACK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HANDTRACK_BUILD_BENCHMARKS)
  add_subdirectory(perf)
endif()
if(HANDTRACK_FUZZ)
  add_subdirectory(fuzz)
endif()

install(TARGETS handtrack RUNTIME DESTINATION bin)
install(DIRECTORY models/ DESTINATION share/handtrack/models)
