# libFuzzer targets (configure with CC=clang CXX=clang++ -DFERI_FUZZ=ON; the top level adds
# -fsanitize=fuzzer-no-link,address,undefined to every compile). Run, e.g.:
#   build-fuzz/tests/fuzz/fuzz_fap_reader -max_total_time=60 tests/fuzz/corpus tests/vectors
add_executable(fuzz_fap_reader fuzz_fap_reader.cpp)
target_link_libraries(fuzz_fap_reader PRIVATE fap feri_warnings)
target_link_options(fuzz_fap_reader PRIVATE -fsanitize=fuzzer)
