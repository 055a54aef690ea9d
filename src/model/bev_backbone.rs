//! The BEV stream of the detector backbone (paper §III-B, "Backbone Network Architecture"): a 2D
//! CNN over the `[B, C, H, W]` LiDAR + map tensor. "Inception-like blocks are stacked
//! sequentially with residual connections to extract multi-scale feature maps"; the maps of the
//! coarser stages are fused back into one map at the configured output stride, FPN-style
//! (1×1 laterals, nearest upsampling, addition, one 3×3 smoothing conv).
//!
//! Stage `i` works at stride `stem_stride · 2^i`; every stage after the first starts with a
//! stride-2 3×3 conv. Feature cell (i, j) of the output covers BEV cells
//! [i·s, (i+1)·s) × [j·s, (j+1)·s) for output stride s when H and W are multiples of s.

use burn::config::Config;
use burn::module::{Module, Param};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig2d};
use burn::tensor::activation::relu;
use burn::tensor::module::interpolate;
use burn::tensor::ops::{InterpolateMode, InterpolateOptions};
use burn::tensor::{Device, Tensor};
use rayon::prelude::*;

/// Multiply–add count of one convolution, counted as 2 FLOPs each.
pub(crate) fn conv_flops(channels: [usize; 2], kernel: usize, out_hw: [usize; 2]) -> u64 {
    2 * (channels[0] * channels[1] * kernel * kernel) as u64 * (out_hw[0] * out_hw[1]) as u64
}

/// Output size of a "same"-padded convolution with `stride`.
pub(crate) fn strided_hw(hw: [usize; 2], stride: usize) -> [usize; 2] {
    hw.map(|n| n.div_ceil(stride))
}

/// FPN top-down pathway: `levels` (finest first, each half the size of the one before) go
/// through their 1×1 `laterals`; from the coarsest down, each is upsampled (nearest) to the next
/// finer size and added. Returns the map at the finest level's size.
pub(crate) fn fpn_top_down(levels: Vec<Tensor<4>>, laterals: &[Conv2d]) -> Tensor<4> {
    let mut top: Option<Tensor<4>> = None;
    for (feature, lateral) in levels.into_iter().zip(laterals).rev() {
        let lateral = lateral.forward(feature); // [B, C_out, H_i, W_i]
        top = Some(match top {
            None => lateral,
            Some(coarse) => {
                let [_, _, h, w] = lateral.dims();
                let options =
                    InterpolateOptions::new(InterpolateMode::Nearest).with_output_size([h, w]);
                interpolate(coarse, options) + lateral // [B, C_out, H_i, W_i]
            }
        });
    }
    top.expect("at least one level")
}

/// A k×k convolution (no bias), batch norm and optionally ReLU: the unit every block here is
/// made of. Padding keeps the size (divided by the stride, rounded up).
#[derive(Config, Debug)]
pub struct ConvBnConfig {
    pub channels: [usize; 2],
    pub kernel: usize,
    #[config(default = 1)]
    pub stride: usize,
    #[config(default = 1)]
    pub dilation: usize,
    #[config(default = true)]
    pub relu: bool,
}

#[derive(Module, Debug)]
pub struct ConvBn {
    conv: Conv2d,
    bn: BatchNorm,
    relu: bool,
    /// The batch norm is folded into `conv` ([`ConvBn::fold_batch_norm`]) and skipped.
    folded: bool,
}

impl ConvBnConfig {
    pub fn init(&self, device: &Device) -> ConvBn {
        let pad = self.dilation * (self.kernel - 1) / 2;
        ConvBn {
            conv: Conv2dConfig::new(self.channels, [self.kernel; 2])
                .with_stride([self.stride; 2])
                .with_dilation([self.dilation; 2])
                .with_padding(PaddingConfig2d::Explicit(pad, pad, pad, pad))
                .with_bias(false)
                .init(device),
            bn: BatchNormConfig::new(self.channels[1]).init(device),
            relu: self.relu,
            folded: false,
        }
    }

