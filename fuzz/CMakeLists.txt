# libFuzzer targets (clang only): configure a separate tree with
#   CXX=clang++ cmake -S . -B build-fuzz -DTRIBO_FUZZ=ON
# scripts/fuzz does that, runs each target and prints its execution count.
foreach(target profile config command payload)
  add_executable(tribo-fuzz-${target} ${target}_fuzz.cpp)
  target_compile_options(tribo-fuzz-${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(tribo-fuzz-${target} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
target_link_libraries(tribo-fuzz-profile PRIVATE tribo_common)
target_link_libraries(tribo-fuzz-config PRIVATE tribo_params)
target_link_libraries(tribo-fuzz-command PRIVATE tribo_command_guard)
target_link_libraries(tribo-fuzz-payload PRIVATE tribo_msgs)
target_include_directories(tribo-fuzz-payload PRIVATE ${CMAKE_SOURCE_DIR}/dds/include)
