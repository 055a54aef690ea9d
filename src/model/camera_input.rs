//! The cameras of a batch as the detector's image stream takes them (paper §III-B): each
//! image resized to the stream's input size, its calibration with it, and the continuous
//! fusion's gather planned from each frame's occupied cells.
//!
//! A camera whose calibration is for another image size than it delivers (a `camera_info`
//! from before a resolution change) is left out rather than fused at the wrong pixels; a
//! batch with no usable camera, or whose cameras see none of its occupied cells, runs LiDAR +
//! map only. Frames of one batch may have different cameras, or none (camera dropout).

use burn::tensor::{Device, Tensor, TensorData};
use nalgebra::Isometry3;

use super::continuous_fusion::{
    CameraView, ContinuousFusionConfig, FusionError, FusionGeometry, FusionSample, FusionTensors,
    MAX_CAMERAS,
};
use super::image_stream::ImageStreamConfig;
use super::CameraBatch;
use crate::bev::BevGeometry;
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

/// One frame of a batch: the mean height of its points in each feature cell
/// ([`super::continuous_fusion::occupied_cell_heights`]) and its cameras.
#[derive(Debug, Clone, Copy)]
pub struct FrameCameras<'a> {
    pub cell_heights_m: &'a [Option<f32>],
    pub cameras: &'a [CameraFrame<'a>],
}

/// The image batch and gather plan of a batch of frames.
#[derive(Debug, Clone)]
pub struct PlannedCameras {
    /// `[cameras, 3, H, W]` RGB in [0, 1] at the image stream's input size.
    images: Tensor<4>,
    geometry: FusionTensors,
}

/// What planning needs to know of the detector.
#[derive(Debug, Clone, Copy)]
pub struct FusionLayout<'a> {
    pub grid: &'a BevGeometry,
    pub stream: &'a ImageStreamConfig,
    pub fusion: &'a ContinuousFusionConfig,
    pub stride: usize,
}

impl PlannedCameras {
    /// Cameras fused.
    pub fn count(&self) -> usize {
        self.images.dims()[0]
    }

    pub fn batch(&self) -> CameraBatch<'_> {
        CameraBatch::new(&self.images, &self.geometry)
            .expect("the images were stacked for this geometry")
    }

    /// Plans the fusion of each frame's cameras for a detector laid out as `layout`; `None`
    /// when no camera is usable or none sees an occupied cell.
    pub fn plan(
        layout: FusionLayout<'_>,
        frames: &[FrameCameras<'_>],
        device: &Device,
    ) -> Result<Option<Self>, FusionError> {
        let input_px = [layout.stream.input_width_px, layout.stream.input_height_px];
        let usable: Vec<Vec<(&CameraFrame<'_>, CameraIntrinsics)>> = frames
            .iter()
            .map(|frame| {
                frame
                    .cameras
                    .iter()
                    .filter(|camera| camera.is_consistent())
                    .filter_map(|camera| Some((camera, camera.intrinsics.resized(input_px)?)))
                    .take(MAX_CAMERAS)
                    .collect()
            })
            .collect();
        let count: usize = usable.iter().map(Vec::len).sum();
        if count == 0 {
            return Ok(None);
        }
        let views: Vec<Vec<CameraView<'_>>> = usable
            .iter()
            .map(|cameras| {
                cameras
                    .iter()
                    .map(|(camera, intrinsics)| CameraView {
                        intrinsics,
                        camera_from_base: camera.camera_from_base,
                    })
                    .collect()
            })
            .collect();
        let samples: Vec<FusionSample<'_>> = frames
            .iter()
            .zip(&views)
            .map(|(frame, views)| FusionSample {
                cell_heights_m: frame.cell_heights_m,
                cameras: views,
            })
            .collect();
        let input_hw = layout.stream.input_hw();
        let geometry = FusionGeometry::build(
            layout.fusion,
            layout.grid,
            layout.stride,
            input_hw,
            &samples,
        )?;
        if geometry.fused_cells() == 0 {
            return Ok(None); // no camera sees an occupied cell: nothing to fuse
        }
        let pixels: Vec<f32> = usable
            .iter()
            .flatten()
            .flat_map(|(camera, _)| camera.image.resized(input_px).to_chw_f32())
            .collect();
        let images = Tensor::from_data(
            TensorData::new(pixels, [count, 3, input_hw[0], input_hw[1]]),
            device,
        );
        Ok(Some(Self {
            images,
            geometry: geometry.to_tensors(device),
        }))
    }
}
