# A tiny project using the installed toolkit (docs/python.md, "C++ users"):
#   cmake --install build --prefix /tmp/fizzy
#   cmake -S examples/cpp -B /tmp/consumer -DCMAKE_PREFIX_PATH=/tmp/fizzy
#   cmake --build /tmp/consumer && /tmp/consumer/fizzy_consumer examples/driven_roll.json
cmake_minimum_required(VERSION 3.20)
project(fizzy_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(fizzy CONFIG REQUIRED)

add_executable(fizzy_consumer main.cpp)
target_link_libraries(fizzy_consumer PRIVATE fizzy::dynamics fizzy::controllers)
