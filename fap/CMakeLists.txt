# The FAP library: standard C++ only.
set(gen ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(spec ${PROJECT_SOURCE_DIR}/spec)
add_custom_command(OUTPUT ${gen}/fap_table.inc
  COMMAND ${CMAKE_COMMAND} -DIN=${spec}/faps.tsv -DOUT=${gen}/fap_table.inc -P ${PROJECT_SOURCE_DIR}/cmake/gen_fap_table.cmake
  DEPENDS ${spec}/faps.tsv ${PROJECT_SOURCE_DIR}/cmake/gen_fap_table.cmake
  COMMENT "Generating the FAP table from spec/faps.tsv")
add_custom_command(OUTPUT ${gen}/feature_points.inc
  COMMAND ${CMAKE_COMMAND} -DIN=${spec}/feature-points.tsv -DOUT=${gen}/feature_points.inc -DFIELDS=2 -P ${PROJECT_SOURCE_DIR}/cmake/gen_string_table.cmake
  DEPENDS ${spec}/feature-points.tsv ${PROJECT_SOURCE_DIR}/cmake/gen_string_table.cmake)
add_custom_command(OUTPUT ${gen}/visemes_expressions.inc
  COMMAND ${CMAKE_COMMAND} -DIN=${spec}/visemes-expressions.tsv -DOUT=${gen}/visemes_expressions.inc -DFIELDS=4 -P ${PROJECT_SOURCE_DIR}/cmake/gen_string_table.cmake
  DEPENDS ${spec}/visemes-expressions.tsv ${PROJECT_SOURCE_DIR}/cmake/gen_string_table.cmake)

add_custom_command(OUTPUT ${gen}/fap_groups.inc
  COMMAND ${CMAKE_COMMAND} -DIN=${spec}/fap-groups.tsv -DOUT=${gen}/fap_groups.inc -DFIELDS=3 -P ${PROJECT_SOURCE_DIR}/cmake/gen_string_table.cmake
  DEPENDS ${spec}/fap-groups.tsv ${PROJECT_SOURCE_DIR}/cmake/gen_string_table.cmake)

add_custom_command(OUTPUT ${gen}/recipes.inc
  COMMAND ${CMAKE_COMMAND} -DIN=${spec}/recipes.tsv -DOUT=${gen}/recipes.inc -DFIELDS=5 -P ${PROJECT_SOURCE_DIR}/cmake/gen_string_table.cmake
  DEPENDS ${spec}/recipes.tsv ${PROJECT_SOURCE_DIR}/cmake/gen_string_table.cmake)

add_custom_command(OUTPUT ${gen}/fap_influence.inc
  COMMAND ${CMAKE_COMMAND} -DIN=${spec}/fap-influence.tsv -DOUT=${gen}/fap_influence.inc -DFIELDS=3 -P ${PROJECT_SOURCE_DIR}/cmake/gen_string_table.cmake
  DEPENDS ${spec}/fap-influence.tsv ${PROJECT_SOURCE_DIR}/cmake/gen_string_table.cmake)

add_library(fap STATIC
  table.cpp fapu.cpp rate.cpp format.cpp reader.cpp line_scan.cpp writer.cpp resolver.cpp resample.cpp encoder.cpp recipes.cpp
  fba_bits.cpp fba_arith.cpp fba_encoder.cpp fba_decoder.cpp source.cpp
  ${gen}/fap_table.inc ${gen}/fap_groups.inc ${gen}/recipes.inc ${gen}/fap_influence.inc ${gen}/feature_points.inc ${gen}/visemes_expressions.inc)
target_include_directories(fap PUBLIC ${PROJECT_SOURCE_DIR} PRIVATE ${gen})
target_link_libraries(fap PRIVATE feri_warnings)
