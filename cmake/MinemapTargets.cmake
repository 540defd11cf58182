# Helpers that give every minemap target the same standard, warnings and sanitizers.

# -Wrestrict is off: GCC 12 reports false positives inside libstdc++ string concatenation.
set(MINEMAP_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Werror)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  list(APPEND MINEMAP_WARNINGS -Wno-restrict)
endif()
set(MINEMAP_SANITIZER_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer
                            -fno-sanitize-recover=undefined)
# Libraries linked into libFuzzer harnesses: coverage instrumentation without libFuzzer's main.
set(MINEMAP_FUZZ_LIBRARY_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                               -fno-sanitize-recover=undefined)
set(MINEMAP_TSAN_FLAGS -fsanitize=thread -fno-omit-frame-pointer)

# The sanitizer flags of this build (MINEMAP_SANITIZE, MINEMAP_FUZZ or MINEMAP_TSAN), or none.

if(MINEMAP_FUZZ)
  set(MINEMAP_ACTIVE_SANITIZER_FLAGS ${MINEMAP_FUZZ_LIBRARY_FLAGS})
elseif(MINEMAP_TSAN)
  set(MINEMAP_ACTIVE_SANITIZER_FLAGS ${MINEMAP_TSAN_FLAGS})
elseif(MINEMAP_SANITIZE)
  set(MINEMAP_ACTIVE_SANITIZER_FLAGS ${MINEMAP_SANITIZER_FLAGS})
endif()
# GCC 12's -Wmaybe-uninitialized is unreliable with sanitizer instrumentation at -O1: false
# positives inside libstdc++'s std::regex (the report tests). Off for tests in those builds.
set(MINEMAP_TEST_WARNINGS)
if(MINEMAP_ACTIVE_SANITIZER_FLAGS AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(MINEMAP_TEST_WARNINGS -Wno-maybe-uninitialized)
endif()

function(minemap_target_defaults target)
  target_compile_options(${target} PRIVATE ${MINEMAP_WARNINGS})
  if(MINEMAP_ACTIVE_SANITIZER_FLAGS)
    target_compile_options(${target} PRIVATE ${MINEMAP_ACTIVE_SANITIZER_FLAGS})
    target_link_options(${target} PRIVATE ${MINEMAP_ACTIVE_SANITIZER_FLAGS})
  endif()
endfunction()

# minemap_module(<name> SOURCES ... DEPS ...) builds the library minemap_<name>,
# importable as minemap::<name>, with headers included as <minemap/<name>/...>.
function(minemap_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  set(target minemap_${name})
  if(ARG_SOURCES)
    add_library(${target} STATIC ${ARG_SOURCES})
    target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR}/src)
    target_link_libraries(${target} PUBLIC ${ARG_DEPS})
    minemap_target_defaults(${target})
    if(MINEMAP_ACTIVE_SANITIZER_FLAGS)
      target_link_options(${target} INTERFACE ${MINEMAP_ACTIVE_SANITIZER_FLAGS})
    endif()
  else()
    add_library(${target} INTERFACE)
    target_include_directories(${target} INTERFACE ${PROJECT_SOURCE_DIR}/src)
    target_link_libraries(${target} INTERFACE ${ARG_DEPS})
  endif()
  add_library(minemap::${name} ALIAS ${target})
endfunction()

# minemap_test(<name> SOURCES ... DEPS ... [LABELS ...] [HEAVY <gtest pattern> ...]
#              [HEAVY_IN_ONE_PROCESS <ctest name>]) adds one GoogleTest executable whose tests are
# registered one by one with ctest. Tests matching a HEAVY pattern (gtest wildcards, "Suite.*")
# get the label `heavy` as well: they run in make test but take minutes under AddressSanitizer,
# so make asan leaves them out. With HEAVY_IN_ONE_PROCESS the heavy tests run as one ctest test
# of that name, in one process, so that a scene they share (a function-local static) is made
# once instead of once per test.
function(minemap_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT;HEAVY_IN_ONE_PROCESS" "SOURCES;DEPS;LABELS;HEAVY" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} minemap_test_support GTest::gtest_main)
  minemap_target_defaults(${name})
  target_compile_options(${name} PRIVATE ${MINEMAP_TEST_WARNINGS})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  # Sanitizer builds run many times slower: their presets scale every limit.
  if(MINEMAP_TEST_TIMEOUT_SCALE)
    math(EXPR ARG_TIMEOUT "${ARG_TIMEOUT} * ${MINEMAP_TEST_TIMEOUT_SCALE}")
  endif()
  set(properties TIMEOUT ${ARG_TIMEOUT})
  if(ARG_LABELS)
    list(APPEND properties LABELS "${ARG_LABELS}")
  endif()
  if(NOT ARG_HEAVY)
    gtest_discover_tests(${name}
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
      PROPERTIES ${properties}
      DISCOVERY_TIMEOUT 60)
    return()
  endif()
  list(JOIN ARG_HEAVY ":" heavy_filter)
  set(heavy_labels ${ARG_LABELS} heavy)
  gtest_discover_tests(${name}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    TEST_FILTER "-${heavy_filter}"
    PROPERTIES ${properties}
    DISCOVERY_TIMEOUT 60)
  if(ARG_HEAVY_IN_ONE_PROCESS)
    add_test(NAME ${ARG_HEAVY_IN_ONE_PROCESS}
      COMMAND ${name} --gtest_filter=${heavy_filter}
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(${ARG_HEAVY_IN_ONE_PROCESS} PROPERTIES
      TIMEOUT ${ARG_TIMEOUT} LABELS "${heavy_labels}")
    return()
  endif()
  gtest_discover_tests(${name}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    TEST_FILTER "${heavy_filter}"
    PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${heavy_labels}"
    DISCOVERY_TIMEOUT 60)
endfunction()
