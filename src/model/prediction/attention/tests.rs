//! The attention math against a plain-Rust evaluation of Eqs. (1)–(6) with the module's own
//! weights, and the masking rules.

use super::*;
use crate::boxes::BevBox;
use crate::model::detection::{wrap_angle_rad, Detection};
use crate::model::prediction::actors::ActorLimits;
use burn::tensor::TensorData;

const D_F: usize = 6;
const SCALE_M: f32 = 10.0;

fn config() -> InteractionTransformerConfig {
    InteractionTransformerConfig::new(D_F)
        .with_d_key(4)
        .with_d_feature_branch(3)
        .with_d_relative_branch(2)
        .with_d_hidden(5)
        .with_position_scale_m(SCALE_M)
}

/// (x_m, y_m, yaw_rad, length_m, width_m) of the three hand-placed actors.
const ACTORS: [[f32; 5]; 3] = [
    [0.0, 0.0, 0.3, 4.0, 2.0],
    [5.0, 2.0, -1.0, 5.0, 2.2],
    [-3.0, 4.0, 2.5, 3.5, 1.8],
];

fn features(n: usize) -> Vec<f32> {
    (0..n * D_F)
        .map(|k| ((k * 7 % 11) as f32 - 5.0) * 0.2)
        .collect()
}

fn detections(batch: usize, actors: &[[f32; 5]]) -> Vec<Detection> {
    actors
        .iter()
        .map(|a| Detection {
            batch,
            score: 1.0,
            bbox: BevBox {
                x_m: a[0],
                y_m: a[1],
                length_m: a[3],
                width_m: a[4],
                yaw_rad: a[2],
            },
        })
        .collect()
}

fn to_vec(t: Tensor<3>) -> Vec<f32> {
    t.into_data().try_into_vec().unwrap()
}

fn apply(linear: &Linear, x: &[f32]) -> Vec<f32> {
    let [d_in, d_out] = linear.weight.dims();
    let w: Vec<f32> = linear.weight.val().into_data().try_into_vec().unwrap();
    let bias: Option<Vec<f32>> = linear
        .bias
        .as_ref()
        .map(|b| b.val().into_data().try_into_vec().unwrap());
    assert_eq!(x.len(), d_in);
    (0..d_out)
        .map(|o| {
            (0..d_in).map(|i| x[i] * w[i * d_out + o]).sum::<f32>()
                + bias.as_ref().map_or(0.0, |b| b[o])
        })
        .collect()
}

/// One linear layer over a concatenated input whose weight matrix is stored as two row
/// blocks (`first` for the leading inputs, `second` for the rest); the bias is `first`'s.
fn stacked(first: &Linear, second: &Linear, x: &[f32]) -> Vec<f32> {
    let [d_first, d_out] = first.weight.dims();
    let rows: Vec<f32> = [first, second]
        .iter()
        .flat_map(|l| l.weight.val().into_data().try_into_vec::<f32>().unwrap())
        .collect();
    let bias: Vec<f32> = first
        .bias
        .as_ref()
        .unwrap()
        .val()
        .into_data()
        .try_into_vec()
        .unwrap();
    assert!(second.bias.is_none() && x.len() == rows.len() / d_out && x.len() > d_first);
    (0..d_out)
        .map(|o| {
            (0..x.len())
                .map(|i| x[i] * rows[i * d_out + o])
                .sum::<f32>()
                + bias[o]
        })
        .collect()
}

fn mlp(m: &Mlp, x: &[f32]) -> Vec<f32> {
    let [first, second] = m.layers();
    let hidden: Vec<f32> = apply(first, x).into_iter().map(|v| v.max(0.0)).collect();
    apply(second, &hidden)
}

