# libFuzzer targets (issue 10). Included by the top-level CMakeLists.txt only when
# RGBDHAND_BUILD_FUZZERS=ON, which also instruments every project target with
# -fsanitize=fuzzer-no-link,address,undefined; only these executables link libFuzzer's main.
# Run them with fuzz/run.sh (see fuzz/README.md).

set(RGBDHAND_FUZZ_TARGETS
  fuzz_image
  fuzz_tum_recording
  fuzz_pair_recording
  fuzz_calibration
  fuzz_manifest
  fuzz_ground_truth
  fuzz_model
  fuzz_pipeline_config
  fuzz_rosbag
)

foreach(_target IN LISTS RGBDHAND_FUZZ_TARGETS)
  add_executable(${_target} ${_target}.cpp)
  target_link_libraries(${_target} PRIVATE rgbdhand rgbdhand_io)
  target_link_options(${_target} PRIVATE -fsanitize=fuzzer)
  rgbdhand_warnings(${_target})
endforeach()

# Seed corpora written by the project's own writers: rgbdhand_fuzz_seeds OUT_DIR.
add_executable(rgbdhand_fuzz_seeds make_seeds.cpp)
target_link_libraries(rgbdhand_fuzz_seeds PRIVATE rgbdhand rgbdhand_io opencv_ml)
rgbdhand_warnings(rgbdhand_fuzz_seeds)

add_custom_target(rgbdhand_fuzzers DEPENDS ${RGBDHAND_FUZZ_TARGETS} rgbdhand_fuzz_seeds)
