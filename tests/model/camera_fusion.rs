//! The camera path of a trained network's inference: the cameras near a frame are resized,
//! planned and fused into the BEV features (paper §III-B), and a frame runs LiDAR + map only
//! when no camera can be used.

use burn::tensor::Tensor;
use interaction_transformer::bev::BevTensor;
use interaction_transformer::camera::{CameraImage, CameraIntrinsics};
use interaction_transformer::inference::default_device;
use interaction_transformer::model::network::InteractionTransformerNet;
use interaction_transformer::model::{try_init_seeded, CameraFrame};
use interaction_transformer::sim::CameraConfig;

use crate::support::tiny::{tiny_camera_model, tiny_model, tiny_perception};

/// Every cell of the newest sweep's lowest Z bin occupied, so every cell has a height.
fn occupied_frame(net: &InteractionTransformerNet) -> BevTensor {
    let [channels, rows, cols] = net.input_shape();
    let mut data = vec![0.0; channels * rows * cols];
    data[..rows * cols].fill(1.0);
    BevTensor {
        channels,
        rows,
        cols,
        data,
    }
}

/// A 128 × 96 image with a diagonal colour ramp.
fn image() -> CameraImage {
    let (width, height) = (128u32, 96u32);
    let rgb = (0..width * height)
        .flat_map(|i| {
            let (x, y) = (i % width, i / width);
            [(2 * x) as u8, (2 * y) as u8, ((x + y) % 256) as u8]
        })
        .collect();
    CameraImage {
        stamp_ns: 0,
        frame_id: "camera_front".into(),
        width,
        height,
        rgb,
    }
}

fn intrinsics([width, height]: [u32; 2]) -> CameraIntrinsics {
    let f = f64::from(width) * 0.5;
    CameraIntrinsics::pinhole(
        "camera_front",
        [width, height],
        [f, f],
        [f64::from(width) / 2.0 - 0.5, f64::from(height) / 2.0 - 0.5],
    )
    .unwrap()
}

fn features(tensor: Tensor<4>) -> Vec<f32> {
    tensor.into_data().try_to_vec::<f32>().unwrap()
}

#[test]
fn a_calibrated_camera_is_fused_and_a_stale_calibration_is_left_out() {
    let device = default_device();
    let config = tiny_camera_model(tiny_perception().bev);
    let net = try_init_seeded(&device, 3, || config.init(&device)).unwrap();
    assert!(net.has_image_stream());
    let frame = occupied_frame(&net);
    let image = image();
    let camera_from_base = CameraConfig::default().base_from_camera().inverse();
    let calibrated = intrinsics([128, 96]);
    let camera = CameraFrame {
        image: &image,
        intrinsics: &calibrated,
        camera_from_base,
    };

    let lidar_only = net.detect_frame(&frame, &[], &device).unwrap();
    assert_eq!(lidar_only.cameras_fused, 0);
    let fused = net.detect_frame(&frame, &[camera], &device).unwrap();
    assert_eq!(fused.cameras_fused, 1);
    let (with, without) = (features(fused.features), features(lidar_only.features));
    let changed = with.iter().zip(&without).filter(|(a, b)| a != b).count();
    assert!(
        changed > with.len() / 20,
        "the image changed {changed} of {} feature values",
        with.len()
    );

    // A calibration for 64 × 48 px images while the camera sends 128 × 96: not fused at
    // the wrong pixels, the frame runs as without a camera.
    let stale = intrinsics([64, 48]);
    let stale_camera = CameraFrame {
        intrinsics: &stale,
        ..camera
    };
    let left_out = net.detect_frame(&frame, &[stale_camera], &device).unwrap();
    assert_eq!(left_out.cameras_fused, 0);
    assert_eq!(features(left_out.features), without);

    // Looking straight up (base +z taken to where the camera looks, base +x) it sees none of
    // the cells, all below it: LiDAR only.
    let turned = CameraFrame {
        camera_from_base: camera_from_base
            * nalgebra::Isometry3::rotation(nalgebra::Vector3::y() * std::f64::consts::FRAC_PI_2),
        ..camera
    };
    let blind = net.detect_frame(&frame, &[turned], &device).unwrap();
    assert_eq!(blind.cameras_fused, 0);
    assert_eq!(features(blind.features), without);

    // Weights without an image stream ignore cameras.
    let lidar_config = tiny_model(tiny_perception().bev);
    let lidar_net = try_init_seeded(&device, 3, || lidar_config.init(&device)).unwrap();
    assert!(!lidar_net.has_image_stream());
    let ignored = lidar_net.detect_frame(&frame, &[camera], &device).unwrap();
    assert_eq!(ignored.cameras_fused, 0);
}
