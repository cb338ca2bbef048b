# libFuzzer targets for lidvel's readers (issue 15), built with Debian's clang in their own build
# directory (`make fuzz`): libFuzzer + ASan + UBSan on the reader sources only, not the whole core,
# so that the build stays short; the libraries the readers link are the system's.
cmake_minimum_required(VERSION 3.25)
project(lidvel_fuzz LANGUAGES C CXX)   # C: PCL's VTK needs MPI::MPI_C
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "libFuzzer needs clang: configure with CXX=clang++")
endif()
set(ROOT ${CMAKE_CURRENT_SOURCE_DIR}/..)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
find_package(MPI QUIET COMPONENTS C)
find_package(PCL REQUIRED COMPONENTS common io)
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(spdlog REQUIRED)

set(SAN -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
# The readers and what they call; pcd.cpp (the writer) and run_output.cpp come along because the
# reading functions share their translation units with writers.
add_library(fuzz_core STATIC
  ${ROOT}/src/io/pcd_read.cpp ${ROOT}/src/io/pcd.cpp ${ROOT}/src/io/files.cpp ${ROOT}/src/io/csv.cpp
  ${ROOT}/src/io/dataset.cpp ${ROOT}/src/io/yaml_util.cpp ${ROOT}/src/io/scenario_yaml.cpp
  ${ROOT}/src/io/detections_yaml.cpp ${ROOT}/src/io/run_output.cpp
  ${ROOT}/src/geometry/so3.cpp ${ROOT}/src/geometry/pose_stream.cpp ${ROOT}/src/geometry/box.cpp
  ${ROOT}/src/sim/scan_pattern.cpp ${ROOT}/src/detect/detection2d.cpp ${ROOT}/src/geometry/assignment.cpp
  ${ROOT}/src/pipeline/options.cpp ${ROOT}/src/io/options_yaml.cpp ${ROOT}/src/io/options_file.cpp ${ROOT}/src/common/interrupt.cpp
  ${ROOT}/src/io/kitti_raw.cpp ${ROOT}/src/io/published_layout.cpp ${ROOT}/src/detect/file_detector.cpp)
target_include_directories(fuzz_core PUBLIC ${ROOT}/src ${OpenCV_INCLUDE_DIRS})
target_include_directories(fuzz_core PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_options(fuzz_core PUBLIC ${SAN} -g -O1)
target_compile_options(fuzz_core PRIVATE -fsanitize=fuzzer-no-link)
target_link_libraries(fuzz_core PUBLIC Eigen3::Eigen ${OpenCV_LIBS} yaml-cpp fmt::fmt nlohmann_json::nlohmann_json spdlog::spdlog ${PCL_LIBRARIES})

foreach(t pcd csv scenario dataset config detections kitti)
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_${t} PRIVATE fuzz_core -fsanitize=fuzzer ${SAN})
endforeach()

# The ROS 1 bag reader: io/bag_reader.cpp (C++17, ROS's headers) and Debian's rosbag_storage, whose
# own code is not instrumented (a system library): findings inside it show as crashes all the same.
include(${ROOT}/cmake/ros_bag.cmake)
find_package(Boost REQUIRED)
# The recording readers both targets share: the frame stream over any recording, the message
# decoders, the ROS 2 reader (MCAP, SQLite3) and its libraries.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ROS2IO REQUIRED IMPORTED_TARGET libzstd liblz4 sqlite3 zlib)
add_library(fuzz_recording STATIC ${ROOT}/src/io/recording_source.cpp ${ROOT}/src/io/ros_messages.cpp ${ROOT}/src/io/ros2_reader.cpp
  ${ROOT}/src/io/mcap.cpp)
target_compile_options(fuzz_recording PRIVATE -fsanitize=fuzzer-no-link)
target_compile_definitions(fuzz_recording PRIVATE LIDVEL_VERSION="fuzz")
target_link_libraries(fuzz_recording PUBLIC fuzz_core PkgConfig::ROS2IO)
add_executable(fuzz_mcap fuzz_mcap.cpp ${ROOT}/src/io/bag_reader.cpp)
target_compile_options(fuzz_mcap PRIVATE -fsanitize=fuzzer)
target_link_libraries(fuzz_mcap PRIVATE fuzz_recording -fsanitize=fuzzer ${SAN} ${ROS_BAG_LIBRARIES} Boost::boost)
add_executable(fuzz_bag fuzz_bag.cpp ${ROOT}/src/io/bag_reader.cpp)
set_source_files_properties(${ROOT}/src/io/bag_reader.cpp PROPERTIES INCLUDE_DIRECTORIES "${LIDVEL_ROSBAG_EXTRA_INCLUDES}" COMPILE_OPTIONS "-std=gnu++17")
target_compile_options(fuzz_bag PRIVATE -fsanitize=fuzzer)
target_link_libraries(fuzz_bag PRIVATE fuzz_recording -fsanitize=fuzzer ${SAN} ${ROS_BAG_LIBRARIES} Boost::boost)
