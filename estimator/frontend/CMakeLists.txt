# The visual front-end (issue 5): rectification, pyramid, corners, stereo matching, LK
# tracking and RANSAC, all on buffers sized once at Init. Same include root as the estimator.
add_library(swba_frontend STATIC
  rectifier.cpp
  image_ops.cpp
  lk_tracker.cpp
  stereo_matcher.cpp
  ransac.cpp
  frontend.cpp
)
target_link_libraries(swba_frontend PUBLIC swba_estimator PRIVATE swba_product)
