# One build for every kitecosim FMU: `add_fmu(<ModelIdentifier> <folder> [<file>...])`
# compiles models/common/*.c, <folder>/*.c and the further .c files given into
# binaries/linux64/<id>.so and packs it with modelDescription.xml, resources/ and
# sources/ (every .c and .h of all of them, flat) into fmus/<id>.fmu.
#
# `add_fmu3(<ModelIdentifier> <folder> [<file>...])` builds the same unit as an FMI 3.0 FMU,
# fmus/fmi3/<id>.fmu: the same model sources and version-neutral core, with the FMI 3.0
# layer models/common/fmi3/kc3_api.c in place of the FMI 2.0 layer kc_api.c, and a
# modelDescription.xml generated from the unit's FMI 2.0 one (package_fmu.py --fmi3).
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
set(FMI_HEADERS_DIR "" CACHE PATH "Directory with fmi2Functions.h and fmi3Functions.h (fmpy/c-code)")

find_package(Python3 REQUIRED COMPONENTS Interpreter)
if(NOT FMI_HEADERS_DIR)
  execute_process(
    COMMAND "${Python3_EXECUTABLE}" -c
            "import fmpy, pathlib; print(pathlib.Path(fmpy.__file__).parent / 'c-code')"
    OUTPUT_VARIABLE FMI_HEADERS_DIR OUTPUT_STRIP_TRAILING_WHITESPACE
    RESULT_VARIABLE _fmpy_result)
  if(NOT _fmpy_result EQUAL 0 OR NOT EXISTS "${FMI_HEADERS_DIR}/fmi2Functions.h"
     OR NOT EXISTS "${FMI_HEADERS_DIR}/fmi3Functions.h")
    message(FATAL_ERROR "FMI 2.0/3.0 headers not found: install fmpy or set FMI_HEADERS_DIR")
  endif()
endif()

set(KC_COMMON_DIR "${CMAKE_CURRENT_SOURCE_DIR}/common")
file(GLOB KC_COMMON_SOURCES CONFIGURE_DEPENDS "${KC_COMMON_DIR}/*.c")
file(GLOB KC_COMMON_HEADERS CONFIGURE_DEPENDS "${KC_COMMON_DIR}/*.h")
# the version-neutral core: the glue but its FMI 2.0 layer
set(KC_FMI2_LAYER "${KC_COMMON_DIR}/kc_api.c")
set(KC_CORE_SOURCES ${KC_COMMON_SOURCES})
list(REMOVE_ITEM KC_CORE_SOURCES "${KC_FMI2_LAYER}")
file(GLOB KC_FMI3_SOURCES CONFIGURE_DEPENDS "${KC_COMMON_DIR}/fmi3/*.c")

# The shared library <target> (file <identifier>.so in <output_dir>) of `sources`.
function(kc_library target identifier output_dir sources include_dirs)
  add_library(${target} SHARED ${sources})
  set_target_properties(${target} PROPERTIES PREFIX "" OUTPUT_NAME "${identifier}"
                                              LIBRARY_OUTPUT_DIRECTORY "${output_dir}")
  target_include_directories(${target} PRIVATE ${include_dirs} "${FMI_HEADERS_DIR}")
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror)
  target_link_libraries(${target} PRIVATE m)
  if(KC_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined
                                             -fno-omit-frame-pointer -fno-sanitize-recover=all)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()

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
  kc_library(${identifier} ${identifier} "${CMAKE_CURRENT_BINARY_DIR}"
             "${KC_COMMON_SOURCES};${model_sources};${extra_sources}"
             "${KC_COMMON_DIR};${model_dir};${extra_dirs}")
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

function(add_fmu3 identifier folder)
  get_filename_component(model_dir "${folder}" ABSOLUTE BASE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")
  file(GLOB model_sources CONFIGURE_DEPENDS "${model_dir}/*.c")
  file(GLOB model_headers CONFIGURE_DEPENDS "${model_dir}/*.h")
  file(GLOB_RECURSE model_resources CONFIGURE_DEPENDS "${model_dir}/resources/*")
  set(extra_files ${ARGN})
  set(extra_sources ${extra_files})
  list(FILTER extra_sources INCLUDE REGEX "\\.c$")
  set(extra_headers ${extra_files})
  list(FILTER extra_headers INCLUDE REGEX "\\.h$")
  set(extra_dirs "")
  foreach(file IN LISTS extra_files)
    get_filename_component(dir "${file}" DIRECTORY)
    list(APPEND extra_dirs "${dir}")
  endforeach()
  list(REMOVE_DUPLICATES extra_dirs)
  set(target ${identifier}_fmi3)
  set(sources ${KC_CORE_SOURCES} ${KC_FMI3_SOURCES} ${model_sources} ${extra_sources})
  kc_library(${target} ${identifier} "${CMAKE_CURRENT_BINARY_DIR}/fmi3" "${sources}"
             "${KC_COMMON_DIR};${model_dir};${extra_dirs}")
  set(source_args "")
  foreach(file IN LISTS sources KC_COMMON_HEADERS model_headers extra_headers)
    list(APPEND source_args --source "${file}")
  endforeach()
  set(fmu_file "${KC_FMU_DIR}/fmi3/${identifier}.fmu")
  add_custom_command(
    OUTPUT "${fmu_file}"
    COMMAND "${Python3_EXECUTABLE}" "${KC_COMMON_DIR}/package_fmu.py" --fmi3
            --identifier ${identifier} --binary "$<TARGET_FILE:${target}>"
            --model-dir "${model_dir}" ${source_args} --out "${fmu_file}"
    DEPENDS ${target} "${model_dir}/modelDescription.xml" ${sources} ${model_headers}
            ${extra_headers} ${model_resources} ${KC_COMMON_HEADERS}
            "${KC_COMMON_DIR}/package_fmu.py"
    COMMENT "Packing ${fmu_file}"
    VERBATIM)
  add_custom_target(${target}_fmu ALL DEPENDS "${fmu_file}")
endfunction()

# The plant units, `<id>|<folder>|<file>...`: the files (under models/) a unit compiles
# and packs beside its own folder's, as orchestrator/kite/fmus.py's UNITS and
# SHARED_SOURCES list them (tests/fmus/test_fmu_conformance.py checks that each FMU's
# sources/ holds what they say).
set(KC_KITE_PLANT_SOURCES kite_plant/kite_plant.c kite_plant/kite_plant.h
    kite_plant/kite_plant_polar.c kite_plant/kite_plant_polar.h kite_plant/kite_plant_vr.h
    kite_plant/kite_plant_variables.h)
string(REPLACE ";" "|" KC_KITE_PLANT_SOURCES "${KC_KITE_PLANT_SOURCES}")
foreach(unit IN ITEMS "KitePlant|kite_plant" "WinchMotor|winch_motor" "DrydenWind|dryden_wind"
                      "KitePlant3D|kite_plant_3d|${KC_KITE_PLANT_SOURCES}")
  string(REPLACE "|" ";" fields "${unit}")
  list(POP_FRONT fields identifier folder)
  list(TRANSFORM fields PREPEND "${CMAKE_CURRENT_SOURCE_DIR}/")
  add_fmu(${identifier} ${folder} ${fields})
  add_fmu3(${identifier} ${folder} ${fields})
endforeach()

foreach(entry IN LISTS KC_EXTRA_FMUS)
  string(REPLACE "|" ";" fields "${entry}")
  list(POP_FRONT fields identifier folder)
  add_fmu(${identifier} "${folder}" ${fields})
endforeach()
