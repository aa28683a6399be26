# `deepref explore`: the page's data builder and its web assets, a library of
# their own (deepref_explore) that the deepref executable links (included from
# tools/CMakeLists.txt).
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
add_library(deepref_explore STATIC ${CMAKE_CURRENT_LIST_DIR}/explore_data.cpp ${explore_assets_cpp})
target_include_directories(deepref_explore PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(deepref_explore PUBLIC deepref_deep deepref_exr PRIVATE deepref_toolcommon TBB::tbb nlohmann_json::nlohmann_json)
target_link_libraries(deepref PRIVATE deepref_explore)
target_compile_definitions(deepref_explore PRIVATE DEEPREF_VERSION="${PROJECT_VERSION}")
