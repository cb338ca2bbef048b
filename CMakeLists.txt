cmake_minimum_required(VERSION 3.25)
project(lidvel VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs video calib3d dnn)
# PCL's config finds VTK, whose targets reference MPI::MPI_C on Debian 12.
find_package(MPI QUIET COMPONENTS C)
find_package(PCL REQUIRED COMPONENTS common io search kdtree segmentation)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(TBB REQUIRED)
find_package(nanoflann REQUIRED)
find_package(Boost REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)

# The core: one folder a pipeline stage (SPEC §3). PCL is confined to the two files that need it
# (io/pcd.cpp, detect/cluster_pcl.cpp) so that the heavy headers compile in few translation units.
file(GLOB CORE_SOURCES CONFIGURE_DEPENDS
  src/common/*.cpp src/geometry/*.cpp src/ego/*.cpp src/detect/*.cpp src/velocity/*.cpp
  src/fusion/*.cpp src/track/*.cpp src/undistort/*.cpp src/eval/*.cpp src/sim/*.cpp
  src/io/*.cpp src/pipeline/*.cpp)
add_library(lidvel_core STATIC ${CORE_SOURCES})
target_include_directories(lidvel_core PUBLIC src)
target_compile_definitions(lidvel_core PUBLIC LIDVEL_VERSION="${PROJECT_VERSION}")
target_link_libraries(lidvel_core PUBLIC
  Eigen3::Eigen Ceres::ceres ${OpenCV_LIBS} yaml-cpp spdlog::spdlog fmt::fmt
  nlohmann_json::nlohmann_json TBB::tbb nanoflann::nanoflann Boost::boost)
target_include_directories(lidvel_core PUBLIC ${OpenCV_INCLUDE_DIRS})
target_include_directories(lidvel_core PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(lidvel_core PRIVATE ${PCL_LIBRARIES})

add_executable(lidvel apps/lidvel.cpp)
target_link_libraries(lidvel PRIVATE lidvel_core CLI11::CLI11)

enable_testing()
file(GLOB TEST_SOURCES CONFIGURE_DEPENDS tests/*.cpp)
add_executable(lidvel_tests ${TEST_SOURCES})
target_link_libraries(lidvel_tests PRIVATE lidvel_core GTest::gtest GTest::gtest_main)
target_compile_definitions(lidvel_tests PRIVATE
  LIDVEL_SOURCE_DIR="${CMAKE_SOURCE_DIR}" LIDVEL_BINARY="$<TARGET_FILE:lidvel>")
add_dependencies(lidvel_tests lidvel)
include(GoogleTest)
gtest_discover_tests(lidvel_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)

file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS bench/*.cpp)
add_executable(lidvel_bench ${BENCH_SOURCES})
target_link_libraries(lidvel_bench PRIVATE lidvel_core benchmark::benchmark)
