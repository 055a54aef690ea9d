//! The simulator's scenes as labelled frames for training, evaluation, pictures and the
//! benchmark: each sample through the node's front end into a BEV tensor, its ground truth in
//! `base_link` ([`examples`]), its training-time augmentation ([`augment`]), and which of a scene's frames a split uses ([`selection`]).

pub mod augment;
pub mod examples;
pub mod selection;

pub use augment::Augmentation;
pub use examples::{
    ground_truth_in_base, labels_in_base, scene_samples, stack, stack_fused, stack_with, Batch,
    DataError, Example, ExampleBuilder, ExampleCamera, SampleFrame, SparseBev,
};
pub use selection::{
    interact_frames, FrameSelection, FrameSelector, InteractTrace, EVENT_WINDOW_S,
};
