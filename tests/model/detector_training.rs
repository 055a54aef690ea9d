//! Training the detector (paper §III-E) on the Flex CPU backend: a tiny detector overfits a tiny
//! batch, save → load is exact, the camera path trains, and torchvision ResNet-18 weights land
//! where their names say.

use std::collections::HashMap;
use std::time::Instant;

use crate::support::actors::label;
use crate::support::tiny::{tiny_camera_model, tiny_perception, tiny_train};
use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::store::bridge::to_data;
use burn::store::ModuleSnapshot;
use burn::tensor::{Tensor, TensorData};
use interaction_transformer::bev::{BevGeometry, BevTensor, VoxelizerConfig};
use interaction_transformer::boxes::BevBox;
use interaction_transformer::camera::CameraIntrinsics;
use interaction_transformer::inference::{default_device, TrainedModel};
use interaction_transformer::model::bev_backbone::BevBackboneConfig;
use interaction_transformer::model::continuous_fusion::occupied_cell_heights;
use interaction_transformer::model::detection_targets::TargetConfig;
use interaction_transformer::model::image_stream::ImageStreamConfig;
use interaction_transformer::model::try_init_seeded;
use interaction_transformer::model::{
    decode_detections, ActorLabel, CameraBatch, CameraView, DetectionTargets, Detector,
    DetectorConfig, FusionError, FusionGeometry, FusionSample, ResNetWeightsError,
};
use interaction_transformer::ros::msgs::sensor_msgs::CameraInfo;
use interaction_transformer::train::{self, RunOptions, TrainConfig};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use safetensors::tensor::{Dtype, TensorView};

fn floats(data: TensorData) -> Vec<f32> {
    data.try_to_vec::<f32>().expect("f32 data")
}

/// 16 m × 16 m around x = 0..16, y = −8..8 at 0.5 m: 32 × 32 cells.
fn grid() -> BevGeometry {
    BevGeometry {
        x_min_m: 0.0,
        x_max_m: 16.0,
        y_min_m: -8.0,
        y_max_m: 8.0,
        resolution_m: 0.5,
    }
}

/// `[C, 32, 32]` with each box's footprint painted into `channel` and its front half into
/// `channel + 1`.
fn paint(boxes: &[BevBox], channels: usize, channel: usize) -> Vec<f32> {
    let g = grid();
    let (rows, cols) = (g.rows(), g.cols());
    let mut data = vec![0.0; channels * rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            let (x, y) = g.cell_centre(r, c);
            for b in boxes {
                let (s, co) = b.yaw_rad.sin_cos();
                let (dx, dy) = (x - b.x_m, y - b.y_m);
                let (along, across) = (co * dx + s * dy, -s * dx + co * dy);
                if along.abs() <= b.length_m / 2.0 && across.abs() <= b.width_m / 2.0 {
                    data[(channel * rows + r) * cols + c] = 1.0;
                    if along > 0.0 {
                        data[((channel + 1) * rows + r) * cols + c] = 1.0;
                    }
                }
            }
        }
    }
    data
}

/// Output stride 4 (2 m feature cells); positives within 1.5 m of a label's centre.
fn tiny_config(input_channels: usize) -> DetectorConfig {
    DetectorConfig::new(
        BevBackboneConfig::new(input_channels, 8, 2, vec![8, 16, 16], vec![1, 1, 1], 4, 16),
        16,
    )
    .with_targets(TargetConfig::new().with_positive_radius_m(1.5))
}

/// Two samples with different actor counts.
fn scene() -> (Vec<f32>, Vec<Vec<ActorLabel>>) {
    let first = [
        BevBox::new(5.2, -3.1, 4.4, 1.9, 0.3),
        BevBox::new(11.0, 2.5, 4.0, 1.8, -2.6),
    ];
    let second = [BevBox::new(8.4, 4.0, 4.8, 2.0, 1.7)];
    let mut bev = paint(&first, 4, 0);
    bev.extend(paint(&second, 4, 0));
    let labels = vec![
        first.iter().copied().map(label).collect(),
        second.iter().copied().map(label).collect(),
    ];
    (bev, labels)
}

fn named_params(module: &impl ModuleSnapshot) -> HashMap<String, Vec<f32>> {
    module
        .collect(None, None, false)
        .into_iter()
        .filter_map(|t| {
            let data = to_data(&t).ok()?.try_to_vec::<f32>().ok()?;
            Some((t.name.clone(), data))
        })
        .collect()
}

