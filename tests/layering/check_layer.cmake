# Checks one layer's header visibility (README "Architecture"), run by ctest as
# `cmake -DCONFIG=<layer config> -P check_layer.cmake`; the config (written by
# tests/CMakeLists.txt at generate time) sets LAYER, COMPILER, STD_FLAG, SOURCE_DIR, WORK_DIR,
# INCLUDES (the include path the layer's sources compile with: its target's INCLUDE_DIRECTORIES,
# those of what it links included), OWN, VISIBLE and HIDDEN (entries "layer|dir|prefix": the
# headers dir/*.h, included as "prefix<name>.h").
#
# Fails, naming each offence:
#  - a header of the layer or of a layer below that does not preprocess with the layer's include
#    path (it includes a header of a layer above, which its own layer's build would not see);
#  - a header of a layer above that the layer's include path finds (the include would build);
#  - an #include in the layer's own files that leaves the include path ("../", absolute).
# EXTRA_INCLUDE (optional) is put in front of INCLUDES: the leak test passes src/ to show that
# the check fails when a layer sees everything.
cmake_minimum_required(VERSION 3.25)
include(${CONFIG})
if(DEFINED EXTRA_INCLUDE)
  list(PREPEND INCLUDES ${EXTRA_INCLUDE})
  set(WORK_DIR ${WORK_DIR}-leak)  # the layer's own test may run at the same time
endif()
set(include_flags)
foreach(dir ${INCLUDES})
  list(APPEND include_flags -I${dir})
endforeach()
file(MAKE_DIRECTORY ${WORK_DIR})
set(offences "")

function(entry_fields entry out_layer out_dir out_prefix)
  string(REPLACE "|" ";" fields "${entry}|")
  list(GET fields 0 layer)
  list(GET fields 1 dir)
  list(GET fields 2 prefix)
  set(${out_layer} ${layer} PARENT_SCOPE)
  set(${out_dir} ${dir} PARENT_SCOPE)
  set(${out_prefix} "${prefix}" PARENT_SCOPE)
endfunction()

# Preprocesses `text` with the layer's include path (and any further flags given).
function(preprocess probe_name text out_rc out_error)
  set(probe ${WORK_DIR}/${probe_name}.cpp)
  file(WRITE ${probe} "${text}")
  execute_process(COMMAND ${COMPILER} ${STD_FLAG} ${include_flags} ${ARGN} -E
                          -o ${WORK_DIR}/${probe_name}.i ${probe}
    RESULT_VARIABLE rc ERROR_VARIABLE error OUTPUT_QUIET)
  file(REMOVE ${WORK_DIR}/${probe_name}.i)
  set(${out_rc} ${rc} PARENT_SCOPE)
  set(${out_error} "${error}" PARENT_SCOPE)
endfunction()

# Every header the layer may use, in one translation unit: the first that includes upward stops it.
set(text "")
set(count 0)
foreach(entry ${OWN} ${VISIBLE})
  entry_fields("${entry}" layer dir prefix)
  file(GLOB headers RELATIVE ${SOURCE_DIR}/${dir} ${SOURCE_DIR}/${dir}/*.h)
  foreach(header ${headers})
    string(APPEND text "#include \"${prefix}${header}\"\n")
    math(EXPR count "${count} + 1")
  endforeach()
endforeach()
preprocess(visible "${text}" rc error)
if(NOT rc EQUAL 0)
  string(APPEND offences "  the ${count} headers of layer ${LAYER} and the layers below it do not "
    "preprocess with its include path (a header that includes one of a layer above?):\n${error}\n")
endif()

# Each header of a layer above on its own: it must not be found.
set(hidden_count 0)
foreach(entry ${HIDDEN})
  entry_fields("${entry}" layer dir prefix)
  file(GLOB headers RELATIVE ${SOURCE_DIR}/${dir} ${SOURCE_DIR}/${dir}/*.h)
  foreach(header ${headers})
    math(EXPR hidden_count "${hidden_count} + 1")
    set(name "${prefix}${header}")
    preprocess(hidden "#include \"${name}\"\n" rc error -H)
    if(rc EQUAL 0)
      # Found: an offence when it is the project's header, not one of the system's of the same
      # name (tuner's bare "search.h" is also glibc's). -H lists each header read, ". path" first.
      string(REGEX MATCH "(^|\n)\\. ([^\n]*)" first "${error}")
      file(REAL_PATH "${CMAKE_MATCH_2}" found)
      file(REAL_PATH ${SOURCE_DIR}/${dir}/${header} project_header)
      if(found STREQUAL project_header)
        string(APPEND offences "  layer ${LAYER} can include \"${name}\" of layer ${layer}\n")
      endif()
    else()
      string(FIND "${error}" "${name}" named)
      if(named EQUAL -1 OR NOT error MATCHES "No such file or directory|file not found")
        string(APPEND offences "  \"${name}\" of layer ${layer} fails for another reason than not "
          "being found:\n${error}\n")
      endif()
    endif()
  endforeach()
endforeach()

# The layer's own files: no include that sidesteps the include path.
foreach(entry ${OWN})
  entry_fields("${entry}" layer dir prefix)
  file(GLOB files ${SOURCE_DIR}/${dir}/*.h ${SOURCE_DIR}/${dir}/*.cpp)
  foreach(file ${files})
    file(STRINGS ${file} escapes REGEX "^[ \t]*#[ \t]*include[ \t]*[\"<](\\.\\.|/)")
    foreach(line ${escapes})
      string(APPEND offences "  ${file}: \"${line}\" leaves the include path\n")
    endforeach()
  endforeach()
endforeach()

if(offences)
  message(FATAL_ERROR "layering of ${LAYER} broken (README \"Architecture\"):\n${offences}")
endif()
message(STATUS "layer ${LAYER}: ${count} own and lower headers found, ${hidden_count} upper headers hidden")
