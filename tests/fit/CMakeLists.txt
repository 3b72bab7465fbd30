# Fitting a face model to a photo (issue 3). The tests use the real dlib model and photos
# (render/data_paths.h finds them); those that need the setup cache skip with a message.
add_executable(make_mesh_template make_mesh_template.cpp)
target_include_directories(make_mesh_template PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(make_mesh_template PRIVATE feri_render feri_warnings)

feri_test(test_fit SOURCES test_face_model.cpp test_fit.cpp test_fit_cli.cpp test_fit_media.cpp
  LIBS feri_render LABELS slow)
