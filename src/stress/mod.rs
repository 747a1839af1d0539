//! Stress testing: hostile inputs for every parser and entry point ([`fuzz`]).

pub mod fuzz;
