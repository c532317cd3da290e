# libFuzzer targets for every parser of outside input (-DHANDTRACK_FUZZ=ON, clang only):
# build-fuzz/fuzz/fuzz_NAME for each target in fuzz_targets.cpp. The core library is
# instrumented for coverage by the option; the sanitizers come from HANDTRACK_SANITIZE.
# scripts/run-fuzz.sh builds and runs them on fuzz/corpus/.
set(HANDTRACK_FUZZ_TARGETS
  calibration stereo_calib_pair hand_model tracker_config robot_hand json_lines
  sequence_frame udp_target calibration_image)
add_library(handtrack_fuzz_targets STATIC fuzz_targets.cpp)
target_link_libraries(handtrack_fuzz_targets PUBLIC handtrack_core)
foreach(name ${HANDTRACK_FUZZ_TARGETS})
  add_executable(fuzz_${name} fuzz_main.cpp)
  target_compile_definitions(fuzz_${name} PRIVATE HANDTRACK_FUZZ_TARGET="${name}")
  target_link_libraries(fuzz_${name} PRIVATE handtrack_fuzz_targets)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endforeach()
