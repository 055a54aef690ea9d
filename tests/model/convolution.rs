//! The CPU backend's 2-D convolution against the sum that defines it. The vendored backend
//! computes every grouped-once k×k convolution with its own row-band GEMM path
//! (`vendor/PATCHES.md`); these shapes cover what the detector runs and the edges of that path:
//! strides, dilations, padding wider than the kernel reaches, non-square kernels and inputs,
//! batches, with and without a bias.

use burn::tensor::module::conv2d;
use burn::tensor::ops::ConvOptions;
use burn::tensor::{Device, Distribution, Tensor};

/// One case: batch, channels in → out, input rows × cols, kernel rows × cols, stride, padding,
/// dilation (each as [rows, cols]), bias.
struct Case {
    batch: usize,
    channels: [usize; 2],
    input: [usize; 2],
    kernel: [usize; 2],
    stride: [usize; 2],
    padding: [usize; 2],
    dilation: [usize; 2],
    bias: bool,
}

/// `out[b, o, i, j] = bias[o] + Σ_{c, u, v} w[o, c, u, v] · x[b, c, i·s + u·d − p, j·s + v·d − p]`,
/// with x zero outside the input, summed in f64.
fn reference(case: &Case, x: &[f32], w: &[f32], bias: Option<&[f32]>) -> (Vec<f32>, [usize; 2]) {
    let [c_in, c_out] = case.channels;
    let [h, w_in] = case.input;
    let [kh, kw] = case.kernel;
    let out = [0, 1].map(|a| {
        (case.input[a] + 2 * case.padding[a] - case.dilation[a] * (case.kernel[a] - 1) - 1)
            / case.stride[a]
            + 1
    });
    let mut y = Vec::with_capacity(case.batch * c_out * out[0] * out[1]);
    for b in 0..case.batch {
        for o in 0..c_out {
            for i in 0..out[0] {
                for j in 0..out[1] {
                    let mut sum = bias.map_or(0.0, |bias| bias[o] as f64);
                    for c in 0..c_in {
                        for u in 0..kh {
                            for v in 0..kw {
                                let r = (i * case.stride[0] + u * case.dilation[0]) as isize
                                    - case.padding[0] as isize;
                                let s = (j * case.stride[1] + v * case.dilation[1]) as isize
                                    - case.padding[1] as isize;
                                if r < 0 || s < 0 || r >= h as isize || s >= w_in as isize {
                                    continue;
                                }
                                let xv = x[((b * c_in + c) * h + r as usize) * w_in + s as usize];
                                let wv = w[((o * c_in + c) * kh + u) * kw + v];
                                sum += xv as f64 * wv as f64;
                            }
                        }
                    }
                    y.push(sum as f32);
                }
            }
        }
    }
    (y, out)
}

fn check(case: Case) {
    let device = Device::default();
    let [c_in, c_out] = case.channels;
    let x = Tensor::<4>::random(
        [case.batch, c_in, case.input[0], case.input[1]],
        Distribution::Uniform(-1.0, 1.0),
        &device,
    );
    let w = Tensor::<4>::random(
        [c_out, c_in, case.kernel[0], case.kernel[1]],
        Distribution::Uniform(-1.0, 1.0),
        &device,
    );
    let bias = case
        .bias
        .then(|| Tensor::<1>::random([c_out], Distribution::Uniform(-1.0, 1.0), &device));
    let options = ConvOptions::new(case.stride, case.padding, case.dilation, 1);
    let got = conv2d(x.clone(), w.clone(), bias.clone(), options);
    let to_vec = |data: burn::tensor::TensorData| data.try_to_vec::<f32>().expect("f32 data");
    let (x, w) = (to_vec(x.into_data()), to_vec(w.into_data()));
    let bias = bias.map(|b| to_vec(b.into_data()));
    let (expected, out) = reference(&case, &x, &w, bias.as_deref());
    assert_eq!(got.dims(), [case.batch, c_out, out[0], out[1]]);
    let got = to_vec(got.into_data());
    for (n, (g, e)) in got.iter().zip(&expected).enumerate() {
        assert!(
            (g - e).abs() <= 1e-4 * (1.0 + e.abs()),
            "element {n}: {g} against {e} (channels {:?}, input {:?}, kernel {:?}, stride {:?}, \
             padding {:?}, dilation {:?})",
            case.channels,
            case.input,
            case.kernel,
            case.stride,
            case.padding,
            case.dilation
        );
    }
}

#[test]
fn conv2d_equals_the_defining_sum_on_every_kind_of_layer() {
    let base = || Case {
        batch: 1,
        channels: [6, 5],
        input: [11, 9],
        kernel: [3, 3],
        stride: [1, 1],
        padding: [1, 1],
        dilation: [1, 1],
        bias: true,
    };
    check(base());
    check(Case {
        bias: false,
        batch: 2,
        ..base()
    });
    // Stride 2 on odd and even sides, as the stage entries.
    check(Case {
        stride: [2, 2],
        ..base()
    });
    check(Case {
        stride: [2, 2],
        input: [12, 10],
        ..base()
    });
    // Dilated, as the inception blocks' third branch.
    check(Case {
        dilation: [2, 2],
        padding: [2, 2],
        ..base()
    });
    // The stem's 2×2 stride-2 merge, no padding.
    check(Case {
        kernel: [2, 2],
        stride: [2, 2],
        padding: [0, 0],
        ..base()
    });
    // Non-square kernel, stride and dilation; padding past the kernel's reach (whole rows
    // and columns of zeros).
    check(Case {
        kernel: [3, 1],
        stride: [1, 3],
        dilation: [2, 1],
        padding: [4, 3],
        ..base()
    });
    // One output row's im2col columns alone are more than a band's buffer aims for.
    check(Case {
        channels: [64, 8],
        input: [5, 300],
        ..base()
    });
    // One input row and column.
    check(Case {
        input: [1, 1],
        ..base()
    });
}
