# Compile flags shared by every target of ours.
add_library(swba_warnings INTERFACE)
target_compile_options(swba_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion -Wnon-virtual-dtor
  -Wold-style-cast -Woverloaded-virtual -Wnull-dereference -Wdouble-promotion -Werror)

# Product code: no exceptions, no RTTI. Tests and host-only tools may use both.
add_library(swba_product INTERFACE)
target_compile_options(swba_product INTERFACE -fno-exceptions -fno-rtti)
target_link_libraries(swba_product INTERFACE swba_warnings)

if(SWBA_SANITIZE)
  add_compile_options(-fsanitize=${SWBA_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${SWBA_SANITIZE})
  add_compile_definitions(SWBA_SANITIZER_BUILD=1)
endif()
