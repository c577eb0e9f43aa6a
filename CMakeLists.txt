# Haze: headless volumetric preview renderer (attenuation function maps) and its service.
cmake_minimum_required(VERSION 3.22)
project(haze LANGUAGES CXX VERSION 0.1.0)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(HAZE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

# Warnings and sanitizers travel on an INTERFACE target, not global flags.
add_library(haze_options INTERFACE)
target_compile_options(haze_options INTERFACE -Wall -Wextra)
if(HAZE_SANITIZE)
  target_compile_options(haze_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(haze_options INTERFACE -fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB /usr/lib/cmake/OpenVDB)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(OpenVDB REQUIRED)
find_package(OpenEXR CONFIG REQUIRED)
find_package(PNG REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(glm REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

include(cmake/Embed.cmake)

add_subdirectory(common)
add_subdirectory(renderer)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(tools)

if(PROJECT_IS_TOP_LEVEL)
  enable_testing()
  add_subdirectory(tests)
  add_subdirectory(bench)
endif()
