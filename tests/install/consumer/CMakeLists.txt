# A project outside ferroclimb that uses the installed package: find_package(ferroclimb) and link a part.
cmake_minimum_required(VERSION 3.22)
project(ferroclimb_consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(ferroclimb REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE ferroclimb::core ferroclimb::datasets)