    /// FLOPs on an input of `in_hw`, and the output size.
    pub fn flops(&self, in_hw: [usize; 2]) -> (u64, [usize; 2]) {
        let out_hw = strided_hw(in_hw, self.stride);
        (conv_flops(self.channels, self.kernel, out_hw), out_hw)
    }
}

impl ConvBn {
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let x = self.conv.forward(x); // [B, C_out, H/stride, W/stride]
        let x = if self.folded { x } else { self.bn.forward(x) };
        if self.relu {
            relu(x)
        } else {
            x
        }
    }

    /// For inference: the batch norm's running statistics and affine folded into the
    /// convolution, `W' = W·s` and bias `β − μ·s` with `s = γ / √(σ² + ε)` per output
    /// channel, so a frame skips the norm's four passes over the activation. The result
    /// computes the same function as the inference-mode original (to float rounding); it is
    /// not for training (the norm no longer sees the activations) nor for saving.
    pub fn fold_batch_norm(mut self) -> Self {
        if self.folded {
            return self;
        }
        let bn = &self.bn;
        let scale = bn.gamma.val() / (bn.running_var.value() + bn.epsilon).sqrt(); // [C_out]
        let shift = bn.beta.val() - bn.running_mean.value() * scale.clone(); // [C_out]
        let shift = match &self.conv.bias {
            Some(bias) => shift + bias.val() * scale.clone(),
            None => shift,
        };
        let [c_out] = scale.dims();
        let weight = self.conv.weight.val() * scale.reshape([c_out, 1, 1, 1]);
        self.conv.weight = Param::from_tensor(weight);
        self.conv.bias = Some(Param::from_tensor(shift));
        self.folded = true;
        self
    }
}

/// Inception-like residual block (§III-B): one 1×1 conv reduces the input to three branches of
/// `channels / 2` — kept as is, a 3×3 conv, a dilated 3×3 conv (a wider receptive field at
/// the same cost) — whose concatenation a 1×1 conv projects back to `channels`, added to the
/// input, then ReLU.
#[derive(Config, Debug)]
pub struct InceptionBlockConfig {
    pub channels: usize,
    /// Dilation of the third branch.
    #[config(default = 2)]
    pub dilation: usize,
}

#[derive(Module, Debug)]
pub struct InceptionBlock {
    reduce: ConvBn,
    conv3x3: ConvBn,
    dilated3x3: ConvBn,
    project: ConvBn,
    branch_channels: usize,
}

impl InceptionBlockConfig {
    fn branch_channels(&self) -> usize {
        (self.channels / 2).max(1)
    }

    fn parts(&self) -> [ConvBnConfig; 4] {
        let (c, b) = (self.channels, self.branch_channels());
        [
            ConvBnConfig::new([c, 3 * b], 1),
            ConvBnConfig::new([b, b], 3),
            ConvBnConfig::new([b, b], 3).with_dilation(self.dilation),
            ConvBnConfig::new([3 * b, c], 1).with_relu(false),
        ]
    }

    pub fn init(&self, device: &Device) -> InceptionBlock {
        let [reduce, conv3x3, dilated3x3, project] = self.parts().map(|p| p.init(device));
        InceptionBlock {
            reduce,
            conv3x3,
            dilated3x3,
            project,
            branch_channels: self.branch_channels(),
        }
    }

    /// FLOPs at `hw` (the block keeps the size).
    pub fn flops(&self, hw: [usize; 2]) -> u64 {
        self.parts().iter().map(|p| p.flops(hw).0).sum()
    }
}

impl InceptionBlock {
    /// [`ConvBn::fold_batch_norm`] on every unit.
    fn fold_batch_norm(self) -> Self {
        Self {
            reduce: self.reduce.fold_batch_norm(),
            conv3x3: self.conv3x3.fold_batch_norm(),
            dilated3x3: self.dilated3x3.fold_batch_norm(),
            project: self.project.fold_batch_norm(),
            ..self
        }
    }

    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let b = self.branch_channels;
        let reduced = self.reduce.forward(x.clone()); // [B, 3b, H, W]
        let branches = Tensor::cat(
            vec![
                reduced.clone().narrow(1, 0, b),                       // [B, b, H, W]
                self.conv3x3.forward(reduced.clone().narrow(1, b, b)), // [B, b, H, W]
                self.dilated3x3.forward(reduced.narrow(1, 2 * b, b)),  // [B, b, H, W]
            ],
            1,
        ); // [B, 3b, H, W]
        relu(self.project.forward(branches) + x) // [B, C, H, W]
    }
}

