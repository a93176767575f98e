# Host tools and benchmarks (solver, bench, replay, timing budget land with their issues).
