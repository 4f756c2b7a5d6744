# Builds tests/consumer against an installed wavelight through its CMake package.
cmake_minimum_required(VERSION 3.20)
project(wavelight_consumer C)
find_package(wavelight 0 CONFIG REQUIRED)
add_executable(consumer consumer.c)
target_link_libraries(consumer PRIVATE wavelight::wavelight)
set_target_properties(consumer PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON)
