# Helpers that give every module the same shape: one static library per
# module folder, tests beside the code registered as "<module>/<name>_test".

set(STUDIO4D_WARNINGS -Wall -Wextra -Wpedantic)
if(STUDIO4D_WERROR)
  list(APPEND STUDIO4D_WARNINGS -Werror)
endif()

# studio4d_add_library(NAME <module> SRCS ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Creates target studio4d_<module> (alias studio4d::<module>).
function(studio4d_add_library)
  cmake_parse_arguments(ARG "" "NAME" "SRCS;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(target studio4d_${ARG_NAME})
  add_library(${target} STATIC ${ARG_SRCS})
  add_library(studio4d::${ARG_NAME} ALIAS ${target})
  target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_compile_options(${target} PRIVATE ${STUDIO4D_WARNINGS})
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
endfunction()

# studio4d_add_test(<module> <name> DEPS ...): builds <name>.cc as a GoogleTest
# program and registers it with CTest as "<module>/<name>".
function(studio4d_add_test module name)
  if(NOT STUDIO4D_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "DEPS;LABELS" ${ARGN})
  # A build of some modules only (STUDIO4D_ONLY_MODULES) leaves out the tests
  # that need one of the others.
  foreach(dep IN LISTS ARG_DEPS)
    if(dep MATCHES "^studio4d::(.+)$")
      set(dep_module ${CMAKE_MATCH_1})
      if(dep_module IN_LIST STUDIO4D_ALL_MODULES AND NOT dep_module IN_LIST STUDIO4D_MODULES)
        return()
      endif()
    endif()
  endforeach()
  set(target ${module}_${name})
  add_executable(${target} ${name}.cc)
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  target_compile_options(${target} PRIVATE ${STUDIO4D_WARNINGS})
  target_link_libraries(${target} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  add_test(NAME ${module}/${name} COMMAND ${target})
  # The shared data's folder at run time (core/test_util.h says why not as a
  # compile definition).
  set_tests_properties(${module}/${name} PROPERTIES TIMEOUT ${STUDIO4D_TEST_TIMEOUT}
    ENVIRONMENT "STUDIO4D_SHARED_DIR=${PROJECT_SOURCE_DIR}/../shared")
  if(ARG_LABELS)
    set_tests_properties(${module}/${name} PROPERTIES LABELS "${ARG_LABELS}")
  endif()
endfunction()
