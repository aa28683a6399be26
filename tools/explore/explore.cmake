# `deepref explore`: the page's data builder and its web assets, compiled into
# the deepref executable (included from tools/CMakeLists.txt after it).
file(GLOB explore_web CONFIGURE_DEPENDS ${CMAKE_CURRENT_LIST_DIR}/web/*.html ${CMAKE_CURRENT_LIST_DIR}/web/*.css
  ${CMAKE_CURRENT_LIST_DIR}/web/*.js)
list(SORT explore_web)
string(REPLACE ";" "|" explore_web_list "${explore_web}")
set(explore_assets_cpp ${CMAKE_CURRENT_BINARY_DIR}/explore_web_assets.cpp)
add_custom_command(OUTPUT ${explore_assets_cpp}
  COMMAND ${CMAKE_COMMAND} "-DOUT=${explore_assets_cpp}" "-DFILES=${explore_web_list}"
          -P ${CMAKE_CURRENT_LIST_DIR}/embed_files.cmake
  DEPENDS ${explore_web} ${CMAKE_CURRENT_LIST_DIR}/embed_files.cmake
  COMMENT "Embedding the explorer's web files" VERBATIM)
target_sources(deepref PRIVATE ${CMAKE_CURRENT_LIST_DIR}/explore_data.cpp ${explore_assets_cpp})
