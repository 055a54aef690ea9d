//! Shared pieces of the fuzz targets in `fuzz_targets/`: the capped allocator they all run
//! under ([`alloc`]), what each decoder promises ([`check`]), `arbitrary`-derived inputs that
//! build messages ([`arb`]), scratch files for the readers that only open paths
//! ([`scratch`]), and splitting one input into several ([`split`]).

pub mod alloc;
pub mod arb;
pub mod check;
pub mod scratch;
pub mod split;
