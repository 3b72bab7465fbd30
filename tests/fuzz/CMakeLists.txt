# libFuzzer targets (configure with CC=clang CXX=clang++ -DFERI_FUZZ=ON; the top level adds
# -fsanitize=fuzzer-no-link,address,undefined to every compile). Run, e.g.:
#   build-fuzz/tests/fuzz/fuzz_fap_reader -max_total_time=60 tests/fuzz/corpus tests/vectors
# (.ci/run runs every fuzz_* target so, each on the same seeds).
add_executable(fuzz_fap_reader fuzz_fap_reader.cpp)
target_link_libraries(fuzz_fap_reader PRIVATE fap feri_warnings)
target_link_options(fuzz_fap_reader PRIVATE -fsanitize=fuzzer)
# The wrinkle model and face model files users hand to `feri render`.
add_executable(fuzz_wrinkle_model fuzz_wrinkle_model.cpp)
target_link_libraries(fuzz_wrinkle_model PRIVATE feri_model feri_warnings)
target_link_options(fuzz_wrinkle_model PRIVATE -fsanitize=fuzzer)
add_executable(fuzz_face_model fuzz_face_model.cpp)
target_link_libraries(fuzz_face_model PRIVATE feri_render feri_warnings)
target_link_options(fuzz_face_model PRIVATE -fsanitize=fuzzer)
# The FBA bitstream decoder (`feri dump/info/check/convert/render` on .fba files).
add_executable(fuzz_fba_decoder fuzz_fba_decoder.cpp)
target_link_libraries(fuzz_fba_decoder PRIVATE fap feri_warnings)
target_link_options(fuzz_fba_decoder PRIVATE -fsanitize=fuzzer)
# The photo reader (`feri fit`, `render --photo`): every still-image format OpenImageIO reads.
add_executable(fuzz_image_reader fuzz_image_reader.cpp)
target_link_libraries(fuzz_image_reader PRIVATE feri_render feri_warnings)
target_link_options(fuzz_image_reader PRIVATE -fsanitize=fuzzer)
