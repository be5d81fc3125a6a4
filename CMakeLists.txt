cmake_minimum_required(VERSION 3.22)
project(rgbdhand VERSION 0.1.0 DESCRIPTION "Hands from RGB-D frames" LANGUAGES CXX)

# ---- Options (all project options live here, one line each) ---------------------------------
option(RGBDHAND_BUILD_TESTS "Build the GoogleTest suite and register it with ctest" ${PROJECT_IS_TOP_LEVEL})
option(RGBDHAND_BUILD_BENCHMARKS "Build the Google Benchmark binary bench/rgbdhand_bench" OFF)
option(RGBDHAND_BUILD_APPS "Build the rgbdhand command-line tool" ON)
option(RGBDHAND_WERROR "Treat compiler warnings in our own targets as errors" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# ---- Dependencies (Debian packages; see ../shared/DEPENDENCIES.md) ---------------------------
set(RGBDHAND_OPENCV_CORE_COMPONENTS core imgproc calib3d rgbd ml)
find_package(OpenCV 4.6 REQUIRED COMPONENTS ${RGBDHAND_OPENCV_CORE_COMPONENTS} imgcodecs objdetect)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 CONFIG REQUIRED)

# ---- Warnings for our own targets only -------------------------------------------------------
# -Wconversion is left out on purpose: cv::Mat's int-based API makes it flag nearly every index
# computation, and the noise would hide the warnings that matter. -Wmissing-field-initializers is
# switched off because GCC 12 flags every designated initializer that leaves out a member with a
# default (`Params{.x = 1}`), which is exactly how our Params structs are meant to be used.
function(rgbdhand_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wno-missing-field-initializers)
  if(RGBDHAND_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# ---- Library: algorithms (no file, device or window access) ----------------------------------
add_library(rgbdhand
  src/camera.cpp
  src/registration.cpp
  src/depth.cpp
  src/kinect.cpp
  src/error.cpp
  src/pairing.cpp
  # synth: src/synth/*.cpp files, listed one per line (issue 3)
  src/synth/geometry.cpp
  src/synth/render.cpp
  src/synth/hand_model.cpp
  src/synth/person.cpp
  src/synth/sequence.cpp
  # skin: src/skin/*.cpp files, one per line (issue 4)
  src/skin/formulas.cpp
  src/skin/detector.cpp
  src/skin/training.cpp
  # hands: the hand result and its shape (issue 5)
  src/hand.cpp
  src/hand_shape.cpp
  # segmentation: src/segmentation/*.cpp files, one per line (issue 5)
  src/segmentation/segmentation.cpp
  src/segmentation/people.cpp
  src/segmentation/hands.cpp
  # pointing: pointing rays, planes, hand states (issue 7)
  src/pointing.cpp
  # gestures: src/gesture/*.cpp files, one per line (issue 6)
  src/gesture/features.cpp
  src/gesture/femd.cpp
  src/gesture/moments.cpp
  src/gesture/tree.cpp
  src/gesture/classifier.cpp
)
add_library(rgbdhand::rgbdhand ALIAS rgbdhand)
# Per-pixel kernels: -O3 for loop vectorisation, and -fno-trapping-math so that the compiler may
# turn float compare-and-select into SIMD masks (we never rely on floating-point exceptions).
# Neither changes results: no fast-math reassociation.
set_source_files_properties(src/registration.cpp src/depth.cpp PROPERTIES COMPILE_OPTIONS "-O3;-fno-trapping-math")
set_source_files_properties(src/skin/detector.cpp src/skin/training.cpp PROPERTIES COMPILE_OPTIONS "-O3")  # skin (issue 4)
target_include_directories(rgbdhand PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_features(rgbdhand PUBLIC cxx_std_20)
target_link_libraries(rgbdhand PUBLIC opencv_core opencv_imgproc opencv_ml PRIVATE opencv_calib3d opencv_rgbd Eigen3::Eigen)
set_target_properties(rgbdhand PROPERTIES POSITION_INDEPENDENT_CODE ON)
rgbdhand_warnings(rgbdhand)

# ---- Library: files and recordings -----------------------------------------------------------
add_library(rgbdhand_io
  src/io/atomic_file.cpp
  src/io/image_io.cpp
  src/io/calibration_io.cpp
  src/io/ply.cpp
  src/io/recording.cpp
  # synth: src/io/ground_truth_io.cpp (issue 3)
  src/io/ground_truth_io.cpp
  # skin: src/io/*.cpp files for skin models/manifests (issue 4)
  src/io/skin_io.cpp
  # gestures: gesture manifests (issues 5, 6)
  src/io/gesture_manifest.cpp
  # segmentation: src/io/*.cpp for hand results (issue 5)
  src/io/hand_json.cpp
  # gestures: src/io/*.cpp for gesture models (issue 6)
  src/io/gesture_model_io.cpp
)
add_library(rgbdhand::io ALIAS rgbdhand_io)
set_target_properties(rgbdhand_io PROPERTIES EXPORT_NAME io POSITION_INDEPENDENT_CODE ON)
target_include_directories(rgbdhand_io PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(rgbdhand_io PUBLIC rgbdhand PRIVATE opencv_imgcodecs opencv_objdetect nlohmann_json::nlohmann_json)
rgbdhand_warnings(rgbdhand_io)

# ---- Command-line tool -----------------------------------------------------------------------
if(RGBDHAND_BUILD_APPS)
  add_subdirectory(apps/rgbdhand)
endif()

# ---- Tests and benchmarks --------------------------------------------------------------------
if(RGBDHAND_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(RGBDHAND_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

# ---- Install and package export --------------------------------------------------------------
install(TARGETS rgbdhand rgbdhand_io EXPORT rgbdhandTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/rgbdhand DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT rgbdhandTargets NAMESPACE rgbdhand:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/rgbdhand)
configure_package_config_file(cmake/rgbdhandConfig.cmake.in
  ${PROJECT_BINARY_DIR}/rgbdhandConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/rgbdhand)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/rgbdhandConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/rgbdhandConfig.cmake ${PROJECT_BINARY_DIR}/rgbdhandConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/rgbdhand)
