//! The simulated shoe module: deterministic from a seed.