fn sign(v: f32) -> f32 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Attention weights [i][j] and output features [i] of one scene, computed row by row.
fn reference(
    t: &InteractionTransformer,
    actors: &[[f32; 5]],
    f: &[f32],
) -> (Vec<Vec<f32>>, Vec<Vec<f32>>) {
    let n = actors.len();
    let branch = t.relative.as_ref().unwrap();
    let row = |i: usize| &f[i * D_F..(i + 1) * D_F];
    let mut weights = vec![vec![0.0; n]; n];
    let mut outputs = Vec::new();
    for i in 0..n {
        let q = apply(&t.query, row(i));
        let mut logits = vec![0.0; n];
        let mut values = Vec::new();
        for j in 0..n {
            let (dx, dy) = (actors[j][0] - actors[i][0], actors[j][1] - actors[i][1]);
            let (s, c) = actors[i][2].sin_cos();
            let (x, y) = (c * dx + s * dy, c * dy - s * dx);
            let yaw = wrap_angle_rad(actors[j][2] - actors[i][2]);
            let inputs = [
                x.abs() / SCALE_M,
                y.abs() / SCALE_M,
                sign(x),
                sign(y),
                actors[j][4] / SCALE_M,
                actors[j][3] / SCALE_M,
                yaw,
            ];
            let r = mlp(branch.embedding.mlp(), &inputs);
            let key_in = [apply(&t.key_feature, row(j)), apply(&branch.key, &r)].concat();
            let hidden = stacked(&t.key_hidden_feature, &branch.key_hidden, &key_in);
            let k = apply(
                &t.key_output,
                &hidden.iter().map(|v| v.max(0.0)).collect::<Vec<_>>(),
            );
            logits[j] = q.iter().zip(&k).map(|(a, b)| a * b).sum::<f32>() / 2.0; // √d_k = 2
            values.push([apply(&t.value_feature, row(j)), apply(&branch.value, &r)].concat());
        }
        for j in 0..n {
            if j != i {
                weights[i][j] = match t.normalization {
                    AttentionNormalization::Sigmoid => 1.0 / (1.0 + (-logits[j]).exp()),
                    AttentionNormalization::Softmax => {
                        let others = (0..n).filter(|&k| k != i);
                        let total: f32 = others.map(|k| logits[k].exp()).sum();
                        logits[j].exp() / total
                    }
                };
            }
        }
        let d_v = values[0].len();
        let attended: Vec<f32> = (0..d_v)
            .map(|d| (0..n).map(|j| weights[i][j] * values[j][d]).sum())
            .collect();
        let summed: Vec<f32> = mlp(&t.output_mlp, &attended)
            .iter()
            .zip(row(i))
            .map(|(a, b)| a + b)
            .collect();
        let res = mlp(t.res_block.mlp(), &summed);
        outputs.push(summed.iter().zip(res).map(|(a, b)| a + b).collect());
    }
    (weights, outputs)
}

fn run(
    t: &InteractionTransformer,
    dets: &[Detection],
    batch_size: usize,
    f: Vec<f32>,
    device: &Device,
) -> InteractionOutput {
    let actors =
        ActorBatch::from_detections(dets, batch_size, ActorLimits::default(), device).unwrap();
    let n = actors.max_actors();
    let features = Tensor::<3>::from_data(TensorData::new(f, [batch_size, n, D_F]), device);
    t.forward(features, actors.poses(), &actors)
}

fn assert_close(got: &[f32], want: &[f32], tol: f32) {
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() < tol, "got {got:?}\nwant {want:?}");
    }
}

#[test]
fn sigmoid_and_softmax_attention_match_a_hand_evaluation_on_three_actors() {
    let device = Device::flex();
    for normalization in [
        AttentionNormalization::Sigmoid,
        AttentionNormalization::Softmax,
    ] {
        let t = crate::model::init_seeded(&device, 7, || {
            config().with_normalization(normalization).init(&device)
        });
        let out = run(&t, &detections(0, &ACTORS), 1, features(3), &device);
        let (weights, outputs) = reference(&t, &ACTORS, &features(3));
        let attention = to_vec(out.attention.unwrap());
        assert_close(&attention, &weights.concat(), 1e-5);
        assert_close(&to_vec(out.features), &outputs.concat(), 1e-4);
        // No actor attends to itself; softmax rows sum to one over the two neighbours.
        for i in 0..3 {
            assert_eq!(attention[i * 3 + i], 0.0);
            if normalization == AttentionNormalization::Softmax {
                assert!((attention[i * 3..i * 3 + 3].iter().sum::<f32>() - 1.0).abs() < 1e-5);
            }
        }
    }
}

