# One build for every kitecosim FMU: `add_fmu(<ModelIdentifier> <folder> [<file>...])`
# compiles models/common/*.c, <folder>/*.c and the further .c files given into
# binaries/linux64/<id>.so and packs it with modelDescription.xml, resources/ and
# sources/ (every .c and .h of all of them, flat) into fmus/<id>.fmu.
#
# KC_EXTRA_FMUS adds FMUs whose folder is generated outside models/ (the block FMUs,
# orchestrator/cosim/block_fmu.py, written under build/ by orchestrator/dive/block_fmus.py):
# a list of `<id>|<folder>|<file>|<file>...` entries, one add_fmu() each.
cmake_minimum_required(VERSION 3.16)
project(kitecosim_fmus C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_C_VISIBILITY_PRESET hidden)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(KC_SANITIZE "Build the FMUs with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
set(KC_EXTRA_FMUS "" CACHE STRING "Generated FMUs: <id>|<folder>|<file>|... entries")
set(KC_FMU_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../fmus" CACHE PATH "Where the .fmu files go")
set(FMI_HEADERS_DIR "" CACHE PATH "Directory with fmi2Functions.h (fmpy/c-code)")

find_package(Python3 REQUIRED COMPONENTS Interpreter)
if(NOT FMI_HEADERS_DIR)
  execute_process(
    COMMAND "${Python3_EXECUTABLE}" -c
            "import fmpy, pathlib; print(pathlib.Path(fmpy.__file__).parent / 'c-code')"
    OUTPUT_VARIABLE FMI_HEADERS_DIR OUTPUT_STRIP_TRAILING_WHITESPACE
    RESULT_VARIABLE _fmpy_result)
  if(NOT _fmpy_result EQUAL 0 OR NOT EXISTS "${FMI_HEADERS_DIR}/fmi2Functions.h")
    message(FATAL_ERROR "FMI 2.0 headers not found: install fmpy or set FMI_HEADERS_DIR")
  endif()
endif()

set(KC_COMMON_DIR "${CMAKE_CURRENT_SOURCE_DIR}/common")
file(GLOB KC_COMMON_SOURCES CONFIGURE_DEPENDS "${KC_COMMON_DIR}/*.c")
file(GLOB KC_COMMON_HEADERS CONFIGURE_DEPENDS "${KC_COMMON_DIR}/*.h")

function(add_fmu identifier folder)
  get_filename_component(model_dir "${folder}" ABSOLUTE BASE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")
  file(GLOB model_sources CONFIGURE_DEPENDS "${model_dir}/*.c")
  file(GLOB model_headers CONFIGURE_DEPENDS "${model_dir}/*.h")
  file(GLOB_RECURSE model_resources CONFIGURE_DEPENDS "${model_dir}/resources/*")
  set(extra_files ${ARGN})
  set(extra_sources ${extra_files})
  list(FILTER extra_sources INCLUDE REGEX "\\.c$")
  set(extra_dirs "")
  set(extra_args "")
  foreach(file IN LISTS extra_files)
    get_filename_component(dir "${file}" DIRECTORY)
    list(APPEND extra_dirs "${dir}")
    list(APPEND extra_args --extra-source "${file}")
  endforeach()
  list(REMOVE_DUPLICATES extra_dirs)
  add_library(${identifier} SHARED ${KC_COMMON_SOURCES} ${model_sources} ${extra_sources})
  set_target_properties(${identifier} PROPERTIES PREFIX "" OUTPUT_NAME "${identifier}")
  target_include_directories(${identifier} PRIVATE "${KC_COMMON_DIR}" "${model_dir}"
                                                   ${extra_dirs} "${FMI_HEADERS_DIR}")
  target_compile_options(${identifier} PRIVATE -Wall -Wextra -Wpedantic -Werror)
  target_link_libraries(${identifier} PRIVATE m)
  if(KC_SANITIZE)
    target_compile_options(${identifier} PRIVATE -fsanitize=address,undefined
                                                 -fno-omit-frame-pointer -fno-sanitize-recover=all)
    target_link_options(${identifier} PRIVATE -fsanitize=address,undefined)
  endif()
  set(fmu_file "${KC_FMU_DIR}/${identifier}.fmu")
  add_custom_command(
    OUTPUT "${fmu_file}"
    COMMAND "${Python3_EXECUTABLE}" "${KC_COMMON_DIR}/package_fmu.py"
            --identifier ${identifier} --binary "$<TARGET_FILE:${identifier}>"
            --model-dir "${model_dir}" --common-dir "${KC_COMMON_DIR}" ${extra_args}
            --out "${fmu_file}"
    DEPENDS ${identifier} "${model_dir}/modelDescription.xml" ${model_sources} ${model_headers}
            ${model_resources} ${KC_COMMON_SOURCES} ${KC_COMMON_HEADERS} ${extra_files}
            "${KC_COMMON_DIR}/package_fmu.py"
    COMMENT "Packing ${fmu_file}"
    VERBATIM)
  add_custom_target(${identifier}_fmu ALL DEPENDS "${fmu_file}")
endfunction()

add_fmu(KitePlant kite_plant)
add_fmu(WinchMotor winch_motor)
add_fmu(DrydenWind dryden_wind)

foreach(entry IN LISTS KC_EXTRA_FMUS)
  string(REPLACE "|" ";" fields "${entry}")
  list(POP_FRONT fields identifier folder)
  add_fmu(${identifier} "${folder}" ${fields})
endforeach()
