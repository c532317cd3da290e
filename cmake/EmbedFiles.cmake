# embed_files(TARGET NAMESPACE ns FILES a.yml b.cl ...)
# Turns each file into a `std::string_view` constant in a generated source, so the binary
# carries its defaults and kernels. The constant is named after the file (dots and dashes
# become underscores) and a SHA-256 prefix of the content sits beside it, so a cache or
# a log line can say which version of a file is inside.
function(embed_files target)
  cmake_parse_arguments(EMB "" "NAMESPACE" "FILES" ${ARGN})
  set(out_dir ${CMAKE_CURRENT_BINARY_DIR}/embedded)
  set(header ${out_dir}/${target}.hpp)
  set(source ${out_dir}/${target}.cpp)
  set(inputs)
  foreach(f ${EMB_FILES})
    list(APPEND inputs ${CMAKE_CURRENT_SOURCE_DIR}/${f})
  endforeach()
  # A list argument would be split by the shell step; pass it '|'-separated instead.
  string(REPLACE ";" "|" inputs_arg "${inputs}")
  add_custom_command(
    OUTPUT ${header} ${source}
    COMMAND ${CMAKE_COMMAND} -DOUT_HEADER=${header} -DOUT_SOURCE=${source}
            -DNAMESPACE=${EMB_NAMESPACE} "-DINPUTS=${inputs_arg}"
            -P ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/EmbedFilesScript.cmake
    DEPENDS ${inputs} ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/EmbedFilesScript.cmake
    COMMENT "Embedding ${EMB_FILES}"
    VERBATIM)
  add_library(${target} STATIC ${source})
  target_include_directories(${target} PUBLIC ${out_dir})
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()
