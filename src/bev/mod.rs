//! Bird's-eye-view input representation (paper §III-A): the BEV grid geometry, the
//! multi-sweep LiDAR voxelizer, the ground estimate it uses where no map gives an elevation,
//! and a picture of its output.

pub mod geometry;
pub mod ground;
pub mod render;
pub mod voxelizer;

pub use geometry::BevGeometry;
pub use ground::GroundEstimateConfig;
pub use render::render_bev;
pub use voxelizer::{BevTensor, MapChannels, SweepInput, Voxelizer, VoxelizerConfig};
