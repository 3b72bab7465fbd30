# cmake -DBUILD=... -DSCRATCH=... -DCONSUMER=... -DCXX=... -P consumer_test.cmake
include(${CMAKE_CURRENT_LIST_DIR}/run.cmake)

file(REMOVE_RECURSE ${SCRATCH})
set(prefix ${SCRATCH}/prefix)
run(${CMAKE_COMMAND} --install ${BUILD} --prefix ${prefix})
foreach(f bin/feri bin/feri-media include/fap/fap.h include/render/video.h share/feri/spec/face-mesh-template.json)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "the install lacks ${f}")
  endif()
endforeach()

# find_package(feri): feri::fap and feri::render.
run(${CMAKE_COMMAND} -S ${CONSUMER} -B ${SCRATCH}/build -G Ninja -DCMAKE_BUILD_TYPE=Release
    -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_PREFIX_PATH=${prefix})
run(${CMAKE_COMMAND} --build ${SCRATCH}/build)
run(${SCRATCH}/build/consumer)
if(NOT out STREQUAL "fap 25 frames/s, 1 frame, FAP 3 = 120; video kinds 7\n")
  message(FATAL_ERROR "the consumer printed: ${out}")
endif()

# pkg-config feri-fap, with the compiler alone: fap/fap.h is standard C++ only.
set(ENV{PKG_CONFIG_PATH} "")
file(GLOB_RECURSE pc ${prefix}/*/feri-fap.pc)
get_filename_component(pcdir "${pc}" DIRECTORY)
set(ENV{PKG_CONFIG_PATH} ${pcdir})
run(pkg-config --cflags --libs feri-fap)
separate_arguments(flags UNIX_COMMAND "${out}")
run(${CXX} ${CONSUMER}/fap_only.cpp ${flags} -o ${SCRATCH}/fap_only)
run(${SCRATCH}/fap_only)
if(NOT out STREQUAL "25/1\n")
  message(FATAL_ERROR "the pkg-config consumer printed: ${out}")
endif()
file(REMOVE_RECURSE ${SCRATCH})