/// Rearranges each 2×2 block of cells into channels: `[B, C, H, W]` → `[B, 4C, H/2, W/2]`
/// (an odd last row or column is dropped; inputs are multiples of the output stride).
fn space_to_depth(x: Tensor<4>) -> Tensor<4> {
    let [b, c, h, w] = x.dims();
    let (h2, w2) = (h / 2, w / 2);
    x.narrow(2, 0, 2 * h2)
        .narrow(3, 0, 2 * w2)
        .reshape([b, c, h2, 2, w2, 2])
        .permute([0, 1, 3, 5, 2, 4]) // [B, C, 2, 2, H/2, W/2]
        .reshape([b, 4 * c, h2, w2])
}

/// The stem: a 1×1 conv mixes each cell's Z bins, sweeps and map channels (a plain matmul, cheap
/// at full resolution); at stride 2, a space-to-depth of 2×2 cells and a second 1×1 conv
/// make it a factorized 2×2 stride-2 conv. A dense 3×3 stride-2 conv over the 42-channel 256²
/// input cost 0.4 GFLOP and was the slowest layer on the CPU.
#[derive(Module, Debug)]
struct Stem {
    mix: ConvBn,
    merge: Option<ConvBn>,
    /// `merge` is the 2×2 stride-2 conv it stands for and reads the mixed map directly
    /// ([`Stem::fold_batch_norm`]).
    merge_is_strided: bool,
}

impl Stem {
    /// [`ConvBn::fold_batch_norm`], and `merge` turned into the 2×2 stride-2 conv it is: its
    /// weight `[C_out, 4·C, 1, 1]`, whose input channel `4c + 2i + j` is cell (i, j) of
    /// channel c after [`space_to_depth`], is exactly the kernel `[C_out, C, 2, 2]`. This
    /// skips the space-to-depth permute, a strided copy of the whole full-resolution map that
    /// cost more than the merge conv itself.
    fn fold_batch_norm(self) -> Self {
        if self.merge_is_strided {
            return self;
        }
        let merge = self.merge.map(|merge| {
            let mut merge = merge.fold_batch_norm();
            let [c_out, c_in4, _, _] = merge.conv.weight.dims();
            let weight = merge.conv.weight.val().reshape([c_out, c_in4 / 4, 2, 2]);
            merge.conv.weight = Param::from_tensor(weight);
            merge.conv.kernel_size = [2, 2];
            merge.conv.stride = [2, 2];
            merge.conv.padding = PaddingConfig2d::Explicit(0, 0, 0, 0);
            merge
        });
        Self {
            mix: self.mix.fold_batch_norm(),
            merge_is_strided: merge.is_some(),
            merge,
        }
    }

    fn forward(&self, bev: Tensor<4>) -> Tensor<4> {
        let x = self.mix.forward(bev); // [B, C_mix, H, W]
        match &self.merge {
            Some(merge) if self.merge_is_strided => merge.forward(x), // [B, C_stem, H/2, W/2]
            Some(merge) => merge.forward(space_to_depth(x)),          // [B, C_stem, H/2, W/2]
            None => x,
        }
    }
}

/// One resolution of the BEV stream: an optional stride-2 entry conv, then residual blocks.
#[derive(Module, Debug)]
struct BevStage {
    downsample: Option<ConvBn>,
    blocks: Vec<InceptionBlock>,
}

impl BevStage {
    fn fold_batch_norm(self) -> Self {
        Self {
            downsample: self.downsample.map(ConvBn::fold_batch_norm),
            blocks: self
                .blocks
                .into_iter()
                .map(InceptionBlock::fold_batch_norm)
                .collect(),
        }
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let mut x = match &self.downsample {
            Some(down) => down.forward(x), // [B, C_stage, H/2, W/2]
            None => x,
        };
        for block in &self.blocks {
            x = block.forward(x); // [B, C_stage, H, W]
        }
        x
    }
}

