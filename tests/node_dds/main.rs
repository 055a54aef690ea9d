//! The node and the bag player over real DDS (loopback, in private network namespaces): bag →
//! player → node → debug topics and `/diagnostics`; faults; late joining of latched topics;
//! interoperation with Cyclone DDS; a node with a trained model publishing Autoware objects;
//! DDS Security with an SROS2 keystore (with the `security` feature).

mod fixtures;
mod netns;
#[path = "../support/mod.rs"]
mod support;

mod faults;
mod interop;
mod late_join;
mod latency;
mod map_inputs;
mod model_outputs;
mod objects;
mod player_to_node;
mod security;
