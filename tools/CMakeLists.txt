# The feri command: feri.cpp holds the command table, each cmd_*.cpp one subcommand.
find_package(CLI11 REQUIRED)
file(GLOB tool_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(feri ${tool_sources})
target_include_directories(feri PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(feri PRIVATE fap feri_render feri_model CLI11::CLI11 feri_warnings)
