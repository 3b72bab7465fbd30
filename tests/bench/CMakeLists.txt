# Benchmarks (Google Benchmark). Run them with `scripts/bench`; figures go in the issue notes.
find_package(benchmark REQUIRED)
function(feri_bench name)
  cmake_parse_arguments(B "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${B_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${B_LIBS} benchmark::benchmark feri_warnings)
endfunction()

feri_bench(bench_fap SOURCES bench_fap.cpp LIBS fap)
feri_bench(bench_warp SOURCES bench_warp.cpp LIBS feri_render)
feri_bench(bench_track SOURCES bench_track.cpp LIBS feri_model)
