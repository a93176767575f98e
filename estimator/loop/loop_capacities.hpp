// Compile-time capacities of the loop detector (estimator/loop): the keyframe database's
// bounds. Storage for all of them is allocated once in LoopDetector::Init.
#pragma once

#include <cstddef>

namespace swba::loop {

// Keyframes the database holds. At the window's keyframe rate on the simulated corridor
// (784 keyframes on 152 m) this is about 400 m of new path before the eviction policy
// thins the history (docs/loop_closure.md, "Eviction").
constexpr std::size_t kMaxLoopKeyframes = 2048;
// Stereo landmarks kept per keyframe (BRIEF descriptor + 3D point). At most the front-end's
// kMaxFeatures (RansacRigid's bound) and MatchDescriptors' kMaxMatchTrain.
constexpr std::size_t kMaxLoopPoints = 128;
// Retrieval candidates verified geometrically per query.
constexpr std::size_t kMaxLoopCandidates = 4;
// The training-free vocabulary: kLoopHashTables tables, each hashing kLoopHashBits fixed
// bits of a BRIEF descriptor into a word; a keyframe's appearance is the set of its words.
constexpr int kLoopHashTables = 4;
constexpr int kLoopHashBits = 11;
constexpr std::size_t kLoopWords = static_cast<std::size_t>(kLoopHashTables) << kLoopHashBits;
constexpr std::size_t kLoopWordBlocks = kLoopWords / 64;  // 64-bit blocks of a word set

static_assert(kLoopWords % 64 == 0, "a word set is a whole number of 64-bit blocks");
static_assert(kLoopHashBits <= 16, "a word index fits in 16 bits per table");

}  // namespace swba::loop
