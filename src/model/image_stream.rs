//! The image stream of the detector backbone (paper §III-B): "a ResNet-18 pre-trained on
//! ImageNet" over the RGB camera images, whose "multi-scale image feature maps from each
//! ResNet-18 residual block" a feature pyramid network aggregates into one map at stride 4.
//!
//! [`ResNet18`] keeps torchvision's module names (`conv1`, `bn1`, `layer1.0.conv1`, …,
//! `layer2.0.downsample.{0,1}` as `downsample.{conv,bn}`) so ImageNet weights load by name
//! (see [`super::resnet_weights`]). Input: `[B, 3, H, W]` RGB in [0, 1], normalized here with
//! the ImageNet mean and standard deviation torchvision's weights expect.

use burn::config::Config;
use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::pool::{MaxPool2d, MaxPool2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig2d};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor};

use super::bev_backbone::{conv_flops, fpn_top_down, strided_hw, ConvBn, ConvBnConfig};

/// ImageNet channel statistics of torchvision's pretrained weights (RGB).
const IMAGENET_MEAN: [f32; 3] = [0.485, 0.456, 0.406];
const IMAGENET_STD: [f32; 3] = [0.229, 0.224, 0.225];

/// Stride of the image feature map the stream outputs (that of `layer1`).
pub const IMAGE_FEATURE_STRIDE: usize = 4;

fn conv(channels: [usize; 2], kernel: usize, stride: usize, device: &Device) -> Conv2d {
    let pad = kernel / 2;
    Conv2dConfig::new(channels, [kernel; 2])
        .with_stride([stride; 2])
        .with_padding(PaddingConfig2d::Explicit(pad, pad, pad, pad))
        .with_bias(false)
        .init(device)
}

/// torchvision's `downsample` of a strided block: 1×1 conv + batch norm.
#[derive(Module, Debug)]
struct Downsample {
    conv: Conv2d,
    bn: BatchNorm,
}

/// torchvision's `BasicBlock`: two 3×3 conv + BN, a shortcut, ReLU.
#[derive(Module, Debug)]
struct BasicBlock {
    conv1: Conv2d,
    bn1: BatchNorm,
    conv2: Conv2d,
    bn2: BatchNorm,
    downsample: Option<Downsample>,
}

impl BasicBlock {
    fn new(channels: [usize; 2], stride: usize, device: &Device) -> Self {
        let downsample = (stride != 1 || channels[0] != channels[1]).then(|| Downsample {
            conv: conv(channels, 1, stride, device),
            bn: BatchNormConfig::new(channels[1]).init(device),
        });
        Self {
            conv1: conv(channels, 3, stride, device),
            bn1: BatchNormConfig::new(channels[1]).init(device),
            conv2: conv([channels[1]; 2], 3, 1, device),
            bn2: BatchNormConfig::new(channels[1]).init(device),
            downsample,
        }
    }

    fn flops(channels: [usize; 2], stride: usize, in_hw: [usize; 2]) -> (u64, [usize; 2]) {
        let out_hw = strided_hw(in_hw, stride);
        let shortcut = if stride != 1 || channels[0] != channels[1] {
            conv_flops(channels, 1, out_hw)
        } else {
            0
        };
        let convs = conv_flops(channels, 3, out_hw) + conv_flops([channels[1]; 2], 3, out_hw);
        (convs + shortcut, out_hw)
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let shortcut = match &self.downsample {
            Some(d) => d.bn.forward(d.conv.forward(x.clone())), // [B, C_out, H/s, W/s]
            None => x.clone(),
        };
        let y = relu(self.bn1.forward(self.conv1.forward(x))); // [B, C_out, H/s, W/s]
        let y = self.bn2.forward(self.conv2.forward(y)); // [B, C_out, H/s, W/s]
        relu(y + shortcut)
    }
}

/// Input size and widths of the ResNet-18 and of the FPN on top of it.
#[derive(Config, Debug, PartialEq)]
pub struct ImageStreamConfig {
    /// Every camera image is resized to this many pixels across (and its calibration with
    /// it) before the ResNet; the paper's images are 800 × 450.
    #[config(default = 800)]
    pub input_width_px: u32,
    #[config(default = 450)]
    pub input_height_px: u32,
    /// Width of `conv1` and `layer1`; each later layer doubles it. torchvision's ResNet-18
    /// (and its ImageNet weights) is 64.
    #[config(default = 64)]
    pub base_width: usize,
    /// Channels of the FPN output map.
    #[config(default = 64)]
    pub output_channels: usize,
}

/// ResNet-18 with torchvision's parameter names.
#[derive(Module, Debug)]
pub struct ResNet18 {
    conv1: Conv2d,
    bn1: BatchNorm,
    maxpool: MaxPool2d,
    layer1: Vec<BasicBlock>,
    layer2: Vec<BasicBlock>,
    layer3: Vec<BasicBlock>,
    layer4: Vec<BasicBlock>,
}

