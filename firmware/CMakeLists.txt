# mract fixed-point controller library (docs/fixed-point.md), C99, host build + tests.
#   cmake -S firmware -B build/firmware/host && cmake --build build/firmware/host && ctest --test-dir build/firmware/host
# -DMRACT_FX_SANITIZE=ON builds everything with ASan + UBSan (errors abort the test).
cmake_minimum_required(VERSION 3.13)
project(mract_fx C)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
option(MRACT_FX_SANITIZE "build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MRACT_FX_TESTS "build the host tests" ON)

set(MRACT_FX_WARN -Wall -Wextra -Werror -Wpedantic -Wshadow -Wconversion -Wdouble-promotion -Wfloat-conversion)
set(MRACT_FX_SOURCES src/mract_fx_paper_a.c src/mract_fx_paper_c.c src/mract_fx_coil.c src/mract_fx_mract.c src/mract_fx_pid.c)

include(CheckCCompilerFlag)
# no floating point on the fixed-point path: where the compiler can forbid FP registers, it must
check_c_compiler_flag(-mgeneral-regs-only MRACT_FX_HAS_GENERAL_REGS_ONLY)

if(MRACT_FX_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

function(mract_fx_library name kind)
  add_library(${name} ${kind} ${MRACT_FX_SOURCES})
  target_include_directories(${name} PUBLIC include)
  target_compile_options(${name} PRIVATE ${MRACT_FX_WARN})
  if(MRACT_FX_HAS_GENERAL_REGS_ONLY AND NOT MRACT_FX_SANITIZE)
    target_compile_options(${name} PRIVATE -mgeneral-regs-only)
  endif()
  set_target_properties(${name} PROPERTIES OUTPUT_NAME mract_fx POSITION_INDEPENDENT_CODE ON)
endfunction()

mract_fx_library(mract_fx STATIC)
# the host build that the simulator loads (software in the loop: src/mract/fx/clib.py, control/c_fixed.py)
mract_fx_library(mract_fx_shared SHARED)

if(MRACT_FX_TESTS)
  enable_testing()
  set(VECTORS_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../vectors)
  add_executable(test_vectors tests/test_vectors.c tests/vectors.c tests/chains.c)
  add_executable(test_api tests/test_api.c)
  foreach(t test_vectors test_api)
    target_link_libraries(${t} PRIVATE mract_fx)
    target_compile_options(${t} PRIVATE ${MRACT_FX_WARN})
  endforeach()
  add_test(NAME api COMMAND test_api)
  foreach(chain paper-a paper-c coil mract)
    add_test(NAME vectors-${chain} COMMAND test_vectors ${chain} ${VECTORS_DIR}/${chain}.txt)
  endforeach()
endif()
