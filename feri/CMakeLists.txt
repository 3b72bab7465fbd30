# feri/track: video -> FAPs (landmark map, edge curves, head pose, tracker, smoothing,
# neutral frame, FAP encoding, output files); feri/wrinkle: the wrinkle model (masks, ratio
# images, PCA, SVR, the model and its file, training, evaluation). One source file per
# stage; every *.cpp below this folder is the library.
file(GLOB_RECURSE feri_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(feri_sources)
  # spec/landmark-feature-points.tsv -> C++ rows (the tracker's landmark map; one source of truth).
  set(feri_gen ${CMAKE_CURRENT_BINARY_DIR}/generated)
  add_custom_command(OUTPUT ${feri_gen}/landmark_feature_points.inc
    COMMAND ${CMAKE_COMMAND} -DIN=${PROJECT_SOURCE_DIR}/spec/landmark-feature-points.tsv
            -DOUT=${feri_gen}/landmark_feature_points.inc -DFIELDS=3 -P ${PROJECT_SOURCE_DIR}/cmake/gen_string_table.cmake
    DEPENDS ${PROJECT_SOURCE_DIR}/spec/landmark-feature-points.tsv ${PROJECT_SOURCE_DIR}/cmake/gen_string_table.cmake)
  add_library(feri_model STATIC ${feri_sources} ${feri_gen}/landmark_feature_points.inc)
  target_include_directories(feri_model PUBLIC ${PROJECT_SOURCE_DIR} PRIVATE ${feri_gen})
  target_link_libraries(feri_model PUBLIC feri_render fap PRIVATE feri_warnings)
  # The SVR of the wrinkle model (feri/wrinkle/svr.cpp): OpenCV ml.
  find_package(OpenCV REQUIRED COMPONENTS ml)
  target_link_libraries(feri_model PUBLIC opencv_ml)
else()
  add_library(feri_model INTERFACE)
  target_link_libraries(feri_model INTERFACE feri_render fap)
endif()
