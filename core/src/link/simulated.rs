//! The simulated shoe module (filled in below once the simulator lands).
