//! The cameras of one frame as the detector's image stream takes them (paper §III-B): each
//! image resized to the stream's input size, its calibration with it, and the continuous
//! fusion's gather planned from the frame's occupied cells.
//!
//! A camera whose calibration is for another image size than it delivers (a `camera_info`
//! from before a resolution change) is left out rather than fused at the wrong pixels; a
//! frame with no usable camera, or whose cameras see none of its occupied cells, runs LiDAR +
//! map only.

use burn::tensor::{Device, Tensor, TensorData};
use nalgebra::Isometry3;

use super::continuous_fusion::{
    occupied_cell_heights, CameraView, ContinuousFusionConfig, FusionError, FusionGeometry,
    FusionSample, FusionTensors, MAX_CAMERAS,
};
use super::image_stream::ImageStreamConfig;
use super::CameraBatch;
use crate::bev::{BevTensor, VoxelizerConfig};
use crate::camera::{CameraImage, CameraIntrinsics};

/// One camera's newest image near a sweep, with what places it.
#[derive(Debug, Clone, Copy)]
pub struct CameraFrame<'a> {
    pub image: &'a CameraImage,
    pub intrinsics: &'a CameraIntrinsics,
    /// Maps points in the sweep's `base_link` to the camera's optical frame.
    pub camera_from_base: Isometry3<f64>,
}

impl CameraFrame<'_> {
    /// Whether the calibration is for the images the camera delivers.
    fn is_consistent(&self) -> bool {
        [self.intrinsics.width_px(), self.intrinsics.height_px()]
            == [self.image.width, self.image.height]
    }
}

/// The image batch and gather plan of one frame.
#[derive(Debug, Clone)]
pub struct FrameCameras {
    /// `[cameras, 3, H, W]` RGB in [0, 1] at the image stream's input size.
    images: Tensor<4>,
    geometry: FusionTensors,
}

impl FrameCameras {
    /// Cameras fused.
    pub fn count(&self) -> usize {
        self.images.dims()[0]
    }

    pub fn batch(&self) -> CameraBatch<'_> {
        CameraBatch::new(&self.images, &self.geometry)
            .expect("the images were stacked for this geometry")
    }

    /// Plans the fusion of `cameras` into the BEV frame `bev` (not yet encoded: its channels
    /// are occupancies) for a detector with `stream` and `fusion` at `stride`; `None` when no
    /// camera is usable or none sees an occupied cell.
    pub fn plan(
        bev: &BevTensor,
        voxelizer: &VoxelizerConfig,
        stream: &ImageStreamConfig,
        fusion: &ContinuousFusionConfig,
        stride: usize,
        cameras: &[CameraFrame<'_>],
        device: &Device,
    ) -> Result<Option<Self>, FusionError> {
        let input_px = [stream.input_width_px, stream.input_height_px];
        let usable: Vec<(&CameraFrame<'_>, CameraIntrinsics)> = cameras
            .iter()
            .filter(|camera| camera.is_consistent())
            .filter_map(|camera| Some((camera, camera.intrinsics.resized(input_px)?)))
            .take(MAX_CAMERAS)
            .collect();
        if usable.is_empty() {
            return Ok(None);
        }
        let views: Vec<CameraView<'_>> = usable
            .iter()
            .map(|(camera, intrinsics)| CameraView {
                intrinsics,
                camera_from_base: camera.camera_from_base,
            })
            .collect();
        let heights = occupied_cell_heights(bev, voxelizer, stride)?;
        let sample = FusionSample {
            cell_heights_m: &heights,
            cameras: &views,
        };
        let input_hw = stream.input_hw();
        let geometry = FusionGeometry::build(fusion, &voxelizer.grid, stride, input_hw, &[sample])?;
        if geometry.valid_neighbours() == 0 {
            return Ok(None); // no camera sees an occupied cell: nothing to fuse
        }
        let pixels: Vec<f32> = usable
            .iter()
            .flat_map(|(camera, _)| camera.image.resized_chw_f32(input_px))
            .collect();
        let images = Tensor::from_data(
            TensorData::new(pixels, [usable.len(), 3, input_hw[0], input_hw[1]]),
            device,
        );
        Ok(Some(Self {
            images,
            geometry: geometry.to_tensors(device),
        }))
    }
}
