find_package(benchmark CONFIG REQUIRED)
add_executable(rgbdhand_bench
  main.cpp
  ${PROJECT_SOURCE_DIR}/tests/support/synthetic.cpp
  camera_bench.cpp
  depth_bench.cpp
  # synth: synth_bench.cpp (issue 3)
  synth_bench.cpp
  # skin: skin_bench.cpp (issue 4)
  skin_bench.cpp
  # hands: hand_shape_bench.cpp (issue 5)
  hand_shape_bench.cpp
  # segmentation: segmentation_bench.cpp (issue 5)
  segmentation_bench.cpp
  # pointing: pointing_bench.cpp (issue 7)
  pointing_bench.cpp
  # gestures: gesture_bench.cpp (issue 6)
  gesture_bench.cpp
  # sources: frame_source_bench.cpp (issue 8)
  frame_source_bench.cpp
  # tracking: tracking_bench.cpp (issue 8)
  tracking_bench.cpp
  # run: pipeline_bench.cpp (issue 8)
  pipeline_bench.cpp
  # objects: objects_bench.cpp (issue 9)
  objects_bench.cpp
  # skeleton: skeleton_bench.cpp (issue 11)
  skeleton_bench.cpp
)
# run: the batch benchmark drives TBB directly (issue 8)
find_package(TBB CONFIG REQUIRED)
target_link_libraries(rgbdhand_bench PRIVATE TBB::tbb)
target_link_libraries(rgbdhand_bench PRIVATE rgbdhand rgbdhand_io benchmark::benchmark opencv_rgbd)
target_include_directories(rgbdhand_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
set_target_properties(rgbdhand_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
rgbdhand_warnings(rgbdhand_bench)
# reconstruct: object fusion on Open3D, the optional component (issue 9)
if(TARGET rgbdhand_reconstruct)
  target_sources(rgbdhand_bench PRIVATE reconstruct_bench.cpp)
  target_link_libraries(rgbdhand_bench PRIVATE rgbdhand_reconstruct)
endif()
# run: the result digest, for checking that a speed-up leaves every result as it was (issue 8)
find_package(CLI11 CONFIG REQUIRED)
add_executable(rgbdhand_digest digest.cpp)
target_link_libraries(rgbdhand_digest PRIVATE rgbdhand rgbdhand_io TBB::tbb CLI11::CLI11)
set_target_properties(rgbdhand_digest PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
rgbdhand_warnings(rgbdhand_digest)
