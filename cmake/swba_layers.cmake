# The layer rule, enforced by the build rather than by review.
#
# Every layer's headers are reachable only through an include root of its own:
#   build/include_roots/<layer>/<layer> -> <source>/<layer>
# A target sees a layer's headers only if it links that layer's library, so
# `#include "hal/clock.hpp"` inside estimator/ fails to compile. A ctest
# (tests/check_layers.sh) also rejects relative includes that climb out of a layer.
function(swba_layer_root layer out_var)
  set(root ${CMAKE_BINARY_DIR}/include_roots/${layer})
  file(MAKE_DIRECTORY ${root})
  if(NOT EXISTS ${root}/${layer})
    file(CREATE_LINK ${CMAKE_SOURCE_DIR}/${layer} ${root}/${layer} SYMBOLIC)
  endif()
  set(${out_var} ${root} PARENT_SCOPE)
endfunction()
