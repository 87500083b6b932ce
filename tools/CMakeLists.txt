# Command-line tools. Each is a thin main over the module libraries, in its own folder
# tools/liod-*/ (every such folder with a CMakeLists.txt is built and installed; its component,
# the Debian package it goes into, is set by liod_add_tool).
file(GLOB liod_tool_dirs RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/liod-*/CMakeLists.txt)
list(SORT liod_tool_dirs)
foreach(tool_cmake ${liod_tool_dirs})
  get_filename_component(tool_dir ${tool_cmake} DIRECTORY)
  add_subdirectory(${tool_dir})
endforeach()