/// Widths, depths and strides of the BEV stream.
#[derive(Config, Debug, PartialEq)]
pub struct BevBackboneConfig {
    /// Channels C of the input tensor (Z bins × sweeps + map channels).
    pub input_channels: usize,
    pub stem_channels: usize,
    /// Stride of the stem (1 or 2).
    pub stem_stride: usize,
    /// Channels of each stage; stage `i` runs at stride `stem_stride · 2^i`.
    pub stage_channels: Vec<usize>,
    /// Inception blocks per stage.
    pub stage_blocks: Vec<usize>,
    /// Stride of the output map; a stage must run at it. Coarser stages are fused into it.
    pub output_stride: usize,
    /// Channels of the output map.
    pub output_channels: usize,
    /// The network reads each input value v as ln(1 + v) ([`InputFormat::encode`]). The voxel
    /// features are summed point weights (§III-A): a few hundredths on a far car, tens on the
    /// road beside the sensor. Compressing them keeps the dense near range from dominating the
    /// first layer's statistics and gradients, while an empty voxel stays 0 and the map
    /// channels' 0/1 stay ordered. Off by default so configs saved before it existed load as
    /// they were trained; both presets set it.
    #[config(default = false)]
    pub log_input: bool,
}

/// What [`BevBackbone::forward`] reads: the `[C, H, W]` shape of one frame and how the front
/// end's values are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InputFormat {
    pub shape: [usize; 3],
    /// ln(1 + v) of each value ([`BevBackboneConfig::log_input`]).
    pub log_input: bool,
}

impl InputFormat {
    /// Turns the front end's BEV values (whole `[C, H, W]` frames) into what the network
    /// reads, in place. Done on the host where the tensor is made, on the non-zero values
    /// only: most voxels are empty (ln 1 = 0), and the backend's element-wise `log1p` over
    /// the whole compact input took 18–45 ms of a frame on 2 cores, a quarter of the detector.
    pub fn encode(&self, values: &mut [f32]) {
        if self.log_input {
            values.par_chunks_mut(1 << 16).for_each(|chunk| {
                for v in chunk.iter_mut().filter(|v| **v != 0.0) {
                    *v = v.ln_1p();
                }
            });
        }
    }
}

/// The BEV stream: stem, stages, FPN fusion at the output stride.
#[derive(Module, Debug)]
pub struct BevBackbone {
    stem: Stem,
    stages: Vec<BevStage>,
    /// 1×1 convs taking each fused stage (finest first) to the output width.
    laterals: Vec<Conv2d>,
    smooth: ConvBn,
    /// Index of the first stage that is fused.
    first_fused: usize,
}

impl BevBackboneConfig {
    /// The input of one `rows × cols` frame.
    pub fn input_format(&self, rows: usize, cols: usize) -> InputFormat {
        InputFormat {
            shape: [self.input_channels, rows, cols],
            log_input: self.log_input,
        }
    }

    /// Stride of stage `i`.
    pub fn stage_stride(&self, i: usize) -> usize {
        self.stem_stride << i
    }

    /// Index of the stage at the output stride, if any.
    pub fn output_stage(&self) -> Option<usize> {
        (0..self.stage_channels.len()).find(|&i| self.stage_stride(i) == self.output_stride)
    }

    /// Whether the widths, depths and strides describe a buildable network.
    pub fn is_valid(&self) -> bool {
        let positive = |v: &[usize]| v.iter().all(|&n| n > 0);
        self.input_channels > 0
            && self.stem_channels > 0
            && matches!(self.stem_stride, 1 | 2)
            && !self.stage_channels.is_empty()
            && self.stage_channels.len() == self.stage_blocks.len()
            && self.stage_channels.len() <= 8
            && positive(&self.stage_channels)
            && self.output_channels > 0
            && self.output_stage().is_some()
    }

