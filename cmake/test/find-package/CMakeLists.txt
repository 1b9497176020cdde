# A consumer of the installed ilc package: find_package(ilc) and the README's library snippet.
cmake_minimum_required(VERSION 3.25)
project(ilc_find_package_consumer LANGUAGES CXX)
find_package(ilc 0.1 REQUIRED CONFIG)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE ilc::ilc)
