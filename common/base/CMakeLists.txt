# lightbone_base: small utilities shared by the engines (huge-page allocation).
add_library(lightbone_base STATIC huge_pages.cc)
target_include_directories(lightbone_base PUBLIC ${PROJECT_SOURCE_DIR})
