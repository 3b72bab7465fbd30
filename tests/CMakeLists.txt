# Tests: unit tests per module (tests/<module>/), conformance and command-line tests,
# fuzz targets (tests/fuzz) and benchmarks (tests/bench).
if(FERI_FUZZ)
  add_subdirectory(fuzz)
  return()
endif()

find_package(GTest REQUIRED)
include(GoogleTest)

# Where tests find the project's own vectors, the shared conformance files (optional:
# tests skip with a message when ../shared is absent) and the built feri command.
set(FERI_TEST_DEFINES
  FERI_TEST_VECTORS="${CMAKE_CURRENT_SOURCE_DIR}/vectors"
  FERI_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
  FERI_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples"
  FERI_SPEC_DIR="${PROJECT_SOURCE_DIR}/spec")

# feri_test(<name> SOURCES ... LIBS ... [TIMEOUT seconds] [LABELS quick|slow]): one gtest
# executable, its tests registered in ctest with the labels, each allowed TIMEOUT seconds
# (default 600). `slow` marks tests that render, fit or track real photos and videos end to
# end (the closed loops among them); `ctest -L quick` runs the rest.
# FERI_BIN names the built feri command (built by the same `ninja` run; no target dependency,
# so a library test builds without the whole command).
function(feri_test name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 600)
  endif()
  add_executable(${name} ${T_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE ${FERI_TEST_DEFINES} FERI_BIN="$<TARGET_FILE:feri>")
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest_main feri_warnings)
  set(props TIMEOUT ${T_TIMEOUT})
  if(T_LABELS)
    list(APPEND props LABELS "${T_LABELS}")
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ${props})
endfunction()

file(GLOB test_dirs LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(d IN LISTS test_dirs)
  get_filename_component(n ${d} NAME)
  if(IS_DIRECTORY ${d} AND EXISTS ${d}/CMakeLists.txt AND NOT n STREQUAL "fuzz" AND NOT n STREQUAL "bench")
    add_subdirectory(${n})
  endif()
endforeach()
if(FERI_BENCH)
  add_subdirectory(bench)
endif()
