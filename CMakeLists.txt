cmake_minimum_required(VERSION 3.25)
project(feri VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(FERI_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FERI_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(FERI_TESTS "Build the tests" ON)
option(FERI_BENCH "Build the benchmarks" ON)

# Warnings apply to our targets only (feri_warnings), never to third-party headers.
add_library(feri_warnings INTERFACE)
target_compile_options(feri_warnings INTERFACE -Wall -Wextra)

if(FERI_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(FERI_FUZZ)
  # Undefined behaviour stops the run as a crash would (libFuzzer keeps the input), as in
  # the sanitizer build: reported and carried on, it did not fail CI.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)

add_subdirectory(fap)
# The fuzz build has the libraries whose parsers it fuzzes, not the command.
add_subdirectory(render)
add_subdirectory(feri)
if(NOT FERI_FUZZ)
  add_subdirectory(tools)
endif()
if(NOT FERI_FUZZ)
  include(cmake/install.cmake)
endif()
if(FERI_TESTS OR FERI_FUZZ)
  enable_testing()
  add_subdirectory(tests)
endif()
