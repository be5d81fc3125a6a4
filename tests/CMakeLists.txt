find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

add_executable(rgbdhand_tests
  support/synthetic.cpp
  support/temp_dir.cpp
  support/cli_runner.cpp
  camera_test.cpp
  registration_test.cpp
  depth_test.cpp
  # throughput: the SIMD kernels (issue 8)
  kernels_test.cpp
  byte_scan_test.cpp
  kinect_test.cpp
  pairing_test.cpp
  image_io_test.cpp
  calibration_io_test.cpp
  ply_test.cpp
  recording_test.cpp
  cli_test.cpp
  # synth: synth_test.cpp (issue 3)
  synth_test.cpp
  synth_people_test.cpp
  # skin: skin_*_test.cpp (issue 4)
  skin_test.cpp
  skin_io_test.cpp
  # hands: hand_shape_test.cpp, gesture_manifest_test.cpp (issue 5)
  hand_shape_test.cpp
  gesture_manifest_test.cpp
  # segmentation: segmentation_*_test.cpp (issue 5)
  segmentation_test.cpp
  # pointing: pointing_test.cpp (issue 7)
  pointing_test.cpp
  # gestures: gesture_*_test.cpp (issue 6)
  gesture_test.cpp
  gesture_classifier_test.cpp
  # sources: frame_source_test.cpp (issue 8)
  frame_source_test.cpp
  # tracking: tracking_test.cpp (issue 8)
  tracking_test.cpp
  # run: pipeline_test.cpp (issue 8)
  pipeline_test.cpp
  # objects: objects_test.cpp, synth_objects_test.cpp (issue 9)
  objects_test.cpp
  synth_objects_test.cpp
  # skeleton: skeleton_test.cpp (issue 11)
  skeleton_test.cpp
  # skeleton: skeleton_eval_test.cpp (issue 11)
  skeleton_eval_test.cpp
  # reliability: one regression test per fuzzing finding (issue 10)
  fuzz_regression_test.cpp
)
# reliability: the libFuzzer harnesses are compiled into the suite too (each LLVMFuzzerTestOneInput
# renamed), so FuzzRegression.KeptInputsReplayCleanly replays every kept finding in fuzz/regressions/
# through the very code that found it, also in the sanitizer build (issue 10).
set(RGBDHAND_FUZZ_HARNESSES image tum_recording pair_recording calibration manifest ground_truth model
    pipeline_config rosbag)
foreach(_h IN LISTS RGBDHAND_FUZZ_HARNESSES)
  target_sources(rgbdhand_tests PRIVATE ${PROJECT_SOURCE_DIR}/fuzz/fuzz_${_h}.cpp)
  set_source_files_properties(${PROJECT_SOURCE_DIR}/fuzz/fuzz_${_h}.cpp TARGET_DIRECTORY rgbdhand_tests
    PROPERTIES COMPILE_DEFINITIONS "LLVMFuzzerTestOneInput=RgbdhandFuzz_${_h}")
endforeach()
target_link_libraries(rgbdhand_tests PRIVATE rgbdhand rgbdhand_io GTest::gtest_main GTest::gmock opencv_imgcodecs opencv_calib3d nlohmann_json::nlohmann_json)
# kernels_test.cpp tests internal kernels: src/ too.
target_include_directories(rgbdhand_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(rgbdhand_tests PRIVATE
  RGBDHAND_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  RGBDHAND_FUZZ_REGRESSIONS_DIR="${PROJECT_SOURCE_DIR}/fuzz/regressions"
  RGBDHAND_CLI_PATH="$<TARGET_FILE:rgbdhand_cli>")
add_dependencies(rgbdhand_tests rgbdhand_cli)
rgbdhand_warnings(rgbdhand_tests)
gtest_discover_tests(rgbdhand_tests DISCOVERY_TIMEOUT 60)

# A tiny consumer project built against the installed package: find_package(rgbdhand) must give
# rgbdhand::rgbdhand and rgbdhand::io. Not in sanitizer builds: the consumer is built without them.
if(NOT RGBDHAND_SANITIZE)
add_test(NAME Install.ConsumerProjectBuilds
  COMMAND ${CMAKE_COMMAND}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DBINARY_DIR=${PROJECT_BINARY_DIR}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_check
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/check_install.cmake)
set_tests_properties(Install.ConsumerProjectBuilds PROPERTIES TIMEOUT 300)
endif()

# reconstruct: the optional Open3D component (issue 9). A binary of its own, so the main suite
# neither loads libOpen3D (about a hundred shared libraries) in each of its test processes nor
# depends on it; tests named Reconstruct.*.
if(TARGET rgbdhand_reconstruct)
  add_executable(rgbdhand_reconstruct_tests reconstruct_test.cpp support/temp_dir.cpp support/cli_runner.cpp)
  target_link_libraries(rgbdhand_reconstruct_tests PRIVATE rgbdhand_reconstruct rgbdhand rgbdhand_io
    GTest::gtest_main opencv_imgcodecs)
  target_include_directories(rgbdhand_reconstruct_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(rgbdhand_reconstruct_tests PRIVATE RGBDHAND_HAVE_OPEN3D=1
    RGBDHAND_CLI_PATH="$<TARGET_FILE:rgbdhand_cli>")
  if(TARGET rgbdhand_cli)
    add_dependencies(rgbdhand_reconstruct_tests rgbdhand_cli)
  endif()
  rgbdhand_warnings(rgbdhand_reconstruct_tests)
  # Open3D parallelises with OpenMP, whose threads spin while they wait: with ctest -j on two cores
  # that made each frame ten times slower (docs/reconstruct.md). Passive waiting costs nothing here.
  gtest_discover_tests(rgbdhand_reconstruct_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")
endif()