    /// (mix, merge) convs of the stem.
    fn stem(&self) -> (ConvBnConfig, Option<ConvBnConfig>) {
        if self.stem_stride == 1 {
            return (
                ConvBnConfig::new([self.input_channels, self.stem_channels], 1),
                None,
            );
        }
        let mix = (self.stem_channels / 2).max(1);
        (
            ConvBnConfig::new([self.input_channels, mix], 1),
            Some(ConvBnConfig::new([4 * mix, self.stem_channels], 1)),
        )
    }

    /// (entry conv, block) configs of stage `i`.
    fn stage(&self, i: usize) -> (Option<ConvBnConfig>, InceptionBlockConfig) {
        let c = self.stage_channels[i];
        let c_in = if i == 0 {
            self.stem_channels
        } else {
            self.stage_channels[i - 1]
        };
        let entry = (i > 0 || c_in != c)
            .then(|| ConvBnConfig::new([c_in, c], 3).with_stride(if i > 0 { 2 } else { 1 }));
        (entry, InceptionBlockConfig::new(c))
    }

    fn smooth(&self) -> ConvBnConfig {
        ConvBnConfig::new([self.output_channels; 2], 3)
    }

    /// Builds the stream. Panics on a config that is not [`is_valid`](Self::is_valid):
    /// [`super::DetectorConfig::validate`] checks it first with a typed error.
    pub fn init(&self, device: &Device) -> BevBackbone {
        assert!(self.is_valid(), "invalid BEV backbone config {self:?}");
        let first_fused = self.output_stage().expect("checked by is_valid");
        let stages = (0..self.stage_channels.len())
            .map(|i| {
                let (entry, block) = self.stage(i);
                BevStage {
                    downsample: entry.map(|e| e.init(device)),
                    blocks: (0..self.stage_blocks[i])
                        .map(|_| block.init(device))
                        .collect(),
                }
            })
            .collect();
        let laterals = self.stage_channels[first_fused..]
            .iter()
            .map(|&c| Conv2dConfig::new([c, self.output_channels], [1, 1]).init(device))
            .collect();
        BevBackbone {
            stem: {
                let (mix, merge) = self.stem();
                Stem {
                    mix: mix.init(device),
                    merge: merge.map(|m| m.init(device)),
                    merge_is_strided: false,
                }
            },
            stages,
            laterals,
            smooth: self.smooth().init(device),
            first_fused,
        }
    }

    /// FLOPs of one forward pass over an `[input_channels, rows, cols]` input (batch 1),
    /// counting convolutions only (2 per multiply–add).
    pub fn flops(&self, bev_hw: [usize; 2]) -> u64 {
        let first_fused = self.output_stage().unwrap_or(usize::MAX);
        let (mix, merge) = self.stem();
        let (mut total, mut hw) = mix.flops(bev_hw);
        if let Some(merge) = merge {
            hw = strided_hw(hw, 2);
            total += merge.flops(hw).0;
        }
        let mut out_hw = hw;
        for i in 0..self.stage_channels.len() {
            let (entry, block) = self.stage(i);
            if let Some(entry) = entry {
                let (flops, next) = entry.flops(hw);
                total += flops;
                hw = next;
            }
            total += self.stage_blocks[i] as u64 * block.flops(hw);
            if i == first_fused {
                out_hw = hw;
            }
            if i >= first_fused {
                total += conv_flops([self.stage_channels[i], self.output_channels], 1, hw);
            }
        }
        total + self.smooth().flops(out_hw).0
    }
}

impl BevBackbone {
    /// `bev`: `[B, C, H, W]`, encoded by [`InputFormat::encode`] → features
    /// `[B, output_channels, H/s, W/s]`.
    pub fn forward(&self, bev: Tensor<4>) -> Tensor<4> {
        let mut x = self.stem.forward(bev); // [B, C_stem, H/stem_stride, W/stem_stride]
        let mut fused = Vec::with_capacity(self.laterals.len());
        for (i, stage) in self.stages.iter().enumerate() {
            x = stage.forward(x); // [B, C_i, H/stride_i, W/stride_i]
            if i >= self.first_fused {
                fused.push(x.clone());
            }
        }
        let top = fpn_top_down(fused, &self.laterals); // [B, C_out, H/s, W/s]
        self.smooth.forward(top) // [B, C_out, H/s, W/s]
    }

