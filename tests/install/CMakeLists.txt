# The install as other programs use it: a consumer built against `cmake --install` output
# (find_package(feri) and pkg-config feri-fap), and the .deb unpacked and run. Not in the
# sanitizer build: a package of instrumented programs proves nothing more, at CI's cost.
if(FERI_SANITIZE)
  return()
endif()
add_test(NAME Install.ConsumerBuildsWithFindPackageAndPkgConfig
  COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR} -DSCRATCH=${CMAKE_CURRENT_BINARY_DIR}/consumer-scratch
          -DCONSUMER=${CMAKE_CURRENT_SOURCE_DIR}/consumer -DCXX=${CMAKE_CXX_COMPILER}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer_test.cmake)
add_test(NAME Install.DebInstallsAndRuns
  COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR} -DSCRATCH=${CMAKE_CURRENT_BINARY_DIR}/deb-scratch
          -DVERSION=${PROJECT_VERSION} -P ${CMAKE_CURRENT_SOURCE_DIR}/deb_test.cmake)
set_tests_properties(Install.ConsumerBuildsWithFindPackageAndPkgConfig Install.DebInstallsAndRuns
  PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE LABELS slow)
