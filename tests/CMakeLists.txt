find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(handtrack_tests
  model/test_hand_model.cpp
  camera/test_stereo_camera.cpp
  camera/test_calibration.cpp
  camera/test_sequence_io.cpp
  cues/test_cue_images.cpp
  cues/test_wrist_cut.cpp
  cues/test_pixel_budget.cpp
  cues/test_stereo_matching.cpp
  cues/test_palm_detector.cpp
  cues/test_skin_model.cpp
  rating/test_z_buffer.cpp
  rating/test_rating.cpp
  rating/test_opencl.cpp
  filter/test_particle_filter.cpp
  filter/test_tracking.cpp
  output/test_robot_output.cpp
  synth/test_synthetic.cpp
  eval/test_evaluation.cpp
  test_fuzz_regressions.cpp
  ../fuzz/fuzz_targets.cpp
)
target_link_libraries(handtrack_tests PRIVATE handtrack_core GTest::gtest GTest::gtest_main)
# The shared helpers (temp_dir.hpp, cli_run.hpp) stand in tests/ beside the stage folders.
target_include_directories(handtrack_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/fuzz)
# Tests find the project's files (sample data in tests/data, configs) through these.
target_compile_definitions(handtrack_tests PRIVATE
  HANDTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  HANDTRACK_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
  HANDTRACK_BINARY="$<TARGET_FILE:handtrack>")
add_dependencies(handtrack_tests handtrack)
handtrack_warnings(handtrack_tests)
gtest_discover_tests(handtrack_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

# Two MPI ranks on loopback rate as one process does (mpi_rating.hpp).
if(HANDTRACK_HAVE_MPI)
  add_test(NAME Mpi.TwoRanksGiveTheEstimatesOfOneProcess
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/mpi_two_ranks.sh $<TARGET_FILE:handtrack> ${MPIEXEC_EXECUTABLE})
  set_tests_properties(Mpi.TwoRanksGiveTheEstimatesOfOneProcess PROPERTIES TIMEOUT 900)
endif()

# The Python module (python/tests, pytest): its results byte-identical to the command's, its
# errors, two threads, the examples. Where the module is built and pytest can be run.
if(TARGET _handtrack)
  add_test(NAME Python.ModuleTestsInPytest
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_SOURCE_DIR}/python/tests)
  set_tests_properties(Python.ModuleTestsInPytest PROPERTIES
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;HANDTRACK_BIN=$<TARGET_FILE:handtrack>;PYTHONDONTWRITEBYTECODE=1")
endif()