impl ResNet18 {
    /// The four residual stages' outputs, strides 4, 8, 16, 32.
    pub fn forward(&self, rgb: Tensor<4>) -> [Tensor<4>; 4] {
        let x = relu(self.bn1.forward(self.conv1.forward(rgb))); // [B, w, H/2, W/2]
        let x = self.maxpool.forward(x); // [B, w, H/4, W/4]
        let run = |blocks: &[BasicBlock], x: Tensor<4>| blocks.iter().fold(x, |x, b| b.forward(x));
        let c1 = run(&self.layer1, x); // [B, w, H/4, W/4]
        let c2 = run(&self.layer2, c1.clone()); // [B, 2w, H/8, W/8]
        let c3 = run(&self.layer3, c2.clone()); // [B, 4w, H/16, W/16]
        let c4 = run(&self.layer4, c3.clone()); // [B, 8w, H/32, W/32]
        [c1, c2, c3, c4]
    }
}

/// ResNet-18 + FPN: RGB images → one feature map at stride 4.
#[derive(Module, Debug)]
pub struct ImageStream {
    resnet: ResNet18,
    /// 1×1 convs taking `layer1..layer4` to the output width.
    laterals: Vec<Conv2d>,
    smooth: ConvBn,
}

impl ImageStreamConfig {
    fn layer_widths(&self) -> [usize; 4] {
        [1, 2, 4, 8].map(|m| m * self.base_width)
    }

    pub fn init(&self, device: &Device) -> ImageStream {
        let [w1, w2, w3, w4] = self.layer_widths();
        let layer = |c_in: usize, c: usize, stride: usize| {
            vec![
                BasicBlock::new([c_in, c], stride, device),
                BasicBlock::new([c, c], 1, device),
            ]
        };
        let resnet = ResNet18 {
            conv1: conv([3, w1], 7, 2, device),
            bn1: BatchNormConfig::new(w1).init(device),
            maxpool: MaxPool2dConfig::new([3, 3])
                .with_strides([2, 2])
                .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                .init(),
            layer1: layer(w1, w1, 1),
            layer2: layer(w1, w2, 2),
            layer3: layer(w2, w3, 2),
            layer4: layer(w3, w4, 2),
        };
        let laterals = self
            .layer_widths()
            .iter()
            .map(|&c| Conv2dConfig::new([c, self.output_channels], [1, 1]).init(device))
            .collect();
        ImageStream {
            resnet,
            laterals,
            smooth: ConvBnConfig::new([self.output_channels; 2], 3).init(device),
        }
    }

    /// The `[rows, cols]` every image is resized to.
    pub fn input_hw(&self) -> [usize; 2] {
        [self.input_height_px as usize, self.input_width_px as usize]
    }

    /// FLOPs of one image of `image_hw` pixels (convolutions only, 2 per multiply–add).
    pub fn flops(&self, image_hw: [usize; 2]) -> u64 {
        let w = self.layer_widths();
        let conv1_hw = strided_hw(image_hw, 2);
        let mut total = conv_flops([3, w[0]], 7, conv1_hw);
        let mut hw = strided_hw(conv1_hw, 2);
        let mut c_in = w[0];
        for (i, &c) in w.iter().enumerate() {
            let stride = if i == 0 { 1 } else { 2 };
            let (first, out_hw) = BasicBlock::flops([c_in, c], stride, hw);
            let (second, _) = BasicBlock::flops([c, c], 1, out_hw);
            total += first + second + conv_flops([c, self.output_channels], 1, out_hw);
            hw = out_hw;
            c_in = c;
        }
        let out_hw = strided_hw(image_hw, IMAGE_FEATURE_STRIDE);
        total + conv_flops([self.output_channels; 2], 3, out_hw)
    }
}

impl ImageStream {
    pub fn resnet(&self) -> &ResNet18 {
        &self.resnet
    }

    /// Replaces the ResNet-18 (e.g. by one with ImageNet weights loaded).
    pub fn with_resnet(self, resnet: ResNet18) -> Self {
        Self { resnet, ..self }
    }

    /// `rgb`: `[B, 3, H, W]` in [0, 1] → features `[B, output_channels, ⌈H/4⌉, ⌈W/4⌉]`.
    pub fn forward(&self, rgb: Tensor<4>) -> Tensor<4> {
        let device = rgb.device();
        let stats = |v: [f32; 3]| Tensor::<1>::from_floats(v, &device).reshape([1, 3, 1, 1]);
        let normalized = (rgb - stats(IMAGENET_MEAN)) / stats(IMAGENET_STD); // [B, 3, H, W]
        let levels = self.resnet.forward(normalized);
        let top = fpn_top_down(levels.into(), &self.laterals); // [B, C_out, H/4, W/4]
        self.smooth.forward(top) // [B, C_out, H/4, W/4]
    }
}
