find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)

add_executable(rgbdhand_cli
  main.cpp
  common.cpp
  progress.cpp
  cmd_info.cpp
  cmd_cloud.cpp
  cmd_fill_holes.cpp
  cmd_register.cpp
  cmd_calibration.cpp
  cmd_view.cpp
  # synth: cmd_synth.cpp (issue 3)
  cmd_synth.cpp
  # skin: cmd_skin.cpp and friends (issue 4)
  cmd_parents.cpp
  cmd_skin.cpp
  # segmentation: cmd_segment.cpp and friends (issue 5)
  cmd_segment.cpp
  # pointing: cmd_pointing.cpp (issue 7)
  cmd_pointing.cpp
  # gestures: cmd_gesture.cpp and friends (issue 6)
  cmd_gesture.cpp
  # run: cmd_run.cpp (issue 8)
  cmd_run.cpp
  # objects: cmd_objects.cpp (train objects, eval objects), cmd_reconstruct.cpp (issue 9)
  cmd_objects.cpp
  cmd_reconstruct.cpp
  # skeleton: cmd_skeleton.cpp (eval skeleton, issue 11)
  cmd_skeleton.cpp
)
set_target_properties(rgbdhand_cli PROPERTIES OUTPUT_NAME rgbdhand RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_link_libraries(rgbdhand_cli PRIVATE rgbdhand rgbdhand_io CLI11::CLI11 nlohmann_json::nlohmann_json)
# run: TBB across frames, cv::VideoWriter (issue 8)
find_package(TBB CONFIG REQUIRED)
target_link_libraries(rgbdhand_cli PRIVATE TBB::tbb opencv_videoio opencv_imgcodecs)
target_compile_definitions(rgbdhand_cli PRIVATE RGBDHAND_VERSION="${PROJECT_VERSION}")
rgbdhand_warnings(rgbdhand_cli)
install(TARGETS rgbdhand_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# reconstruct: the optional Open3D component (issue 9); without it `rgbdhand reconstruct` says so
if(TARGET rgbdhand_reconstruct)
  target_link_libraries(rgbdhand_cli PRIVATE rgbdhand_reconstruct)
  target_compile_definitions(rgbdhand_cli PRIVATE RGBDHAND_HAVE_OPEN3D=1)
endif()
