# A robot program outside wirefit's tree, linked to the installed library:
# the same learning in process and through a budgeted server (install_test.sh).
cmake_minimum_required(VERSION 3.25)
project(wirefit_lockstep LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(wirefit 0.1 REQUIRED)
add_executable(lockstep lockstep.cpp)
target_link_libraries(lockstep PRIVATE wirefit::client)
