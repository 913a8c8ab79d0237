//! `plasys eval`: accuracy on the simulator (the thesis's protocol and longer walks) and on
//! the real recordings.

pub mod learning;
pub mod real;
pub mod sim;