#[test]
fn shapes_follow_the_paper() {
    let device = Device::flex();
    let t = config().init(&device);
    let actors = ActorBatch::from_detections(
        &[detections(0, &ACTORS), detections(1, &ACTORS[..2])].concat(),
        2,
        ActorLimits::default(),
        &device,
    )
    .unwrap();
    let r = t
        .relative
        .as_ref()
        .unwrap()
        .embedding
        .forward(actors.poses(), actors.sizes());
    assert_eq!(r.dims(), [2, 3, 3, 16]);
    let features = Tensor::<3>::zeros([2, 3, D_F], &device);
    assert_eq!(
        t.keys(features.clone(), actors.poses(), &actors).dims(),
        [2, 3, 3, 4]
    );
    let out = t.forward(features, actors.poses(), &actors);
    assert_eq!(out.features.dims(), [2, 3, D_F]);
    assert_eq!(out.attention.unwrap().dims(), [2, 3, 3]);
    // Without a relative branch the widths shrink but the outputs keep their shapes.
    let plain = config()
        .with_relative_frame(RelativeFrame::None)
        .init(&device);
    assert!(plain.relative.is_none());
    let out = plain.forward(Tensor::zeros([2, 3, D_F], &device), actors.poses(), &actors);
    assert_eq!(out.features.dims(), [2, 3, D_F]);
}

#[test]
fn padded_actors_do_not_change_real_actors() {
    let device = Device::flex();
    let t = config().init(&device);
    let alone = run(&t, &detections(0, &ACTORS), 1, features(3), &device);

    // The same scene as sample 0 of a batch whose sample 1 has five actors: sample 0 gets
    // two padded slots, filled with huge features that must not leak.
    let five = [
        ACTORS[0],
        ACTORS[1],
        ACTORS[2],
        [9.0, 9.0, 0.0, 4.0, 2.0],
        [1.0, 2.0, 3.0, 4.0, 2.0],
    ];
    let dets = [detections(0, &ACTORS), detections(1, &five)].concat();
    let mut f = features(3);
    f.extend(std::iter::repeat_n(1.0e3, 2 * D_F));
    f.extend(features(5));
    let batched = run(&t, &dets, 2, f, &device);

    let batched_features = to_vec(batched.features);
    assert_close(&batched_features[..3 * D_F], &to_vec(alone.features), 1e-5);
    let attention = to_vec(batched.attention.unwrap());
    let alone_attention = to_vec(alone.attention.unwrap());
    for i in 0..3 {
        assert_close(
            &attention[i * 5..i * 5 + 3],
            &alone_attention[i * 3..i * 3 + 3],
            1e-6,
        );
        assert_eq!(&attention[i * 5 + 3..i * 5 + 5], &[0.0, 0.0]);
    }
}

#[test]
fn a_lone_actor_attends_to_nothing_under_both_normalizations() {
    let device = Device::flex();
    for normalization in [
        AttentionNormalization::Sigmoid,
        AttentionNormalization::Softmax,
    ] {
        let t = config().with_normalization(normalization).init(&device);
        let out = run(&t, &detections(0, &ACTORS[..1]), 1, features(1), &device);
        assert_eq!(to_vec(out.attention.unwrap()), vec![0.0]);
        // With A = 0 the update is ResBlock(MLP(0) + F_in).
        let summed: Vec<f32> = mlp(&t.output_mlp, &[0.0; 5])
            .iter()
            .zip(&features(1))
            .map(|(a, b)| a + b)
            .collect();
        let expected: Vec<f32> = summed
            .iter()
            .zip(mlp(t.res_block.mlp(), &summed))
            .map(|(a, b)| a + b)
            .collect();
        let got = to_vec(out.features);
        assert!(got.iter().all(|v| v.is_finite()));
        assert_close(&got, &expected, 1e-5);
    }
}
