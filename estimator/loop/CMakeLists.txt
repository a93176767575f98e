# Loop detection: a keyframe database of bounded memory, retrieval by a fixed vocabulary of
# hashed BRIEF bits, verification by stereo rigid RANSAC (docs/loop_closure.md). Same
# include root as the estimator; not on the real-time path.
add_library(swba_loop STATIC
  keyframe_database.cpp
  loop_detector.cpp
  keyframe_builder.cpp
)
target_link_libraries(swba_loop PUBLIC swba_frontend swba_estimator PRIVATE swba_product)
