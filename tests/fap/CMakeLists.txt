# Unit tests of the fap library, conformance tests (feri dump against ../shared and our own
# vectors in tests/vectors) and end-to-end tests of the feri command line.
find_package(nlohmann_json QUIET)
feri_test(test_fap
  SOURCES test_table.cpp test_rate.cpp test_reader.cpp test_reader_values.cpp test_errors.cpp test_writer.cpp
          test_resolver.cpp test_encoder.cpp test_conformance.cpp test_cli.cpp test_dialects.cpp
  LIBS fap LABELS quick)
if(TARGET nlohmann_json::nlohmann_json)
  target_link_libraries(test_fap PRIVATE nlohmann_json::nlohmann_json)
endif()
# The FBA bitstream codec, its conformance vectors (tests/vectors/fba) and commands.
feri_test(test_fba SOURCES test_fba.cpp test_fba_cli.cpp LIBS fap LABELS quick)
add_executable(make_fba_vectors make_fba_vectors.cpp)
target_link_libraries(make_fba_vectors PRIVATE fap feri_warnings)
