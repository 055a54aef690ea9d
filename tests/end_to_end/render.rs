//! Fig. 4-style pictures: boxes, trajectories and collisions land on the pixels of their
//! `base_link` cells (forward up, left left, 2 px per cell), and pictures go side by side.

use image::{Rgb, RgbImage};
use interaction_transformer::bev::{BevGeometry, BevTensor, VoxelizerConfig};
use interaction_transformer::boxes::BevBox;
use interaction_transformer::metrics::{EvalActor, EvalDetection, FrameEval};
use interaction_transformer::render::{
    render_frame, side_by_side, FrameOverlay, RenderConfig, RenderError, COLLISION, DETECTION,
    TRUTH,
};

const BACKGROUND: Rgb<u8> = Rgb([12, 12, 16]);

/// 20 m × 20 m at 0.5 m (40 × 40 cells), one sweep of 2 Z bins, no map.
fn config() -> VoxelizerConfig {
    VoxelizerConfig {
        grid: BevGeometry {
            x_min_m: -10.0,
            x_max_m: 10.0,
            y_min_m: -10.0,
            y_max_m: 10.0,
            resolution_m: 0.5,
        },
        z_min_m: -0.5,
        z_max_m: 3.5,
        z_bin_m: 2.0,
        max_sweeps: 1,
        map_channels: false,
        ..VoxelizerConfig::default()
    }
}

fn empty_bev() -> BevTensor {
    let c = config();
    BevTensor {
        channels: c.channels(),
        rows: c.grid.rows(),
        cols: c.grid.cols(),
        data: vec![0.0; c.channels() * c.grid.rows() * c.grid.cols()],
    }
}

/// A 4 m × 2 m box heading +x.
fn car(x_m: f32, y_m: f32) -> BevBox {
    BevBox::new(x_m, y_m, 4.0, 2.0, 0.0)
}

fn detection(bbox: BevBox, score: f32, future: &[[f32; 2]]) -> EvalDetection {
    EvalDetection {
        class: None,
        bbox,
        score,
        future: future.iter().map(|&[x, y]| [x, y, 0.0]).collect(),
    }
}

fn truth(bbox: BevBox, num_lidar_points: u32) -> EvalActor {
    EvalActor {
        class: None,
        track_id: 0,
        bbox,
        num_lidar_points,
        future: vec![None],
    }
}

fn overlay(frame: &FrameEval, style: &RenderConfig) -> FrameOverlay {
    FrameOverlay {
        frame: frame.clone(),
        style: *style,
    }
}

/// 2 px per cell and one-pixel lines, for exact pixel checks.
fn two_px() -> RenderConfig {
    RenderConfig {
        scale: 2,
        ..RenderConfig::default()
    }
}

/// Pixel (u, v) of base_link (x, y) at 2 px per 0.5 m cell: u = 4·(10 − y), v = 4·(10 − x).
fn pixel(image: &RgbImage, x_m: f32, y_m: f32) -> Rgb<u8> {
    *image.get_pixel((4.0 * (10.0 - y_m)) as u32, (4.0 * (10.0 - x_m)) as u32)
}

#[test]
fn boxes_trajectories_and_collisions_are_drawn_where_they_are() {
    let frame = FrameEval {
        ground_truth: vec![
            truth(car(5.0, 0.0), 12),
            truth(car(-8.0, 6.0), 0), // unobservable: not drawn
        ],
        detections: vec![
            // Moves 3 m left in one step, alone.
            detection(car(-5.0, 0.0), 0.9, &[[-5.0, 3.0]]),
            // A stays, B drives into it: both collide.
            detection(car(0.0, 6.0), 0.8, &[[0.0, 6.0]]),
            detection(car(0.0, -6.0), 0.7, &[[0.0, 6.0]]),
            // Below the score shown.
            detection(car(-8.0, -6.0), 0.2, &[[-8.0, -6.0]]),
        ],
    };
    let image = render_frame(&empty_bev(), &config(), &overlay(&frame, &two_px())).unwrap();
    assert_eq!(image.dimensions(), (80, 80));
    // Ground truth: front edge x = 7 m and left edge y = 1 m; the centre stays empty.
    assert_eq!(pixel(&image, 7.0, 0.0), TRUTH);
    assert_eq!(pixel(&image, 5.0, 1.0), TRUTH);
    assert_eq!(pixel(&image, 5.0, 0.0), BACKGROUND);
    assert_eq!(
        pixel(&image, -8.0, 7.0),
        BACKGROUND,
        "0-point truth is left out"
    );
    // The lone detection, its path to y = 3 m and the waypoint dot.
    assert_eq!(pixel(&image, -3.0, 0.0), DETECTION);
    assert_eq!(pixel(&image, -5.0, 1.5), DETECTION);
    assert_eq!(pixel(&image, -5.0, 3.0), DETECTION);
    assert_eq!(
        pixel(&image, -5.0, -0.5),
        BACKGROUND,
        "the path goes left only"
    );
    // The colliding pair and B's path across the middle are red.
    assert_eq!(pixel(&image, 2.0, 6.0), COLLISION);
    assert_eq!(pixel(&image, 2.0, -6.0), COLLISION);
    assert_eq!(pixel(&image, 0.0, 0.0), COLLISION);
    // The low-scoring detection is not drawn.
    assert_eq!(pixel(&image, -6.0, -6.0), BACKGROUND);

    // Without B, A has nobody to collide with.
    let mut alone = frame.clone();
    alone.detections.remove(2);
    let image = render_frame(&empty_bev(), &config(), &overlay(&alone, &two_px())).unwrap();
    assert_eq!(pixel(&image, 2.0, 6.0), DETECTION);
}

