//! Every k×k convolution shape of the compact detector's BEV stream (256 × 256 input, stem at
//! stride 2), each alone on batch 1 with a bias (batch norm folded in, as the node runs it).
//! Throughput is in FLOPs (2 per multiply–add): criterion's "elem/s" are FLOP/s.
//! Run: `cargo bench --bench detector_convs`.

use burn::tensor::module::conv2d;
use burn::tensor::ops::ConvOptions;
use burn::tensor::{Device, Distribution, Tensor};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use interaction_transformer::model::bev_backbone::ConvBnConfig;
use std::time::Duration;

/// One convolution: channels in → out, kernel, stride, dilation, input side (square).
struct Shape {
    name: &'static str,
    channels: [usize; 2],
    kernel: usize,
    stride: usize,
    dilation: usize,
    side: usize,
}

const SHAPES: [Shape; 10] = [
    Shape {
        name: "stem merge 16-32 k2 s2 @256",
        channels: [16, 32],
        kernel: 2,
        stride: 2,
        dilation: 1,
        side: 256,
    },
    Shape {
        name: "stage0 16-16 k3 @128",
        channels: [16, 16],
        kernel: 3,
        stride: 1,
        dilation: 1,
        side: 128,
    },
    Shape {
        name: "stage0 16-16 k3 d2 @128",
        channels: [16, 16],
        kernel: 3,
        stride: 1,
        dilation: 2,
        side: 128,
    },
    Shape {
        name: "stage1 entry 32-64 k3 s2 @128",
        channels: [32, 64],
        kernel: 3,
        stride: 2,
        dilation: 1,
        side: 128,
    },
    Shape {
        name: "stage1 32-32 k3 @64",
        channels: [32, 32],
        kernel: 3,
        stride: 1,
        dilation: 1,
        side: 64,
    },
    Shape {
        name: "stage2 entry 64-96 k3 s2 @64",
        channels: [64, 96],
        kernel: 3,
        stride: 2,
        dilation: 1,
        side: 64,
    },
    Shape {
        name: "stage2 48-48 k3 @32",
        channels: [48, 48],
        kernel: 3,
        stride: 1,
        dilation: 1,
        side: 32,
    },
    Shape {
        name: "stage3 entry 96-128 k3 s2 @32",
        channels: [96, 128],
        kernel: 3,
        stride: 2,
        dilation: 1,
        side: 32,
    },
    Shape {
        name: "stage3 64-64 k3 @16",
        channels: [64, 64],
        kernel: 3,
        stride: 1,
        dilation: 1,
        side: 16,
    },
    Shape {
        name: "smooth 64-64 k3 @64",
        channels: [64, 64],
        kernel: 3,
        stride: 1,
        dilation: 1,
        side: 64,
    },
];

fn bench_convs(c: &mut Criterion) {
    let device = Device::default();
    let mut group = c.benchmark_group("detector_convs");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(3));
    for shape in &SHAPES {
        let [c_in, c_out] = shape.channels;
        let k = shape.kernel;
        let x = Tensor::<4>::random(
            [1, c_in, shape.side, shape.side],
            Distribution::Uniform(0.0, 1.0),
            &device,
        );
        let weight =
            Tensor::<4>::random([c_out, c_in, k, k], Distribution::Normal(0.0, 0.1), &device);
        let bias = Tensor::<1>::random([c_out], Distribution::Normal(0.0, 0.1), &device);
        // Padded as the detector's units are ("same" size, divided by the stride).
        let pad = shape.dilation * (k - 1) / 2;
        let options = ConvOptions::new([shape.stride; 2], [pad; 2], [shape.dilation; 2], 1);
        let (flops, _) = ConvBnConfig::new(shape.channels, k)
            .with_stride(shape.stride)
            .with_dilation(shape.dilation)
            .flops([shape.side; 2]);
        group.throughput(Throughput::Elements(flops));
        group.bench_function(shape.name, |b| {
            b.iter(|| {
                conv2d(
                    x.clone(),
                    weight.clone(),
                    Some(bias.clone()),
                    options.clone(),
                )
                .into_data()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_convs);
criterion_main!(benches);
