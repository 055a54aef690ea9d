//! Trajectory collisions (paper §IV, TCR): "collision is defined as > 0.05 IoU between two
//! detections at any time-step within the prediction horizon". Each detection's box keeps its
//! size and moves along its predicted (x, y, yaw); the current step (t = 0) is not part of
//! the horizon (NMS already keeps boxes apart there).

use super::EvalDetection;
use crate::boxes::BevBox;

/// For each of `ious`, how many of `detections` (one frame) overlap another one by more than
/// that IoU at some future step.
pub(super) fn colliding_actors(detections: &[&EvalDetection], ious: &[f32]) -> Vec<usize> {
    let worst_iou = worst_future_iou(detections);
    ious.iter()
        .map(|&limit| worst_iou.iter().filter(|&&w| w > limit).count())
        .collect()
}

/// For each of `detections` (one frame), its largest IoU with another one at a common future
/// step (0 alone); it collides at IoU limit `l` when this exceeds `l`.
pub(crate) fn worst_future_iou(detections: &[&EvalDetection]) -> Vec<f32> {
    let mut worst_iou = vec![0.0f32; detections.len()];
    for (i, a) in detections.iter().enumerate() {
        for (j, b) in detections.iter().enumerate().skip(i + 1) {
            let iou = a
                .future
                .iter()
                .zip(&b.future)
                .map(|(wa, wb)| moved(&a.bbox, wa).iou(&moved(&b.bbox, wb)))
                .fold(0.0, f32::max);
            worst_iou[i] = worst_iou[i].max(iou);
            worst_iou[j] = worst_iou[j].max(iou);
        }
    }
    worst_iou
}

fn moved(bbox: &BevBox, &[x_m, y_m, yaw_rad]: &[f32; 3]) -> BevBox {
    BevBox {
        x_m,
        y_m,
        yaw_rad,
        ..*bbox
    }
}

#[cfg(test)]
mod tests {
    use super::super::matching::tests::car;
    use super::*;

    fn driving(y_m: f32, future: &[[f32; 3]]) -> EvalDetection {
        EvalDetection {
            bbox: car(0.0, y_m),
            score: 0.5,
            class: None,
            future: future.to_vec(),
        }
    }

    #[test]
    fn a_pair_meeting_at_one_step_collides_and_a_bystander_does_not() {
        // a and b start 10 m apart and meet at step 2 with b 3.8 m behind a: overlap 0.2 × 2,
        // IoU 0.4 / 15.6 ≈ 0.026. At step 3 b is 3.4 m behind: 1.2 / 14.8 ≈ 0.081.
        let a = driving(0.0, &[[5.0, 0.0, 0.0], [10.0, 0.0, 0.0], [15.0, 0.0, 0.0]]);
        let b = driving(10.0, &[[3.0, 5.0, 0.0], [6.2, 0.0, 0.0], [11.6, 0.0, 0.0]]);
        let c = driving(
            -10.0,
            &[[5.0, -10.0, 0.0], [10.0, -10.0, 0.0], [15.0, -10.0, 0.0]],
        );
        assert_eq!(
            colliding_actors(&[&a, &b, &c], &[0.05, 0.1, 0.02]),
            [2, 0, 2]
        );
    }

    #[test]
    fn boxes_rotate_with_the_predicted_yaw() {
        // Side by side 2.5 m apart: clear while parallel; turning b by 90° makes its 4 m
        // length reach across a (overlap 2 × 0.5 m of b's 8 m²: IoU 1 / 15).
        let a = driving(0.0, &[[0.0, 0.0, 0.0]]);
        let parallel = driving(2.5, &[[0.0, 2.5, 0.0]]);
        let turned = driving(2.5, &[[0.0, 2.5, std::f32::consts::FRAC_PI_2]]);
        assert_eq!(colliding_actors(&[&a, &parallel], &[0.05]), [0]);
        assert_eq!(colliding_actors(&[&a, &turned], &[0.05, 0.1]), [2, 0]);
    }

    #[test]
    fn overlap_at_time_zero_alone_is_no_collision() {
        let a = driving(0.0, &[[0.0, 20.0, 0.0]]);
        let b = driving(0.5, &[[0.0, -20.0, 0.0]]);
        assert_eq!(colliding_actors(&[&a, &b], &[0.05]), [0]);
        assert_eq!(colliding_actors(&[], &[0.05]), [0]);
    }
}