#[test]
fn points_show_under_the_boxes_and_bad_input_is_an_error() {
    let mut bev = empty_bev();
    // Newest sweep, lowest Z bin, cell (row 30, col 20) = x 5.0..5.5, y 0.0..0.5.
    bev.data[30 * 40 + 20] = 1.0;
    let image = render_frame(&bev, &config(), &overlay(&FrameEval::default(), &two_px())).unwrap();
    assert_eq!(pixel(&image, 5.25, 0.25), Rgb([255, 255, 255]));

    let short = BevTensor {
        rows: 20,
        ..empty_bev()
    };
    assert!(matches!(
        render_frame(
            &short,
            &config(),
            &overlay(&FrameEval::default(), &two_px())
        ),
        Err(RenderError::Shape { .. })
    ));
    let huge = RenderConfig {
        scale: 1000,
        ..two_px()
    };
    assert!(matches!(
        render_frame(
            &empty_bev(),
            &config(),
            &overlay(&FrameEval::default(), &huge)
        ),
        Err(RenderError::Options(_))
    ));
    // Non-finite waypoints draw nothing rather than panic.
    let lost = FrameEval {
        detections: vec![detection(car(0.0, 0.0), 0.9, &[[f32::NAN, f32::INFINITY]])],
        ground_truth: Vec::new(),
    };
    let image = render_frame(&empty_bev(), &config(), &overlay(&lost, &two_px())).unwrap();
    assert_eq!(pixel(&image, 2.0, 0.0), DETECTION);
}

#[test]
fn wide_pictures_get_a_legend_a_scale_bar_and_the_ego() {
    // 8 px per 0.5 m cell: 320 × 320 px, wide enough for the annotations.
    let style = RenderConfig {
        scale: 8,
        ..RenderConfig::default()
    };
    let image = render_frame(
        &empty_bev(),
        &config(),
        &overlay(&FrameEval::default(), &style),
    )
    .unwrap();
    assert_eq!(image.dimensions(), (320, 320));
    let at = |u: u32, v: u32| *image.get_pixel(u, v);
    // The legend's swatches, top left, in the legend's order.
    let swatch = |k: u32| at(9, 6 + 12 * k + 3);
    assert_eq!(
        [swatch(0), swatch(1), swatch(2), swatch(3)],
        [TRUTH, DETECTION, COLLISION, Rgb([255, 255, 255])]
    );
    // The 10 m scale bar: 160 px at 16 px per metre, 10 px above the bottom edge.
    assert_eq!(at(10, 310), Rgb([235, 235, 235]));
    assert_eq!(at(170, 310), Rgb([235, 235, 235]));
    assert_ne!(at(190, 310), Rgb([235, 235, 235]), "ends at 10 m");
    // The ego arrow along +x from the origin (the grid's centre, column 160).
    let ego_row = (16.0 * (10.0 - 2.0)) as u32; // x = 2 m
    assert_eq!(at(160, ego_row), Rgb([255, 255, 255]));
    // A picture too small for them has neither legend nor bar.
    let small = render_frame(
        &empty_bev(),
        &config(),
        &overlay(&FrameEval::default(), &two_px()),
    )
    .unwrap();
    assert_eq!(*small.get_pixel(9, 9), BACKGROUND);
}

#[test]
fn side_by_side_places_images_left_to_right() {
    let red = RgbImage::from_pixel(3, 2, Rgb([255, 0, 0]));
    let blue = RgbImage::from_pixel(2, 4, Rgb([0, 0, 255]));
    let both = side_by_side(&[red, blue]);
    assert_eq!(both.dimensions(), (3 + 4 + 2, 4));
    assert_eq!(both.get_pixel(0, 0), &Rgb([255, 0, 0]));
    assert_eq!(both.get_pixel(2, 1), &Rgb([255, 0, 0]));
    assert_eq!(
        both.get_pixel(2, 3),
        &Rgb([255, 255, 255]),
        "below the shorter one"
    );
    assert_eq!(both.get_pixel(5, 0), &Rgb([255, 255, 255]), "the separator");
    assert_eq!(both.get_pixel(7, 3), &Rgb([0, 0, 255]));
    assert_eq!(side_by_side(&[]).dimensions(), (0, 0));
}
