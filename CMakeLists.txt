cmake_minimum_required(VERSION 3.22)
project(rgbdhand VERSION 0.1.0 DESCRIPTION "Hands from RGB-D frames" LANGUAGES CXX)

# ---- Options (all project options live here, one line each) ---------------------------------
option(RGBDHAND_BUILD_TESTS "Build the GoogleTest suite and register it with ctest" ${PROJECT_IS_TOP_LEVEL})
option(RGBDHAND_BUILD_BENCHMARKS "Build the Google Benchmark binary bench/rgbdhand_bench" OFF)
option(RGBDHAND_BUILD_APPS "Build the rgbdhand command-line tool" ON)
option(RGBDHAND_WERROR "Treat compiler warnings in our own targets as errors" OFF)
option(RGBDHAND_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (needs clang: CXX=clang++)" OFF)
set(RGBDHAND_SANITIZE "" CACHE STRING "Build everything with these sanitizers, e.g. address,undefined (make sanitize)")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# ---- Sanitizers and fuzzing (reliability, issue 10) ------------------------------------------
# Applied to every target of the project, so the library, the CLI and the tests are all checked.
# UndefinedBehaviorSanitizer aborts on the first report (-fno-sanitize-recover) so that ctest sees it.
if(RGBDHAND_SANITIZE)
  add_compile_options(-fsanitize=${RGBDHAND_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${RGBDHAND_SANITIZE})
endif()
if(RGBDHAND_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "RGBDHAND_BUILD_FUZZERS needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # Library code is instrumented for coverage; only the fuzz executables link libFuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# ---- Dependencies (Debian packages; see ../shared/DEPENDENCIES.md) ---------------------------
set(RGBDHAND_OPENCV_CORE_COMPONENTS core imgproc calib3d rgbd ml)
find_package(OpenCV 4.6 REQUIRED COMPONENTS ${RGBDHAND_OPENCV_CORE_COMPONENTS} imgcodecs objdetect video videoio)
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
  src/object_category.cpp
  src/body_joint.cpp
  src/skeleton_eval.cpp  # skeleton: scoring against synthetic ground truth (issue 11)
  # synth: src/synth/*.cpp files, listed one per line (issue 3)
  src/synth/geometry.cpp
  src/synth/render.cpp
  src/synth/hand_model.cpp
  src/synth/person.cpp
  src/synth/sequence.cpp
  src/synth/objects.cpp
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
  src/internal/kernels.cpp
  src/segmentation/hands.cpp
  src/segmentation/color_rim.cpp
  # pointing: pointing rays, planes, hand states (issue 7)
  src/pointing.cpp
  # gestures: src/gesture/*.cpp files, one per line (issue 6)
  src/gesture/features.cpp
  src/gesture/femd.cpp
  src/gesture/moments.cpp
  src/gesture/tree.cpp
  src/gesture/classifier.cpp
  # tracking: hand tracking (issue 8)
  # objects: src/objects/*.cpp files, one per line (issue 9)
  src/objects/segment.cpp
  src/objects/features.cpp
  src/objects/classifier.cpp
  # skeleton: src/skeleton/*.cpp, upper-body skeletons from depth (issue 11)
  src/skeleton/skeleton.cpp
  src/tracking/tracker.cpp
  src/tracking/tracking_eval.cpp
)
add_library(rgbdhand::rgbdhand ALIAS rgbdhand)
# Per-pixel kernels: -O3 for loop vectorisation, and -fno-trapping-math so that the compiler may
# turn float compare-and-select into SIMD masks (we never rely on floating-point exceptions).
# Neither changes results: no fast-math reassociation.
set_source_files_properties(src/registration.cpp src/depth.cpp PROPERTIES COMPILE_OPTIONS "-O3;-fno-trapping-math")
set_source_files_properties(src/skin/detector.cpp src/skin/training.cpp PROPERTIES COMPILE_OPTIONS "-O3")  # skin (issue 4)
# The segmentation's full-frame first pass (people, plane removal): its per-pixel loops vectorise at
# -O3 (issue 8, throughput). Same IEEE arithmetic, so the same results.
set_source_files_properties(src/segmentation/people.cpp PROPERTIES COMPILE_OPTIONS "-O3;-fno-trapping-math")
# The kernels' clones (src/internal/simd.h): the AVX-512 target brings FMA with it, so contraction is
# off (every clone computes the same IEEE operations), and its loops use the full 512-bit vectors.
set_source_files_properties(src/internal/kernels.cpp
                            PROPERTIES COMPILE_OPTIONS "-O3;-fno-trapping-math;-ffp-contract=off;-mprefer-vector-width=512")
# And the per-person and per-hand loops (candidate search, arm exclusion, hand shape, the RANSAC
# plane for pointing hits), for the same reason.
set_source_files_properties(src/segmentation/hands.cpp src/segmentation/color_rim.cpp src/hand_shape.cpp src/pointing.cpp
                            PROPERTIES COMPILE_OPTIONS "-O3;-fno-trapping-math")
target_include_directories(rgbdhand PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_features(rgbdhand PUBLIC cxx_std_20)
target_link_libraries(rgbdhand PUBLIC opencv_core opencv_imgproc opencv_ml PRIVATE opencv_calib3d opencv_rgbd Eigen3::Eigen)
set_target_properties(rgbdhand PROPERTIES POSITION_INDEPENDENT_CODE ON)
rgbdhand_warnings(rgbdhand)
# tracking: cv::KalmanFilter lives in opencv_video (issue 8)
target_link_libraries(rgbdhand PRIVATE opencv_video)

# ---- Library: files and recordings -----------------------------------------------------------
add_library(rgbdhand_io
  src/io/atomic_file.cpp
  src/io/image_io.cpp
  src/io/file_storage_check.cpp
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
  # objects: object model files (issue 9)
  src/io/object_model_io.cpp
  # skeleton: the Haar upper-body cascade loader (issue 11)
  src/io/skeleton_io.cpp
  # tracking: tracking JSON (issue 8)
  src/io/tracking_json.cpp
  # run: the pipeline, its YAML config, JSON lines and overlays (issue 8)
  src/pipeline/pipeline.cpp
  src/pipeline/overlay.cpp
  src/io/pipeline_config_io.cpp
  src/io/frame_result_json.cpp
  # sources: frame sources, bags, cameras (issue 8)
  src/io/frame_source.cpp
  src/io/rosbag_source.cpp
  src/io/rosbag_impl.cpp
  src/io/freenect_source.cpp
  src/io/openni2_source.cpp
)
add_library(rgbdhand::io ALIAS rgbdhand_io)
set_target_properties(rgbdhand_io PROPERTIES EXPORT_NAME io POSITION_INDEPENDENT_CODE ON)
target_include_directories(rgbdhand_io PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(rgbdhand_io PUBLIC rgbdhand PRIVATE opencv_imgcodecs opencv_objdetect nlohmann_json::nlohmann_json)
rgbdhand_warnings(rgbdhand_io)
# sources: optional frame-source components (issue 8). Each is on when its Debian package is found
# (RGBDHAND_WITH_<X>=AUTO), required with ON (configure fails without it) or left out with OFF.
# They are linked PRIVATE by absolute library path rather than through imported targets, so the
# exported static rgbdhand::io lists plain paths in $<LINK_ONLY:...> and the installed package
# config needs no find_dependency for them.
set(RGBDHAND_WITH_ROSBAG AUTO CACHE STRING "ROS 1 bag input (librosbag-storage-dev libsensor-msgs-dev): AUTO, ON or OFF")
set(RGBDHAND_WITH_FREENECT AUTO CACHE STRING "Kinect v1 input through libfreenect (libfreenect-dev): AUTO, ON or OFF")
set(RGBDHAND_WITH_OPENNI2 AUTO CACHE STRING "OpenNI2 camera and .oni input (libopenni2-dev): AUTO, ON or OFF")
find_package(PkgConfig QUIET)
if(NOT RGBDHAND_WITH_ROSBAG STREQUAL "OFF")
  # rosbag_storage's config runs python3 -c "import ament_package": pass -DPython3_EXECUTABLE=/usr/bin/python3.
  find_package(rosbag_storage QUIET)
  find_package(sensor_msgs QUIET)
endif()
if(rosbag_storage_FOUND AND sensor_msgs_FOUND)
  target_include_directories(rgbdhand_io SYSTEM PRIVATE ${rosbag_storage_INCLUDE_DIRS} ${sensor_msgs_INCLUDE_DIRS})
  target_link_libraries(rgbdhand_io PRIVATE ${rosbag_storage_LIBRARIES} ${sensor_msgs_LIBRARIES})
  target_compile_definitions(rgbdhand_io PRIVATE RGBDHAND_HAVE_ROSBAG=1)
  # ROS 1 message headers use std::allocator<void>::rebind, removed in C++20: this one file is C++17.
  set_source_files_properties(src/io/rosbag_impl.cpp PROPERTIES COMPILE_OPTIONS "-std=gnu++17")
  message(STATUS "rgbdhand: ROS bag input: yes (rosbag_storage ${rosbag_storage_VERSION})")
elseif(RGBDHAND_WITH_ROSBAG STREQUAL "ON")
  message(FATAL_ERROR "RGBDHAND_WITH_ROSBAG=ON but rosbag_storage/sensor_msgs were not found: apt-get install librosbag-storage-dev libsensor-msgs-dev (and pass -DPython3_EXECUTABLE=/usr/bin/python3)")
else()
  message(STATUS "rgbdhand: ROS bag input: no (install librosbag-storage-dev libsensor-msgs-dev)")
endif()
foreach(_rgbdhand_dev FREENECT OPENNI2)
  if(_rgbdhand_dev STREQUAL "FREENECT")
    set(_rgbdhand_pc libfreenect)
    set(_rgbdhand_deb libfreenect-dev)
  else()
    set(_rgbdhand_pc libopenni2)
    set(_rgbdhand_deb libopenni2-dev)
  endif()
  if(PkgConfig_FOUND AND NOT RGBDHAND_WITH_${_rgbdhand_dev} STREQUAL "OFF")
    pkg_check_modules(RGBDHAND_${_rgbdhand_dev} QUIET ${_rgbdhand_pc})
  endif()
  if(RGBDHAND_${_rgbdhand_dev}_FOUND)
    target_include_directories(rgbdhand_io SYSTEM PRIVATE ${RGBDHAND_${_rgbdhand_dev}_INCLUDE_DIRS})
    target_link_libraries(rgbdhand_io PRIVATE ${RGBDHAND_${_rgbdhand_dev}_LINK_LIBRARIES})
    target_compile_definitions(rgbdhand_io PRIVATE RGBDHAND_HAVE_${_rgbdhand_dev}=1)
    message(STATUS "rgbdhand: ${_rgbdhand_pc} camera input: yes (${RGBDHAND_${_rgbdhand_dev}_VERSION})")
  elseif(RGBDHAND_WITH_${_rgbdhand_dev} STREQUAL "ON")
    message(FATAL_ERROR "RGBDHAND_WITH_${_rgbdhand_dev}=ON but pkg-config cannot find ${_rgbdhand_pc}: apt-get install ${_rgbdhand_deb}")
  else()
    message(STATUS "rgbdhand: ${_rgbdhand_pc} camera input: no (install ${_rgbdhand_deb})")
  endif()
endforeach()
# run: YAML configuration (issue 8)
find_package(yaml-cpp CONFIG REQUIRED)
target_link_libraries(rgbdhand_io PRIVATE yaml-cpp)

# ---- reconstruct: optional Open3D component (issue 9, part 3; docs/reconstruct.md) -----------
# rgbdhand_reconstruct (rgbdhand::reconstruct): a held object fused over a sequence into one model
# with Open3D's ScalableTSDFVolume (OpenCV's kinfu is disabled in Debian's build). Built when
# find_package(Open3D CONFIG) finds libopen3d-dev (RGBDHAND_WITH_OPEN3D=AUTO), required with ON,
# left out with OFF. Only src/reconstruct/object_fusion.cpp sees Open3D's headers; they come in
# through the imported target, i.e. as SYSTEM includes, so our -Werror never fires on them. Like the
# optional inputs above, the installed package links Open3D (and fmt, which its headers use) by
# absolute path, so rgbdhandConfig.cmake needs no find_dependency(Open3D). Users of the library
# (the CLI, its tests) get RGBDHAND_HAVE_OPEN3D=1 on their own targets, where they link it.
set(RGBDHAND_WITH_OPEN3D AUTO CACHE STRING "Object fusion (rgbdhand reconstruct) through Open3D (libopen3d-dev): AUTO, ON or OFF")
set_property(CACHE RGBDHAND_WITH_OPEN3D PROPERTY STRINGS AUTO ON OFF)
if(NOT RGBDHAND_WITH_OPEN3D STREQUAL "OFF")
  find_package(Open3D CONFIG QUIET)
endif()
if(Open3D_FOUND AND TARGET Open3D::Open3D)
  add_library(rgbdhand_reconstruct src/reconstruct/object_fusion.cpp)
  add_library(rgbdhand::reconstruct ALIAS rgbdhand_reconstruct)
  set_target_properties(rgbdhand_reconstruct PROPERTIES EXPORT_NAME reconstruct POSITION_INDEPENDENT_CODE ON)
  target_include_directories(rgbdhand_reconstruct PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_include_directories(rgbdhand_reconstruct SYSTEM PRIVATE ${Open3D_INCLUDE_DIRS})
  get_target_property(_rgbdhand_open3d_lib Open3D::Open3D LOCATION)
  set(_rgbdhand_open3d_libs ${_rgbdhand_open3d_lib})
  if(TARGET fmt::fmt)
    get_target_property(_rgbdhand_fmt_type fmt::fmt TYPE)
    if(NOT _rgbdhand_fmt_type STREQUAL "INTERFACE_LIBRARY")
      get_target_property(_rgbdhand_fmt_lib fmt::fmt LOCATION)
      list(APPEND _rgbdhand_open3d_libs ${_rgbdhand_fmt_lib})
    endif()
  endif()
  target_link_libraries(rgbdhand_reconstruct
    PUBLIC rgbdhand
    PRIVATE rgbdhand_io Eigen3::Eigen $<BUILD_INTERFACE:Open3D::Open3D>)
  foreach(_rgbdhand_lib IN LISTS _rgbdhand_open3d_libs)
    target_link_libraries(rgbdhand_reconstruct INTERFACE $<INSTALL_INTERFACE:${_rgbdhand_lib}>)
  endforeach()
  rgbdhand_warnings(rgbdhand_reconstruct)
  install(TARGETS rgbdhand_reconstruct EXPORT rgbdhandTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  message(STATUS "rgbdhand: object fusion (reconstruct): yes (Open3D ${Open3D_VERSION})")
elseif(RGBDHAND_WITH_OPEN3D STREQUAL "ON")
  message(FATAL_ERROR "RGBDHAND_WITH_OPEN3D=ON but Open3D was not found: apt-get install libopen3d-dev")
else()
  message(STATUS "rgbdhand: object fusion (reconstruct): no (install libopen3d-dev)")
endif()
# ---- end of reconstruct block ----------------------------------------------------------------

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
if(RGBDHAND_BUILD_FUZZERS)
  add_subdirectory(fuzz)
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
