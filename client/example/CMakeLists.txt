# A robot project outside wirefit's tree, built against the installed package:
#   cmake -S client/example -B build/example -DCMAKE_PREFIX_PATH=<wirefit prefix>
cmake_minimum_required(VERSION 3.25)
project(robot_loop LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(wirefit 0.1 REQUIRED)
add_executable(robot_loop robot_loop.cpp)
target_link_libraries(robot_loop PRIVATE wirefit::client)
