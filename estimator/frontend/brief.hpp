// Binary corner descriptors and their matching: the front-end's path that assumes nothing
// about the motion (docs/frontend.md, "Relocalisation").
//
// Descriptor: BRIEF (Calonder et al., "BRIEF: Binary Robust Independent Elementary
// Features", ECCV 2010), 256 intensity comparisons between point pairs of a fixed pattern
// drawn once from an isotropic Gaussian (sigma = kBriefRadius / 2, clipped to the radius;
// the paper's best "G II" sampling). It is computed on pyramid level 1, whose 2x2 box
// average is the smoothing, and every sample is itself a 2x2 box sum there: each test
// compares two 4x4 level-0 boxes. No orientation: the rig is rigid and upright (a car, a
// drone in level flight); an in-plane rotation of the image beyond ~15 deg is not matched.
//
// Matching: brute force over the two sets by Hamming distance, kept when it is mutual
// (each the other's nearest), below an absolute distance and below `ratio` times the
// query's second nearest (Lowe's ratio test). Cost: n_query x n_train x 4 popcounts.
#pragma once

#include <cstdint>

#include "common/image_view.hpp"

namespace swba::frontend {

constexpr int kBriefBits = 256;
constexpr int kBriefRadius = 12;  // pattern radius at level 1 [px] (24 px at level 0)
// A sample reads (x, y) and (x + 1, y + 1): the feature keeps this far from the level-1
// border.
constexpr int kBriefBorder = kBriefRadius + 2;

struct Descriptor {
  std::uint64_t bits[kBriefBits / 64] = {};
};

// The descriptor of the level-0 point (u, v) from `level1` (the pyramid's level 1).
// False (and `d` untouched) when the pattern does not fit inside the image.
bool ComputeBrief(const ImageView& level1, float u, float v, Descriptor* d) noexcept;

// Number of differing bits, in [0, 256].
int Hamming(const Descriptor& a, const Descriptor& b) noexcept;

struct DescriptorMatchParams {
  int max_distance = 64;  // accepted Hamming distance, of 256 bits
  float ratio = 0.8f;     // best < ratio x second best of the query
};

constexpr int kMaxMatchTrain = 1024;  // train descriptors per call (a precondition)

// For every query i, match[i] = the index of its train descriptor, or -1. Mutual nearest
// neighbours only; a tie for the nearest (an ambiguous query) is no match. Returns the
// number of matches.
int MatchDescriptors(const Descriptor* query, int n_query, const Descriptor* train, int n_train,
                     const DescriptorMatchParams& params, int* match) noexcept;

}  // namespace swba::frontend