#[test]
fn a_tiny_detector_overfits_a_tiny_batch_and_reloads_exactly() {
    let device = default_device().autodiff();
    // A fixed initialisation. Tests running beside this one draw from the same device RNG,
    // so under load the draw can still differ: at 60 steps 3 of 12 seeds missed the IoU 0.5
    // check below, at 120 none did.
    let config = tiny_config(4);
    let mut model = try_init_seeded(&device, 1, || config.init(&device)).expect("valid config");
    let (bev, labels) = scene();
    let input = Tensor::<4>::from_data(TensorData::new(bev, [2, 4, 32, 32]), &device);
    let targets = DetectionTargets::build(&labels, &grid(), 4, &config.targets)
        .expect("valid labels")
        .to_tensors(&device);
    assert!(targets.positives >= 3);
    let mut optimizer = AdamConfig::new().init();
    let started = Instant::now();
    let mut losses = Vec::new();
    // 120 steps: the loss falls 10× in about 20-30; the rest lets the batch-norm running
    // statistics (momentum 0.1) settle for the inference check below.
    for _ in 0..120 {
        let head = model.forward(input.clone(), None).head;
        let loss = config.loss.loss(head, &targets).total;
        losses.push(floats(loss.clone().into_data())[0]);
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        model = optimizer.step(1e-2, model, grads);
    }
    let (first, last) = (losses[0], *losses.last().unwrap());
    let steps_to_10x = losses.iter().position(|&l| first / l > 10.0);
    println!(
        "{} Adam steps in {:.2} s: loss {first:.3} → {last:.4}, 10× lower after {steps_to_10x:?}",
        losses.len(),
        started.elapsed().as_secs_f64()
    );
    assert!(first / last > 10.0, "{losses:?}");

    // The trained model, for inference, saved and loaded into a fresh one: identical output.
    let trained = model.valid();
    let flex = default_device();
    let input = input.inner();
    let before = floats(trained.forward(input.clone(), None).head.into_data());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("detector.bpk");
    trained.clone().save_file(&path).expect("save");
    let fresh = try_init_seeded(&flex, 0, || config.init(&flex)).unwrap();
    let fresh_out = floats(fresh.forward(input.clone(), None).head.into_data());
    assert_ne!(fresh_out, before);
    let loaded = fresh.try_load_file(&path).expect("load");
    assert_eq!(floats(loaded.forward(input, None).head.into_data()), before);

    // The overfitted boxes come back out of the decoder.
    let out = trained.forward(
        Tensor::from_data(TensorData::new(scene().0, [2, 4, 32, 32]), &flex),
        None,
    );
    let detections = decode_detections(out.head, &grid(), 4, &config.decode).unwrap();
    for (b, sample) in labels.iter().enumerate() {
        for actor in sample {
            let found = detections
                .iter()
                .any(|d| d.batch == b && d.bbox.iou(&actor.bbox) > 0.5);
            assert!(found, "sample {b}: {actor:?} not in {detections:?}");
        }
    }
}

