# The command line: feri.cpp holds the command table, each cmd_*.cpp one subcommand.
# `feri` carries the FAP-file commands and starts fast (no OpenCV); `feri-media` beside it
# carries plot and the commands that need images, video and models, and `feri` hands
# those over (feri.cpp).
find_package(CLI11 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
find_package(PNG REQUIRED)
find_package(nlohmann_json REQUIRED)

add_executable(feri feri.cpp atomic_output.cpp
  cmd_info.cpp cmd_dump.cpp cmd_check.cpp cmd_convert.cpp)
target_include_directories(feri PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(feri PRIVATE fap CLI11::CLI11 nlohmann_json::nlohmann_json feri_warnings)

add_executable(feri-media feri.cpp atomic_output.cpp png.cpp
  cmd_render.cpp render_job.cpp cmd_batch.cpp batch_plan.cpp batch_run.cpp cmd_fit.cpp cmd_track.cpp cmd_train.cpp cmd_eval.cpp input_file.cpp
  eval_report.cpp cmd_plot.cpp photo_input.cpp)
target_compile_definitions(feri-media PRIVATE FERI_MEDIA_BINARY)
target_include_directories(feri-media PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(feri-media PRIVATE fap feri_render feri_model CLI11::CLI11 opencv_core opencv_imgproc PNG::PNG
  nlohmann_json::nlohmann_json feri_warnings)
# Building `feri` builds its partner too, so every command works from the build folder.
add_dependencies(feri feri-media)
