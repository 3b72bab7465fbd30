# The renderer: face model, fitting, deformation, warping, compositing, video output.
# One source file per algorithm, named after it; every *.cpp here belongs to the library.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d video)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(dlib REQUIRED)
find_package(OpenImageIO REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBAV REQUIRED IMPORTED_TARGET libavformat libavcodec libswscale libswresample libavutil)

file(GLOB render_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(feri_render STATIC ${render_sources})
target_include_directories(feri_render PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(feri_render PRIVATE FERI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(feri_render
  PUBLIC fap ${OpenCV_LIBS} Eigen3::Eigen OpenImageIO::OpenImageIO nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE Ceres::ceres dlib::dlib PkgConfig::LIBAV feri_warnings)
