# common: what every layer shares and that belongs to none of them: the
# project-wide error type, atomic output files, input snapshots and the memory
# budget. No third-party dependency.
deepref_module_library(deepref_common ${CMAKE_CURRENT_SOURCE_DIR})
