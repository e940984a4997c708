cmake_minimum_required(VERSION 3.18)
project(neuroceril LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(NEUROCERIL_BUILD_TESTS "Build the C++ unit tests (GoogleTest)" ON)
option(NEUROCERIL_NATIVE "Optimise for this machine's CPU (-march=native)" ON)
option(NEUROCERIL_PYTHON "Build the Python module neuroceril_cpp" ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP COMPONENTS CXX)

add_library(nc_engine STATIC
  cpp/src/core.cpp
  cpp/src/spectrum.cpp
  cpp/src/codebook.cpp
  cpp/src/spectral.cpp
  cpp/src/region.cpp
  cpp/src/weights.cpp
  cpp/src/connection.cpp
  cpp/src/events.cpp
  cpp/src/network.cpp
  cpp/src/lockstep.cpp
  cpp/src/symbolic.cpp)
target_include_directories(nc_engine PUBLIC cpp/include)
target_link_libraries(nc_engine PUBLIC Eigen3::Eigen)
target_compile_options(nc_engine PRIVATE -Wall -Wextra)
# Eigen's assertions abort the process; the engine checks its inputs itself and throws.
target_compile_definitions(nc_engine PUBLIC EIGEN_NO_DEBUG)
if(NEUROCERIL_NATIVE)
  target_compile_options(nc_engine PUBLIC -march=native)
endif()
if(OpenMP_CXX_FOUND)
  target_link_libraries(nc_engine PUBLIC OpenMP::OpenMP_CXX)
endif()

if(NEUROCERIL_PYTHON)
  find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(neuroceril_cpp cpp/bindings/module.cpp)
  target_link_libraries(neuroceril_cpp PRIVATE nc_engine)
  install(TARGETS neuroceril_cpp DESTINATION .)
  # The battery's programs and data travel inside the package, so an installed
  # neuroceril works without a source checkout.
  foreach(dir lisp kb demos)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir})
      install(DIRECTORY ${dir}/ DESTINATION neuroceril/data/${dir})
    endif()
  endforeach()
endif()

if(NEUROCERIL_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_executable(engine_tests
    cpp/tests/test_core.cpp
    cpp/tests/test_weights.cpp
    cpp/tests/test_network.cpp
    cpp/tests/test_spectral.cpp
    cpp/tests/test_memory.cpp
    cpp/tests/test_events.cpp)
  target_link_libraries(engine_tests PRIVATE nc_engine GTest::gtest GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(engine_tests)
endif()
