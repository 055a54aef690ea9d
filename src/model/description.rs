//! What a folder of trained weights is: the network's configuration and the BEV input it was
//! trained on. `config.json` beside `model.bpk` holds it (with the training recipe next to it,
//! which inference does not read), so weights always travel with the front end they need.

use serde::{Deserialize, Serialize};

use super::network::ModelConfig;
use crate::config::PerceptionConfig;

/// The network and its input: enough to rebuild the model and its front end.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ModelDescription {
    pub model: ModelConfig,
    /// The BEV grid, Z bins, sweep count and map channels the weights expect.
    pub perception: PerceptionConfig,
}