/// A 64 × 64 px pinhole camera (f = 32 px, ±45° field of view).
fn camera_info() -> CameraInfo {
    CameraInfo {
        width: 64,
        height: 64,
        k: [32.0, 0.0, 31.5, 0.0, 32.0, 31.5, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [
            32.0, 0.0, 31.5, 0.0, 0.0, 32.0, 31.5, 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
        ..CameraInfo::default()
    }
}

/// A camera 1.5 m above base_link looking along +x: optical (x, y, z) = (−y, −z, x).
fn camera_from_base() -> Isometry3<f64> {
    let optical_from_base = Matrix3::new(0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0);
    let rotation =
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(optical_from_base));
    let base_from_camera = Isometry3::from_parts(
        Translation3::from(Vector3::new(0.0, 0.0, 1.5)),
        rotation.inverse(),
    );
    base_from_camera.inverse()
}

#[test]
fn the_camera_path_fuses_and_trains_the_image_stream() {
    let device = default_device().autodiff();
    let voxelizer = VoxelizerConfig {
        grid: grid(),
        max_sweeps: 1,
        map_channels: false,
        ..VoxelizerConfig::default()
    };
    let channels = voxelizer.channels();
    let actors = [
        BevBox::new(6.0, -1.0, 4.4, 1.9, 0.2),
        BevBox::new(10.0, 3.0, 4.0, 1.8, -0.3),
    ];
    // Footprints at Z bin 2 (0.5–1.0 m above the ground) and 3.
    let data = paint(&actors, channels, 2);
    let bev = BevTensor {
        channels,
        rows: 32,
        cols: 32,
        data: data.clone(),
    };
    let heights = occupied_cell_heights(&bev, &voxelizer, 4).expect("matching shapes");
    assert!(heights
        .iter()
        .flatten()
        .all(|&h| (0.75..=1.25).contains(&h)));

    let config = tiny_config(channels).with_image(Some(
        ImageStreamConfig::new()
            .with_base_width(4)
            .with_output_channels(8),
    ));
    let fusion = config.fusion().expect("camera stream");
    let intrinsics = CameraIntrinsics::from_camera_info(&camera_info()).unwrap();
    let cameras = [CameraView {
        intrinsics: &intrinsics,
        camera_from_base: camera_from_base(),
    }];
    let samples = [FusionSample {
        cell_heights_m: &heights,
        cameras: &cameras,
    }];
    let geometry = FusionGeometry::build(&fusion, &grid(), 4, [64, 64], &samples).unwrap();
    assert!(geometry.fused_cells() > 10, "{}", geometry.fused_cells());
    let geometry = geometry.to_tensors(&device);

    let mut model: Detector = try_init_seeded(&device, 2, || config.init(&device)).unwrap();
    assert!(model.has_image_stream());
    let input = Tensor::<4>::from_data(TensorData::new(data, [1, channels, 32, 32]), &device);
    // 64 px, so that layer4 (stride 32) is 2 × 2: at 1 × 1 its batch norm would zero the
    // gradient of the conv before it.
    let pixels: Vec<f32> = (0..3 * 64 * 64).map(|i| (i % 97) as f32 / 97.0).collect();
    let images = Tensor::<4>::from_data(TensorData::new(pixels, [1, 3, 64, 64]), &device);
    let camera = CameraBatch::new(&images, &geometry).expect("the planned image batch");
    let small = Tensor::<4>::zeros([1, 3, 32, 64], &device);
    assert!(matches!(
        CameraBatch::new(&small, &geometry),
        Err(FusionError::ImageBatch { .. })
    ));
    let lidar_only = floats(model.forward(input.clone(), None).features.into_data());
    let fused = model.forward(input.clone(), Some(camera));
    assert_ne!(floats(fused.features.clone().into_data()), lidar_only);

    let labels = vec![actors.iter().copied().map(label).collect::<Vec<_>>()];
    let targets = DetectionTargets::build(&labels, &grid(), 4, &config.targets)
        .unwrap()
        .to_tensors(&device);
    let before = named_params(&model);
    let loss = config.loss.loss(fused.head, &targets).total;
    let grads = GradientsParams::from_grads(loss.backward(), &model);
    model = AdamConfig::new().init().step(1e-2, model, grads);
    let after = named_params(&model);
    for name in [
        "image.resnet.conv1.weight",
        "image.resnet.layer4.1.conv2.weight",
        "image.laterals.0.weight",
        "fusion.hidden.weight",
        "bev.stem.mix.conv.weight",
    ] {
        assert!(before[name] != after[name], "{name} did not change");
    }
}

/// torchvision ResNet-18 names and shapes at `base_width` w (fc is 10-way here).
fn torchvision_shapes(w: usize) -> Vec<(String, Vec<usize>)> {
    let mut shapes = vec![("conv1.weight".to_owned(), vec![w, 3, 7, 7])];
    let bn = |prefix: &str, c: usize, shapes: &mut Vec<(String, Vec<usize>)>| {
        for p in ["weight", "bias", "running_mean", "running_var"] {
            shapes.push((format!("{prefix}.{p}"), vec![c]));
        }
    };
    bn("bn1", w, &mut shapes);
    let mut c_in = w;
    for layer in 1..=4 {
        let c = w << (layer - 1);
        for block in 0..2 {
            let p = format!("layer{layer}.{block}");
            let first_in = if block == 0 { c_in } else { c };
            shapes.push((format!("{p}.conv1.weight"), vec![c, first_in, 3, 3]));
            bn(&format!("{p}.bn1"), c, &mut shapes);
            shapes.push((format!("{p}.conv2.weight"), vec![c, c, 3, 3]));
            bn(&format!("{p}.bn2"), c, &mut shapes);
            if block == 0 && layer > 1 {
                shapes.push((format!("{p}.downsample.0.weight"), vec![c, c_in, 1, 1]));
                bn(&format!("{p}.downsample.1"), c, &mut shapes);
            }
        }
        c_in = c;
    }
    shapes.push(("fc.weight".to_owned(), vec![10, 8 * w]));
    shapes.push(("fc.bias".to_owned(), vec![10]));
    shapes
}

/// Writes `shapes` as f32 tensors (tensor i holds i·1000 + 0, 1, 2, …) plus torchvision's
/// int64 `bn1.num_batches_tracked`, and returns the values by name.
fn write_safetensors(
    path: &std::path::Path,
    shapes: &[(String, Vec<usize>)],
) -> HashMap<String, Vec<f32>> {
    let values: Vec<(String, Vec<usize>, Vec<f32>)> = shapes
        .iter()
        .enumerate()
        .map(|(i, (name, shape))| {
            let n = shape.iter().product::<usize>();
            let v = (0..n).map(|j| (i * 1000 + j) as f32 * 1e-3).collect();
            (name.clone(), shape.clone(), v)
        })
        .collect();
    let bytes: Vec<(String, Vec<usize>, Vec<u8>)> = values
        .iter()
        .map(|(name, shape, v)| {
            let b = v.iter().flat_map(|x| x.to_le_bytes()).collect();
            (name.clone(), shape.clone(), b)
        })
        .collect();
    let tracked = 7i64.to_le_bytes().to_vec();
    let mut views: Vec<(String, TensorView<'_>)> = bytes
        .iter()
        .map(|(name, shape, b)| {
            let view = TensorView::new(Dtype::F32, shape.clone(), b).unwrap();
            (name.clone(), view)
        })
        .collect();
    views.push((
        "bn1.num_batches_tracked".to_owned(),
        TensorView::new(Dtype::I64, vec![], &tracked).unwrap(),
    ));
    safetensors::serialize_to_file(views, None, path).unwrap();
    values.into_iter().map(|(n, _, v)| (n, v)).collect()
}

/// The burn name of a torchvision parameter.
fn burn_name(torch: &str) -> String {
    let name = torch
        .replace(".downsample.0.", ".downsample.conv.")
        .replace(".downsample.1.", ".downsample.bn.");
    let is_bn = name.contains(".bn") || name.starts_with("bn1.");
    match name.rsplit_once('.') {
        Some((module, "weight")) if is_bn && !module.ends_with("conv") => format!("{module}.gamma"),
        Some((module, "bias")) if is_bn => format!("{module}.beta"),
        _ => name,
    }
}

#[test]
fn torchvision_resnet18_weights_land_where_their_names_say() {
    let device = default_device();
    let config = tiny_config(4).with_image(Some(
        ImageStreamConfig::new()
            .with_base_width(2)
            .with_output_channels(4),
    ));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("resnet18.safetensors");
    let shapes = torchvision_shapes(2);
    let written = write_safetensors(&path, &shapes);

    let detector = try_init_seeded(&device, 0, || config.init(&device)).unwrap();
    let untouched = named_params(&detector);
    let loaded = detector.with_imagenet_resnet18(&path).expect("weights fit");
    let params = named_params(&loaded);
    let mut checked = 0;
    for (torch, values) in &written {
        if torch.starts_with("fc.") {
            continue;
        }
        let name = format!("image.resnet.{}", burn_name(torch));
        assert_eq!(params.get(&name), Some(values), "{torch} → {name}");
        checked += 1;
    }
    assert_eq!(checked, 100); // 20 convs + 20 batch norms × 4
                              // The rest of the detector is left as it was.
    assert_eq!(
        params["bev.stem.mix.conv.weight"],
        untouched["bev.stem.mix.conv.weight"]
    );
    assert_eq!(
        params["image.laterals.0.weight"],
        untouched["image.laterals.0.weight"]
    );

    // A missing parameter, a wrong shape, an oversized claim: typed errors.
    let missing: Vec<_> = shapes
        .iter()
        .filter(|(n, _)| n != "layer3.1.bn2.running_var")
        .cloned()
        .collect();
    write_safetensors(&path, &missing);
    let err = try_init_seeded(&device, 0, || config.init(&device))
        .unwrap()
        .with_imagenet_resnet18(&path);
    match err {
        Err(ResNetWeightsError::Missing { missing, .. }) => {
            assert_eq!(missing, ["layer3.1.bn2.running_var"])
        }
        other => panic!("{other:?}"),
    }
    let mut wrong = shapes.clone();
    wrong[0].1 = vec![2, 3, 5, 5];
    write_safetensors(&path, &wrong);
    let err = try_init_seeded(&device, 0, || config.init(&device))
        .unwrap()
        .with_imagenet_resnet18(&path);
    assert!(
        matches!(err, Err(ResNetWeightsError::Mismatch { .. })),
        "{err:?}"
    );
    std::fs::write(&path, b"not a safetensors file").unwrap();
    assert!(matches!(
        try_init_seeded(&device, 0, || config.init(&device))
            .unwrap()
            .with_imagenet_resnet18(&path),
        Err(ResNetWeightsError::Format { .. })
    ));
    assert!(matches!(
        try_init_seeded(&device, 0, || tiny_config(4).init(&device))
            .unwrap()
            .with_imagenet_resnet18(&path),
        Err(ResNetWeightsError::NoImageStream)
    ));
    assert!(matches!(
        try_init_seeded(&device, 0, || config.init(&device))
            .unwrap()
            .with_imagenet_resnet18(&dir.path().join("absent.safetensors")),
        Err(ResNetWeightsError::File(_))
    ));
}

#[test]
fn the_compact_detector_runs_a_full_frame() {
    let device = default_device();
    let config = DetectorConfig::compact(42);
    let model = try_init_seeded(&device, 0, || config.init(&device)).unwrap();
    let geometry = BevGeometry {
        x_min_m: -20.0,
        x_max_m: 20.0,
        y_min_m: -20.0,
        y_max_m: 20.0,
        resolution_m: 0.15625,
    };
    let input: Vec<f32> = (0..42 * 256 * 256)
        .map(|i| if i % 13 == 0 { 1.0 } else { 0.0 })
        .collect();
    let input = Tensor::<4>::from_data(TensorData::new(input, [1, 42, 256, 256]), &device);
    let mut times_ms = Vec::new();
    for _ in 0..3 {
        let started = Instant::now();
        let out = model.forward(input.clone(), None);
        assert_eq!(out.features.dims(), [1, 64, 64, 64]);
        let detections = decode_detections(out.head, &geometry, 4, &config.decode).unwrap();
        assert!(detections.len() <= config.decode.max_detections);
        times_ms.push(started.elapsed().as_secs_f64() * 1e3);
    }
    println!("compact detector forward + decode on [1, 42, 256, 256]: {times_ms:.1?} ms");
}

#[test]
fn itx_train_starts_the_camera_stream_from_a_torchvision_resnet18_file() {
    let files = tempfile::tempdir().unwrap();
    let path = files.path().join("resnet18.safetensors");
    let written = write_safetensors(&path, &torchvision_shapes(4));
    let perception = tiny_perception();
    let mut params = tiny_train(1, 1, 1);
    // Adam moves each weight by about the learning rate: the file's values stay within it.
    params.learning_rate = 1e-9;
    params.resnet18_safetensors = Some(path.clone());
    let config = TrainConfig::new(
        tiny_camera_model(perception.bev.clone()),
        perception.clone(),
        params.clone(),
    );
    let out = tempfile::tempdir().unwrap();
    let device = default_device();
    train::run(&config, &device, out.path(), RunOptions::default()).unwrap();
    let trained = TrainedModel::load(out.path(), &device).unwrap();
    let loaded = named_params(trained.net());
    let conv1 = &loaded["detector.image.resnet.conv1.weight"];
    let expected = &written["conv1.weight"];
    assert_eq!(conv1.len(), expected.len());
    let moved = conv1
        .iter()
        .zip(expected)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(moved < 1e-6, "conv1 moved {moved} from the file's values");

    // A file for another width does not fit, and the run says so.
    let wide = files.path().join("wide.safetensors");
    write_safetensors(&wide, &torchvision_shapes(8));
    params.resnet18_safetensors = Some(wide);
    let config = TrainConfig::new(
        tiny_camera_model(perception.bev.clone()),
        perception,
        params,
    );
    let err = train::run(&config, &device, out.path(), RunOptions::default()).unwrap_err();
    assert!(err.to_string().contains("wide.safetensors"), "{err}");
}
