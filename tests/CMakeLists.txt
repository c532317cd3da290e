find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(handtrack_tests
  test_hand_model.cpp
  test_stereo_camera.cpp
  test_calibration.cpp
  test_sequence_io.cpp
  test_z_buffer.cpp
  test_rating.cpp
  test_synthetic.cpp
  test_evaluation.cpp
  test_cue_images.cpp
  test_particle_filter.cpp
  test_tracking.cpp
  test_robot_output.cpp
  test_opencl.cpp
  test_pixel_budget.cpp
  test_wrist_cut.cpp
  test_stereo_matching.cpp
  test_fuzz_regressions.cpp
  ../fuzz/fuzz_targets.cpp
)
target_link_libraries(handtrack_tests PRIVATE handtrack_core GTest::gtest GTest::gtest_main)
target_include_directories(handtrack_tests PRIVATE ${PROJECT_SOURCE_DIR}/fuzz)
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
