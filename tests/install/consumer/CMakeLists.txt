# A program that uses an installed feri through its CMake package.
cmake_minimum_required(VERSION 3.25)
project(feri_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(feri REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE feri::fap feri::render)
