# common: the vocabulary every layer may use (header-only), and the allocation guard.
swba_layer_root(common SWBA_COMMON_ROOT)
add_library(swba_common INTERFACE)
target_include_directories(swba_common INTERFACE ${SWBA_COMMON_ROOT})
target_link_libraries(swba_common INTERFACE swba_warnings)

# The allocation guard replaces the global allocator, so it must be linked as an object
# into executables (tests, swba_fw, tools), never hidden in a static archive.
add_library(swba_alloc_guard OBJECT alloc_guard.cpp)
target_link_libraries(swba_alloc_guard PUBLIC swba_common PRIVATE swba_product)
