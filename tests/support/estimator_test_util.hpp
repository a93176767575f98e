// Helpers for estimator tests: a solver sized for a synthetic problem, in one buffer.
#pragma once

#include <catch2/catch.hpp>

#include <vector>

#include "estimator/ba/solver.hpp"
#include "synthetic_ba.hpp"

namespace swba::test {

struct SizedSolver {
  std::vector<unsigned char> memory;
  Arena arena;
  BaSolver solver;

  explicit SizedSolver(const SolverCapacity& cap) {
    memory.resize(BaSolver::BytesNeeded(cap));
    arena = Arena(memory.data(), memory.size());
    const Status st = solver.Init(cap, &arena);
    REQUIRE(st.ok());
  }
  static SolverCapacity For(const synth::Problem& p, std::uint32_t extra_relative = 0) {
    SolverCapacity c;
    c.max_poses = static_cast<std::uint32_t>(p.poses.size());
    c.max_landmarks = static_cast<std::uint32_t>(p.landmarks.size());
    c.max_observations = static_cast<std::uint32_t>(p.observations.size());
    c.max_relative = static_cast<std::uint32_t>(p.relative.size()) + extra_relative;
    return c;
  }
};

}  // namespace swba::test