    /// [`ConvBn::fold_batch_norm`] on every unit of the stream.
    pub fn fold_batch_norm(self) -> Self {
        Self {
            stem: self.stem.fold_batch_norm(),
            stages: self
                .stages
                .into_iter()
                .map(BevStage::fold_batch_norm)
                .collect(),
            smooth: self.smooth.fold_batch_norm(),
            ..self
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::module::RunningState;

    #[test]
    fn flops_of_one_conv_by_hand() {
        // 3×3, 4 → 8 channels, stride 2 on 10 × 7 → 5 × 4 outputs: 2·4·8·9·20.
        let conv = ConvBnConfig::new([4, 8], 3).with_stride(2);
        assert_eq!(conv.flops([10, 7]), (11_520, [5, 4]));
    }

    #[test]
    fn inception_block_flops_by_hand() {
        // c = 8, b = 4 on 2 × 3: reduce 2·8·12·6, two 3×3 2·4·4·9·6 each, project 2·12·8·6.
        let flops = InceptionBlockConfig::new(8).flops([2, 3]);
        assert_eq!(flops, 1152 + 2 * 1728 + 1152);
    }

    #[test]
    fn encoding_takes_ln_1_plus_v_of_each_value_under_log_input() {
        let values = [0.0, 0.02, 1.0, 37.5, 0.0];
        let config = BevBackboneConfig::new(5, 4, 2, vec![4, 8], vec![1, 1], 4, 4);
        let format = config.input_format(1, 1);
        assert_eq!(format.shape, [5, 1, 1]);
        let mut plain = values;
        format.encode(&mut plain);
        assert_eq!(plain, values);
        let mut compressed = values;
        config
            .with_log_input(true)
            .input_format(1, 1)
            .encode(&mut compressed);
        assert_eq!(compressed, values.map(f32::ln_1p));
    }

    #[test]
    fn folded_batch_norm_computes_what_conv_then_norm_does() {
        use burn::tensor::{Distribution, Tolerance};
        let device = Device::default();
        let mut unit = ConvBnConfig::new([3, 5], 3).with_stride(2).init(&device);
        // Statistics and affine far from the identity, as after training.
        let draw = |low: f64, high: f64| {
            Tensor::<1>::random([5], Distribution::Uniform(low, high), &device)
        };
        unit.bn.gamma = Param::from_tensor(draw(-2.0, 2.0));
        unit.bn.beta = Param::from_tensor(draw(-1.0, 1.0));
        unit.bn.running_mean = RunningState::new(draw(-3.0, 3.0));
        unit.bn.running_var = RunningState::new(draw(0.1, 4.0));
        let x = Tensor::<4>::random([2, 3, 9, 8], Distribution::Uniform(-1.0, 1.0), &device);
        let expected = unit.forward(x.clone());
        let folded = unit.fold_batch_norm();
        assert!(folded.folded && folded.conv.bias.is_some());
        folded
            .forward(x.clone())
            .into_data()
            .assert_approx_eq::<f32>(&expected.clone().into_data(), Tolerance::default());
        // Folding twice is folding once.
        folded
            .fold_batch_norm()
            .forward(x)
            .into_data()
            .assert_approx_eq::<f32>(&expected.into_data(), Tolerance::default());
    }

    #[test]
    fn folded_backbone_computes_what_the_trained_one_does() {
        use burn::tensor::{Distribution, Tolerance};
        let device = Device::default();
        // Stride-2 stem (the merge becomes a strided conv), an odd input edge (dropped by
        // both forms), and every stage type.
        let config = BevBackboneConfig::new(3, 8, 2, vec![8, 16], vec![1, 1], 4, 8);
        let backbone = super::super::init_seeded(&device, 5, || config.init(&device));
        let x = Tensor::<4>::random([2, 3, 17, 16], Distribution::Uniform(0.0, 3.0), &device);
        let expected = backbone.forward(x.clone());
        let folded = backbone.fold_batch_norm();
        assert!(folded.stem.merge_is_strided);
        folded
            .forward(x)
            .into_data()
            .assert_approx_eq::<f32>(&expected.into_data(), Tolerance::default());
    }
}
