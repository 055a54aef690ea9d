//! `itx`: the command-line front end of the interaction-transformer library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use interaction_transformer::ablation::{self, AblationEval};
use interaction_transformer::bag::BagReader;
use interaction_transformer::bench::{self, BenchConfig};
use interaction_transformer::bev::{render_bev, BevGeometry};
use interaction_transformer::config::PerceptionConfig;
use interaction_transformer::dataset::FrameSelection;
use interaction_transformer::evaluation::{evaluate_split, SceneMap, SplitEval};
use interaction_transformer::frontend::MapSource;
use interaction_transformer::inference::{default_device, TrainedModel};
use interaction_transformer::kitti;
use interaction_transformer::latency::{self, LatencyOptions};
use interaction_transformer::map::{Lanelet2Options, Lanelet2Summary, MapRaster};
use interaction_transformer::metrics::EvalRegion;
use interaction_transformer::node::{run_node, DetectionParams};
use interaction_transformer::nuscenes::{convert_scene, ConvertConfig};
use interaction_transformer::pipeline::{Pipeline, PipelineConfig};
use interaction_transformer::player::{play_bag, FaultPlan, PlayOptions};
use interaction_transformer::render::{render_scene, RenderConfig, SceneRender};
use interaction_transformer::replay::harness::{self, HarnessOptions};
use interaction_transformer::replay::sources::{self, score_sources};
use interaction_transformer::replay::{self, replay_frames};
use interaction_transformer::ros::args::NodeArgs;
use interaction_transformer::shutdown::ShutdownSignal;
use interaction_transformer::sim::{
    lanelet2_xml, record_scenario, LidarModel, SimConfig, Split, World, WorldConfig,
};
use interaction_transformer::train::classifier::{train_classifier, ClassifierOptions};
use interaction_transformer::train::{self, RunOptions, TrainConfig};
use nalgebra::Isometry3;
use tracing_subscriber::EnvFilter;

/// The node runs for days beside a vehicle stack. glibc's allocator kept each thread arena's
/// high-water mark mapped and, trimmed or not, the node's resident size crept up by about
/// 0.7 MiB a minute with its live heap flat (`docs/reliability.md`); jemalloc reuses what a
/// frame frees for the next one and hands back what stays unused for seconds.
#[cfg(feature = "jemalloc")]
#[global_allocator]
static ALLOCATOR: tikv_jemallocator::Jemalloc = tikv_jemallocator::Jemalloc;

/// Perception and prediction with the Interaction Transformer (Li et al., IROS 2020).
#[derive(Parser)]
#[command(name = "itx", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Summarize a rosbag2 bag (directory, .mcap or .db3), like `ros2 bag info`.
    Info {
        /// The bag: a rosbag2 directory, or a single .mcap / .db3 file.
        bag: PathBuf,
    },
    /// Repair bags: `itx bag reindex DIR` after a recording was cut short.
    Bag {
        #[command(subcommand)]
        command: BagCommand,
    },
    /// Replay a bag's LiDAR, TF and map through the BEV front end and report each frame.
    Voxelize {
        /// The bag: a rosbag2 directory, or a single .mcap / .db3 file.
        bag: PathBuf,
        /// ROS 2 parameter file with the `bev` and `sweeps` sections.
        #[arg(long, default_value = "params/compact.param.yaml")]
        params: PathBuf,
        /// The PointCloud2 topic to voxelize (default: the bag's first PointCloud2 topic).
        #[arg(long)]
        pointcloud_topic: Option<String>,
        /// Stop after this many frames.
        #[arg(long)]
        frames: Option<u64>,
        /// Write a picture of the last frame's BEV tensor here (PNG).
        #[arg(long)]
        png: Option<PathBuf>,
    },
    /// Simulate a traffic scenario and record it as a rosbag2 (MCAP) bag.
    Simulate {
        /// Scenario seed: the same seed gives the same bag.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Recorded duration, e.g. `20s`, `1.5s`, `500ms`, `2min`.
        #[arg(long, default_value = "20s", value_parser = parse_duration_s)]
        duration: f64,
        /// The bag directory to create (it must not exist).
        #[arg(long)]
        out: PathBuf,
        /// zstd level of the MCAP chunks (1–22; 19 for bags to ship).
        #[arg(long, default_value_t = 3)]
        zstd_level: u32,
        /// The LiDAR's beam table: hdl32e (the default, nuScenes), hdl64e (KITTI), vlp32c,
        /// vlp16, os1_64, os1_128, pandar40p.
        #[arg(long)]
        lidar: Option<LidarModel>,
        /// The LiDAR's height above the ground under `base_link` [m] (default 1.84).
        #[arg(long)]
        lidar_height_m: Option<f64>,
        /// Add hedges, bushes, low walls and fences behind the sidewalks (`WorldConfig::roadside`).
        #[arg(long)]
        roadside: bool,
        /// Let rays into foliage, fences and car windows (`WorldConfig::see_through`).
        #[arg(long)]
        see_through: bool,
        /// Add W-beam guard rails on posts along a third of the road sides
        /// (`WorldConfig::guard_rails`).
        #[arg(long)]
        guard_rails: bool,
        /// Add racks of parked bicycles on the sidewalks (`WorldConfig::bicycles`).
        #[arg(long)]
        bicycles: bool,
        /// Also write the scene's roads as a Lanelet2 map (`.osm`) here.
        #[arg(long)]
        lanelet2: Option<PathBuf>,
    },
    /// Convert a recorded dataset into a bag with the simulator's topics.
    Convert {
        #[command(subcommand)]
        dataset: Dataset,
    },
    /// Train the model on simulated data (the `train` split), with checkpoints and resume.
    Train {
        /// ROS 2 parameter file with the `bev`, `sweeps`, `model` and `train` sections.
        #[arg(long, default_value = "params/compact.param.yaml")]
        params: PathBuf,
        /// Folder for the weights, optimizer state, config and progress.
        #[arg(long, default_value = "weights/compact")]
        out: PathBuf,
        /// Train this many steps in all (overrides `train.steps`).
        #[arg(long)]
        steps: Option<usize>,
        /// Continue from the checkpoint in `--out`.
        #[arg(long)]
        resume: bool,
        /// Start from this trained model's weights (its folder) with a fresh optimizer and
        /// schedule, instead of a seeded init.
        #[arg(long, conflicts_with = "resume")]
        init_weights: Option<PathBuf>,
        /// Train only the prediction stage, from the weights of `--init-weights` (or, with
        /// `--resume`, `--out`), on their detector frozen and run once over the training
        /// frames; `--params` must describe the same model apart from `model.collision_weight`.
        #[arg(long)]
        freeze_detector: bool,
    },
    /// Add a vehicle classification head (car, van, truck, bus) to a trained model, trained on
    /// its frozen detector's features; boxes, scores and trajectories stay the model's.
    TrainClassifier {
        /// The trained model to add the head to.
        #[arg(long, default_value = "weights/compact")]
        base: PathBuf,
        /// Folder for the model with the head (`model.bpk`, `config.json`, `classifier.json`).
        #[arg(long)]
        out: PathBuf,
        /// Scenes of the train split to learn from (half of them without their map).
        #[arg(long, default_value_t = 384)]
        train_scenes: u64,
        /// Scenes of the val split for the confusion matrix.
        #[arg(long, default_value_t = 32)]
        val_scenes: u64,
        /// Labelled frames (10 Hz) per scene.
        #[arg(long, default_value_t = 4)]
        frames_per_scene: usize,
        /// Adam steps of 512 feature rows.
        #[arg(long, default_value_t = 6000)]
        steps: usize,
        /// A detection whose best class is less likely than this is published as unknown.
        #[arg(long, default_value_t = 0.5)]
        min_confidence: f32,
        /// Width of the head's hidden layer.
        #[arg(long, default_value_t = 64)]
        hidden_channels: usize,
        /// Seeds the head's init and the row order.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Train the paper's ablation variants (Tables III, IV) on a trained model's frozen
    /// detector, each into `OUT/<name>/`; finished variants are skipped, partial ones resumed.
    Ablate {
        /// The trained model whose detector every variant shares.
        #[arg(long, default_value = "weights/compact")]
        base: PathBuf,
        #[arg(long, default_value = "ablation")]
        out: PathBuf,
        /// Steps per variant (the same for all).
        #[arg(long, default_value_t = ablation::DEFAULT_STEPS)]
        steps: usize,
        /// Training scenes every variant learns on (the same for all) [default: the base
        /// model's].
        #[arg(long)]
        train_scenes: Option<u64>,
        /// Labelled frames simulated per training and validation scene [default: the base
        /// model's].
        #[arg(long)]
        train_frames_per_scene: Option<usize>,
        /// Which of a training scene's frames the variants learn on: `all`, or `interact`
        /// (only those the interact selector keeps) [default: the base model's].
        #[arg(long, value_parser = parse_frame_selection)]
        train_frames: Option<FrameSelection>,
        /// Train only these variants (comma-separated names).
        #[arg(long, value_delimiter = ',')]
        only: Vec<String>,
        /// Weight of the collision term for the variants with the collision loss [default: the
        /// base model's].
        #[arg(long)]
        collision_weight: Option<f32>,
        /// Peak learning rate of every variant [default: the base model's last stage's].
        #[arg(long)]
        learning_rate: Option<f64>,
        /// Train only; score nothing.
        #[arg(long)]
        no_eval: bool,
        /// Scenes of test-interact (for ATG4D-interact) every variant is scored on.
        #[arg(long, default_value_t = AblationEval::default().interact.scenes)]
        interact_scenes: usize,
        /// Scenes of test (for ATG4D-eval and nuScenes) every variant is scored on.
        #[arg(long, default_value_t = AblationEval::default().test.scenes)]
        test_scenes: usize,
        /// Labelled frames (10 Hz) per scene, on both splits.
        #[arg(long, default_value_t = AblationEval::default().test.frames_per_scene)]
        frames_per_scene: usize,
        /// Markdown file whose generated block receives the tables.
        #[arg(long, default_value = "docs/results.md")]
        results: PathBuf,
    },
    /// Read a Lanelet2 map (`.osm`) as the node's `map.lanelet2_path` does and say what it
    /// holds: lanelets, areas and paint used, elements skipped and why, extent, ground heights.
    Lanelet2 {
        /// The `.osm` file.
        map: PathBuf,
        #[command(flatten)]
        placement: Lanelet2Placement,
        /// Draw the rasterized road (grey) and paint (white) to this PNG, x to the right and
        /// y up, at most 4000 pixels a side.
        #[arg(long)]
        png: Option<PathBuf>,
    },
    /// Time a whole frame (voxelize → detector → Interaction Transformer) on a simulated scene.
    Bench {
        /// Parameter set: `compact` or `paper` (`params/<config>.param.yaml`), or a parameter
        /// file (`model.camera` there adds a camera stream to the compact preset).
        #[arg(long, default_value = "compact")]
        config: String,
        /// Timed frames.
        #[arg(long, default_value_t = 20)]
        frames: usize,
        /// Actors the prediction stage runs on.
        #[arg(long, default_value_t = 32)]
        actors: usize,
    },
    /// Score trained weights on a simulator split: AP, ADE / FDE / L2 and TCR (paper Tables I, II).
    Eval {
        /// Weights folder (`config.json` + `model.bpk`).
        #[arg(long, default_value = "weights/compact")]
        weights: PathBuf,
        /// `test` or `test-interact` (`val` and `val-interact`, for choosing settings, also work).
        #[arg(long, value_parser = parse_split, required_unless_present = "bags")]
        split: Option<Split>,
        /// Score labelled bags instead of a split: each a bag, or a folder of bags of one
        /// source, replayed through the node's pipeline; one table row per source.
        #[arg(long, num_args = 1.., conflicts_with = "split")]
        bags: Vec<PathBuf>,
        /// With `--bags`: judge only what lies within this front field of view [deg], for
        /// datasets that label only the front camera's view (KITTI).
        #[arg(long)]
        fov_deg: Option<f32>,
        /// Leave every map out (a bag's `grid_map_msgs/GridMap` messages, a scene's map), as for
        /// a stack without one.
        #[arg(long, conflicts_with = "lanelet2")]
        no_map: bool,
        /// Leave the cameras out (LiDAR and map only), as with the camera missing. Without it,
        /// weights with an image stream fuse every camera a bag holds, or a scene's front camera.
        #[arg(long)]
        no_cameras: bool,
        #[command(flatten)]
        map_file: MapFileArgs,
        /// With `--split`: build each scene's frames with its roads written as a Lanelet2 map
        /// and rasterized by the node's reader, instead of its GridMap.
        #[arg(long, requires = "split", conflicts_with = "no_map")]
        lanelet2_maps: bool,
        /// The node's parameter file: its `box_fit` and `tracker` sections fit and track the
        /// detections (default: their defaults, as in `params/node.yaml`).
        #[arg(long)]
        params: Option<PathBuf>,
        /// Where actors count: `nuscenes` (within 50 m of the ego) or `atg4d` (ahead of it,
        /// within 100 m).
        #[arg(long, default_value = "nuscenes", value_parser = parse_region)]
        region: EvalRegion,
        /// The split's first this many scenes.
        #[arg(long, default_value_t = 10)]
        scenes: usize,
        /// Labelled frames (10 Hz) per scene.
        #[arg(long, default_value_t = 10)]
        frames_per_scene: usize,
        /// Write the result as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Write the result as Markdown tables here.
        #[arg(long)]
        markdown: Option<PathBuf>,
    },
    /// Draw a scene's frames like the paper's Fig. 4: BEV input, ground truth, detections,
    /// predicted trajectories, colliding futures in red.
    Render {
        /// Weights folder of the model to draw.
        #[arg(long, default_value = "weights/compact")]
        weights: PathBuf,
        /// A second weights folder, drawn to the left of `--weights` (e.g. a baseline).
        #[arg(long)]
        baseline: Option<PathBuf>,
        /// `test`, `test-interact`, `val` or `train`.
        #[arg(long, value_parser = parse_split)]
        split: Split,
        /// Scene index within the split.
        #[arg(long, default_value_t = 0)]
        scene: u64,
        /// Labelled frames (10 Hz) to draw.
        #[arg(long, default_value_t = 10)]
        frames: usize,
        /// Folder for `frame_NNNN.png`.
        #[arg(long)]
        out: PathBuf,
        /// Draw detections scoring at least this.
        #[arg(long, default_value_t = RenderConfig::default().min_score)]
        min_score: f32,
    },
    /// Run the ROS 2 node; takes ROS arguments (`--ros-args -r __ns:=/perception -p key:=value
    /// --params-file params/node.yaml`).
    Node {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        ros_args: Vec<String>,
    },
    /// Measure a running node over DDS as a subscriber sees it: pipeline latency and
    /// processing time percentiles, frames per second, sweeps superseded (subscribes to
    /// `~/output/actors` too, so the model runs). `scripts/latency.sh` runs it beside the node
    /// and the player.
    Latency {
        /// The node's fully qualified name.
        #[arg(long, default_value = "/perception/interaction_transformer")]
        node: String,
        /// Measure for this long after the first frame [s].
        #[arg(long, default_value_t = 30.0)]
        duration: f64,
        /// The SROS2 enclave to subscribe as when `ROS_SECURITY_ENABLE=true`.
        #[arg(long)]
        enclave: Option<String>,
        /// Write the report as JSON here too.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Also print a JSON line with the report of each window of this many seconds (for a
        /// long watch: a soak run).
        #[arg(long)]
        every: Option<f64>,
    },
    /// Run bags through the node's pipeline (front end, model, outputs) as fast as the machine
    /// goes; or, with `--publish`, play one onto DDS like `ros2 bag play`.
    Replay {
        /// The bags: rosbag2 directories, or single .mcap / .db3 files.
        #[arg(required = true)]
        bags: Vec<PathBuf>,
        /// The trained weights: a folder `itx train` wrote, or the model.bpk inside one.
        #[arg(long, default_value = "weights/compact")]
        weights: PathBuf,
        /// The point-cloud topic that drives frames (default: each bag's first).
        #[arg(long)]
        pointcloud_topic: Option<String>,
        /// Stop each bag after this many frames.
        #[arg(long)]
        max_frames: Option<u64>,
        /// Record the outputs into this new bag directory.
        #[arg(long)]
        record: Option<PathBuf>,
        /// With `--record`: record the input messages too.
        #[arg(long, requires = "record")]
        record_inputs: bool,
        /// The node's parameter file: its `box_fit` and `tracker` sections fit and track the
        /// detections, so the replay does as that node would (default: their defaults, as in
        /// `params/node.yaml`).
        #[arg(long, conflicts_with = "publish")]
        params: Option<PathBuf>,
        #[command(flatten)]
        map_file: MapFileArgs,
        /// Score the outputs against the bags' `/ground_truth/actors` (paper metrics).
        #[arg(long)]
        eval: bool,
        /// Leave the bags' cameras out (LiDAR and map only). Without it, weights with an image
        /// stream fuse every camera a bag holds (`<name>/image[/compressed]` beside
        /// `<name>/camera_info`).
        #[arg(long, conflicts_with = "publish")]
        no_cameras: bool,
        /// Write BEV PNGs (points, map, ground truth, detections, trajectories) here.
        #[arg(long)]
        render: Option<PathBuf>,
        /// With `--render`: draw every n-th frame.
        #[arg(long, default_value_t = 1)]
        render_every: u64,
        /// Print the summary as JSON here too.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Publish the recorded messages on DDS with their recorded timing instead.
        #[arg(long)]
        publish: bool,
        /// With `--publish`: playback speed (2 plays twice as fast as recorded).
        #[arg(long, default_value_t = 1.0)]
        rate: f64,
        /// With `--publish`: start over at the end, until interrupted.
        #[arg(long = "loop")]
        loop_playback: bool,
        /// With `--publish`: publish the bag's time on `/clock`.
        #[arg(long)]
        clock: bool,
        /// With `--publish`: wait this long after creating the publishers so subscribers can
        /// match [s].
        #[arg(long, default_value_t = 0.0)]
        delay: f64,
        /// With `--publish`: the SROS2 enclave to publish as when `ROS_SECURITY_ENABLE=true`
        /// (the node takes `--ros-args --enclave NAME`; see docs/security.md).
        #[arg(long, requires = "publish")]
        enclave: Option<String>,
        /// With `--publish`: inject faults from this seed, for a soak run: camera topics silent
        /// 4 s in every 20 s, maps dropped at random, TF copies 60 s ahead and back every 15 s,
        /// a malformed sample every 2 s, a 24 MiB sample on the point-cloud topic every 60 s.
        #[arg(long, requires = "publish")]
        faults: Option<u64>,
    },
}

#[derive(Subcommand)]
enum BagCommand {
    /// Rebuild a bag directory's metadata.yaml from its files, like `ros2 bag reindex`; an MCAP
    /// file cut short (no summary or footer) is first rewritten with every message of its
    /// complete chunks, the original kept as `<file>.damaged`.
    Reindex {
        /// The bag directory.
        bag: PathBuf,
    },
}

#[derive(Subcommand)]
enum Dataset {
    /// One nuScenes scene (LiDAR sweeps, ego poses, front camera, vehicle labels with 3 s futures).
    Nuscenes {
        /// The nuScenes root, holding `v1.0-*/`, `samples/` and `sweeps/`.
        #[arg(long)]
        dataroot: PathBuf,
        /// The table version, e.g. `v1.0-mini` or `v1.0-trainval`.
        #[arg(long, default_value = "v1.0-mini")]
        version: String,
        /// The scene name, e.g. `scene-0061`.
        #[arg(long)]
        scene: String,
        /// The bag directory to create (it must not exist).
        #[arg(long)]
        out: PathBuf,
        /// Leave out the front camera.
        #[arg(long)]
        no_camera: bool,
    },
    /// KITTI object frames (or frames in KITTI's layout): one sweep and its vehicle labels each.
    Kitti {
        /// The folder holding `velodyne/`, `label_2/` and `calib/` (KITTI's `training/`).
        #[arg(long)]
        root: PathBuf,
        /// The bag directory to create (it must not exist).
        #[arg(long)]
        out: PathBuf,
        /// Frame ids to write, in this order [default: every `velodyne/*.bin`].
        #[arg(long, value_delimiter = ',')]
        frames: Option<Vec<String>>,
        /// Height of the point cloud's origin above the road [m] (KITTI's Velodyne: 1.73).
        #[arg(long, default_value_t = interaction_transformer::kitti::KITTI_LIDAR_HEIGHT_M)]
        lidar_height_m: f64,
        /// The labels' `x y z` is the box centre, not KITTI's bottom centre.
        #[arg(long)]
        labels_at_box_centre: bool,
    },
}

/// How a Lanelet2 file is placed and rasterized (the node's `map.lanelet2_*` parameters).
#[derive(Args)]
struct Lanelet2Placement {
    /// `LAT,LON` [deg] of the `map` origin, for nodes without `local_x`/`local_y`.
    #[arg(long, value_parser = parse_lat_lon)]
    lanelet2_origin: Option<[f64; 2]>,
    /// Cell side of the road and lane layers [m].
    #[arg(long, default_value_t = Lanelet2Options::default().resolution_m)]
    lanelet2_resolution_m: f64,
}

impl Lanelet2Placement {
    /// Reads and rasterizes `path`, saying on stderr what it held.
    fn read(
        &self,
        path: &Path,
    ) -> Result<(MapRaster, Lanelet2Summary), Box<dyn std::error::Error>> {
        let options = Lanelet2Options {
            origin_deg: self.lanelet2_origin,
            resolution_m: self.lanelet2_resolution_m,
            ..Lanelet2Options::default()
        };
        let started = std::time::Instant::now();
        let (map, summary) = MapRaster::from_lanelet2_file(path, &options)?;
        let elevation = match summary.elevation_m {
            Some([lo, hi]) => format!("ground {lo:.2} to {hi:.2} m"),
            None => "no ground heights (no `ele`)".into(),
        };
        eprintln!(
            "{}: {} lanelets, {} areas, {} painted lines used, {} elements skipped; \
             {:.0} × {:.0} m from ({:.1}, {:.1}) in `{}`: {:.0} m² drivable, {:.0} m² paint, \
             {elevation}; rasterized in {:.2} s",
            path.display(),
            summary.lanelets,
            summary.areas,
            summary.painted_lines,
            summary.skipped,
            summary.size_m[0],
            summary.size_m[1],
            summary.min_m[0],
            summary.min_m[1],
            map.frame_id(),
            summary.drivable_m2,
            summary.paint_m2,
            started.elapsed().as_secs_f64(),
        );
        for reason in &summary.skipped_reasons {
            eprintln!("  skipped {reason}");
        }
        Ok((map, summary))
    }
}

/// A map file in place of the bags' map messages.
#[derive(Args)]
struct MapFileArgs {
    /// A Lanelet2 map (`.osm`) in the bags' `map` frame, used instead of their map messages
    /// (as the node's `map.lanelet2_path`).
    #[arg(long)]
    lanelet2: Option<PathBuf>,
    #[command(flatten)]
    placement: Lanelet2Placement,
}

impl MapFileArgs {
    /// The map source these flags ask for; without `--lanelet2`, `default`.
    fn source(&self, default: MapSource) -> Result<MapSource, Box<dyn std::error::Error>> {
        match &self.lanelet2 {
            Some(path) => Ok(MapSource::Fixed(Arc::new(self.placement.read(path)?.0))),
            None => Ok(default),
        }
    }
}

/// The map's road (grey) and paint (white) as a PNG, x to the right and y up.
fn draw_map(
    map: &MapRaster,
    summary: &Lanelet2Summary,
    path: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    const MAX_SIDE_PX: f64 = 4000.0;
    let [width_m, height_m] = summary.size_m;
    let resolution_m = (width_m.max(height_m) / MAX_SIDE_PX).max(0.1) as f32;
    let geometry = BevGeometry {
        x_min_m: 0.0,
        x_max_m: width_m as f32,
        y_min_m: 0.0,
        y_max_m: height_m as f32,
        resolution_m,
    };
    let corner = Isometry3::translation(summary.min_m[0], summary.min_m[1], 0.0);
    let layers = map.rasterize(&corner, &geometry);
    let (rows, cols) = (geometry.rows(), geometry.cols());
    let mut image = image::RgbImage::new(rows as u32, cols as u32);
    for r in 0..rows {
        for c in 0..cols {
            let (road, lane) = (layers.road[r * cols + c], layers.lane[r * cols + c]);
            let grey = 25.0 + 75.0 * road + 155.0 * lane;
            let v = grey.clamp(0.0, 255.0) as u8;
            image.put_pixel(r as u32, (cols - 1 - c) as u32, image::Rgb([v, v, v]));
        }
    }
    image
        .save(path)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    eprintln!(
        "drew {} ({rows} × {cols} px at {resolution_m} m)",
        path.display()
    );
    Ok(())
}

fn parse_lat_lon(text: &str) -> Result<[f64; 2], String> {
    let parsed = text
        .split_once(',')
        .and_then(|(lat, lon)| Some([lat.trim().parse().ok()?, lon.trim().parse().ok()?]));
    parsed.ok_or_else(|| format!("`{text}`: expected LAT,LON in degrees"))
}

fn parse_region(name: &str) -> Result<EvalRegion, String> {
    match name {
        "nuscenes" => Ok(EvalRegion::NUSCENES),
        "atg4d" => Ok(EvalRegion::ATG4D),
        _ => Err(format!("`{name}` is not a region: nuscenes or atg4d")),
    }
}

fn parse_split(name: &str) -> Result<Split, String> {
    Split::from_name(name).ok_or_else(|| {
        format!("`{name}` is not a split: test, test-interact, val, val-interact or train")
    })
}

fn parse_frame_selection(name: &str) -> Result<FrameSelection, String> {
    match name {
        "all" => Ok(FrameSelection::All),
        "interact" => Ok(FrameSelection::Interact),
        _ => Err(format!(
            "`{name}` is not a frame selection: all or interact"
        )),
    }
}

/// `20s`, `1.5s`, `500ms`, `2min` or a plain number of seconds → seconds.
fn parse_duration_s(text: &str) -> Result<f64, String> {
    let (number, scale) = if let Some(n) = text.strip_suffix("ms") {
        (n, 1e-3)
    } else if let Some(n) = text.strip_suffix("min") {
        (n, 60.0)
    } else if let Some(n) = text.strip_suffix('s') {
        (n, 1.0)
    } else {
        (text, 1.0)
    };
    match number.trim().parse::<f64>() {
        Ok(value) if value.is_finite() && value > 0.0 => Ok(value * scale),
        _ => Err(format!(
            "`{text}` is not a positive duration such as 20s, 500ms or 2min"
        )),
    }
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    match run(Cli::parse().command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error}");
            ExitCode::FAILURE
        }
    }
}

fn run(command: Command) -> Result<(), Box<dyn std::error::Error>> {
    match command {
        Command::Info { bag } => {
            print!("{}", BagReader::open(&bag)?.info());
        }
        Command::Bag {
            command: BagCommand::Reindex { bag },
        } => {
            for file in interaction_transformer::bag::reindex(&bag)? {
                let repaired = file.damaged_original.map_or(String::new(), |original| {
                    format!(
                        " (cut short: rewritten, original kept as {})",
                        original.display()
                    )
                });
                println!(
                    "{}: {} messages{repaired}",
                    file.path.display(),
                    file.message_count
                );
            }
            println!("wrote {}", bag.join("metadata.yaml").display());
        }
        Command::Voxelize {
            bag,
            params,
            pointcloud_topic,
            frames,
            png,
        } => {
            let config = PerceptionConfig::from_file(&params)?;
            let reader = BagReader::open(&bag)?;
            let mut pipeline = Pipeline::new(PipelineConfig::lidar_only(config.clone()), None)?;
            let shutdown = ShutdownSignal::install()?;
            let bev = &config.bev;
            println!(
                "BEV tensor [C, H, W] = [{}, {}, {}] ({} sweeps x {} Z bins{}), {} m cells",
                bev.channels(),
                bev.grid.rows(),
                bev.grid.cols(),
                bev.max_sweeps,
                bev.z_bins(),
                if bev.map_channels {
                    " + road, lane"
                } else {
                    ""
                },
                bev.grid.resolution_m
            );
            println!(
                "{:>20} {:>7} {:>9} {:>9} {:>9} {:>4}",
                "stamp [s]", "sweeps", "points", "binned", "occupied", "map"
            );
            let mut last_image = None;
            let summary = replay_frames(
                &reader,
                &mut pipeline,
                pointcloud_topic.as_deref(),
                frames,
                Some(&shutdown),
                |frame| {
                    let plane = frame.tensor.rows * frame.tensor.cols;
                    let newest = &frame.tensor.data[..bev.z_bins() * plane];
                    let occupied = (0..plane)
                        .filter(|&cell| (0..bev.z_bins()).any(|k| newest[k * plane + cell] > 0.0))
                        .count();
                    println!(
                        "{:>20.3} {:>7} {:>9} {:>9} {:>9} {:>4}",
                        frame.stamp_ns as f64 * 1e-9,
                        frame.sweeps_used,
                        frame.stats.points_in,
                        frame.stats.points_binned,
                        occupied,
                        if frame.map_used { "yes" } else { "no" }
                    );
                    if png.is_some() {
                        last_image = Some(render_bev(frame.tensor, bev));
                    }
                },
            )?;
            println!(
                "{} frames from {} ({} messages); {}{}",
                summary.frames,
                summary.pointcloud_topic,
                summary.messages_read,
                summary.counters,
                if summary.stopped_early {
                    " (stopped early)"
                } else {
                    ""
                }
            );
            if let (Some(path), Some(image)) = (png, last_image) {
                image
                    .save(&path)
                    .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
                println!("wrote {}", path.display());
            }
        }
        Command::Simulate {
            seed,
            duration,
            out,
            zstd_level,
            lidar,
            lidar_height_m,
            roadside,
            see_through,
            guard_rails,
            bicycles,
            lanelet2,
        } => {
            let shutdown = ShutdownSignal::install()?;
            if let Some(path) = &lanelet2 {
                std::fs::write(path, lanelet2_xml(&World::generate(seed)))
                    .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
            }
            let mut config = SimConfig {
                seed,
                duration_s: duration,
                world: WorldConfig {
                    roadside,
                    see_through,
                    guard_rails,
                    bicycles,
                },
                ..SimConfig::default()
            };
            if let Some(model) = lidar {
                config.lidar = model.apply(&config.lidar);
            }
            if let Some(height_m) = lidar_height_m {
                config.lidar.mount_xyz_m[2] = height_m;
            }
            let bar = ProgressBar::new(1000).with_style(ProgressStyle::with_template(
                "{spinner} simulating [{bar:40}] {percent}% {elapsed} (eta {eta})",
            )?);
            let summary = record_scenario(
                config,
                &out,
                zstd_level,
                |done| bar.set_position((done * 1000.0) as u64),
                || shutdown.is_requested(),
            )?;
            bar.finish_and_clear();
            println!(
                "wrote {} ({} messages{})",
                summary.bag.display(),
                summary.messages,
                if summary.stopped_early {
                    ", stopped early"
                } else {
                    ""
                }
            );
        }
        Command::Convert {
            dataset:
                Dataset::Nuscenes {
                    dataroot,
                    version,
                    scene,
                    out,
                    no_camera,
                },
        } => {
            let config = ConvertConfig {
                camera: !no_camera,
                ..ConvertConfig::default()
            };
            let bar = ProgressBar::new(0).with_style(ProgressStyle::with_template(
                "{spinner} converting [{bar:40}] {pos}/{len} sweeps {elapsed} (eta {eta})",
            )?);
            let summary =
                convert_scene(&dataroot, &version, &scene, &out, &config, |done, total| {
                    bar.set_length(total);
                    bar.set_position(done);
                })?;
            bar.finish_and_clear();
            println!(
                "wrote {}: {} ({}), {} LiDAR sweeps ({} keyframes), {} camera images, {} vehicle tracks, {} labelled boxes",
                summary.bag_dir.display(),
                summary.scene,
                summary.location,
                summary.lidar_sweeps,
                summary.lidar_keyframes,
                summary.camera_images,
                summary.vehicle_tracks,
                summary.labelled_boxes
            );
        }
        Command::Convert {
            dataset:
                Dataset::Kitti {
                    root,
                    out,
                    frames,
                    lidar_height_m,
                    labels_at_box_centre,
                },
        } => {
            let config = kitti::ConvertConfig {
                frames,
                lidar_height_m,
                label_origin: if labels_at_box_centre {
                    kitti::LabelOrigin::Centre
                } else {
                    kitti::LabelOrigin::BottomCentre
                },
            };
            let bar = ProgressBar::new(0).with_style(ProgressStyle::with_template(
                "{spinner} converting [{bar:40}] {pos}/{len} frames {elapsed} (eta {eta})",
            )?);
            let summary = kitti::convert_kitti(&root, &out, &config, |done, total| {
                bar.set_length(total);
                bar.set_position(done);
            })?;
            bar.finish_and_clear();
            println!(
                "wrote {}: {} frames, {} points, {} vehicles ({} with LiDAR points), {} \
                 pedestrians and cyclists, {} other objects dropped",
                summary.bag_dir.display(),
                summary.frames,
                summary.points,
                summary.vehicles,
                summary.observable_vehicles,
                summary.people,
                summary.dropped_objects
            );
        }
        Command::Train {
            params,
            out,
            steps,
            resume,
            init_weights,
            freeze_detector,
        } => {
            let mut config = TrainConfig::from_file(&params)?;
            if let Some(steps) = steps {
                config.train.steps = steps;
            }
            let options = RunOptions {
                resume,
                progress: true,
                max_steps: None,
            };
            let device = default_device();
            let summary = match (init_weights, freeze_detector) {
                (Some(weights), true) => {
                    train::fine_tune_prediction(&config, &device, &out, &weights, options)?
                }
                (None, true) if resume => {
                    train::fine_tune_prediction(&config, &device, &out, &out, options)?
                }
                (None, true) => {
                    return Err("--freeze-detector needs --init-weights or --resume".into())
                }
                (Some(weights), false) => {
                    train::run_from_weights(&config, &device, &out, &weights, options)?
                }
                (None, false) => train::run(&config, &device, &out, options)?,
            };
            println!(
                "trained to step {}; weights in {}",
                summary.next_step,
                out.display()
            );
        }
        Command::TrainClassifier {
            base,
            out,
            train_scenes,
            val_scenes,
            frames_per_scene,
            steps,
            min_confidence,
            hidden_channels,
            seed,
        } => {
            let base = TrainedModel::load(&base, &default_device())?;
            let options = ClassifierOptions {
                train_scenes,
                val_scenes,
                frames_per_scene,
                steps,
                min_confidence,
                hidden_channels,
                seed,
                ..ClassifierOptions::default()
            };
            let report = train_classifier(&base, &options, &out, true)?;
            println!("{report}");
            println!("model with the classification head in {}", out.display());
        }
        Command::Ablate {
            base,
            out,
            steps,
            train_scenes,
            train_frames_per_scene,
            train_frames,
            only,
            collision_weight,
            learning_rate,
            no_eval,
            interact_scenes,
            test_scenes,
            frames_per_scene,
            results,
        } => {
            let base = TrainedModel::load(&base, &default_device())?;
            let mut eval = AblationEval::default();
            eval.interact.scenes = interact_scenes;
            eval.test.scenes = test_scenes;
            eval.interact.frames_per_scene = frames_per_scene;
            eval.test.frames_per_scene = frames_per_scene;
            let options = ablation::AblationOptions {
                steps,
                train_data: ablation::TrainData {
                    scenes: train_scenes,
                    frames_per_scene: train_frames_per_scene,
                    selection: train_frames,
                    learning_rate,
                },
                only,
                collision_weight,
                eval: (!no_eval).then_some(eval),
                progress: true,
            };
            let ablation = ablation::run(&base, &out, &options)?;
            for run in &ablation.runs {
                println!("{}: {}", run.variant.name, run.folder.display());
            }
            if let Some(tables) = ablation.results {
                let block = tables.to_markdown();
                print!("{block}");
                ablation::report::write_results(&results, &block)
                    .map_err(|e| format!("cannot write {}: {e}", results.display()))?;
                println!("tables written to {}", results.display());
            }
        }
        Command::Lanelet2 {
            map,
            placement,
            png,
        } => {
            let (raster, summary) = placement.read(&map)?;
            if let Some(path) = png {
                draw_map(&raster, &summary, &path)?;
            }
        }
        Command::Bench {
            config,
            frames,
            actors,
        } => {
            let path = match config.as_str() {
                "compact" | "paper" => PathBuf::from(format!("params/{config}.param.yaml")),
                file if file.ends_with(".yaml") => PathBuf::from(file),
                _ => {
                    return Err(format!(
                        "--config {config}: expected compact, paper or a .param.yaml file"
                    )
                    .into())
                }
            };
            let params = TrainConfig::from_file(&path)?;
            let description = params.description;
            let mut bench_config = BenchConfig::new(description.model, description.perception);
            bench_config.frames = frames;
            bench_config.actors = actors;
            println!("{}", bench::run(&bench_config, &default_device())?);
        }
        Command::Eval {
            weights,
            split,
            bags,
            fov_deg,
            no_map,
            no_cameras,
            map_file,
            lanelet2_maps,
            params,
            region,
            scenes,
            frames_per_scene,
            json,
            markdown,
        } => {
            let model = TrainedModel::load(&weights, &default_device())?;
            let DetectionParams { box_fit, tracker } = DetectionParams::load(params.as_deref())?;
            let write = |path: &PathBuf, text: String| {
                std::fs::write(path, text)
                    .map_err(|e| format!("cannot write {}: {e}", path.display()))
            };
            if split.is_some() && map_file.lanelet2.is_some() {
                return Err("--lanelet2 replaces the maps of --bags; with --split, \
                            --lanelet2-maps builds each scene's own"
                    .into());
            }
            let Some(split) = split else {
                let without = if no_map {
                    MapSource::Without
                } else {
                    MapSource::Messages
                };
                let cameras = if no_cameras || !model.inference_net().has_image_stream() {
                    Vec::new()
                } else {
                    let mut all = Vec::new();
                    for source in &bags {
                        all.extend(sources::bags_of(source)?);
                    }
                    replay::cameras_of_bags(&all)?
                };
                let config = PipelineConfig {
                    cameras,
                    map: map_file.source(without)?,
                    box_fit,
                    tracker,
                    ..PipelineConfig::lidar_only(model.config().perception.clone())
                };
                let mut pipeline = Pipeline::new(config, Some(Box::new(model)))?;
                let mut options = HarnessOptions {
                    progress: true,
                    ..HarnessOptions::default()
                };
                options.breakdown.field_of_view_deg = fov_deg;
                let shutdown = ShutdownSignal::install()?;
                let scores = score_sources(&bags, &mut pipeline, &options, Some(&shutdown))?;
                for score in &scores {
                    println!(
                        "## {}

{}",
                        score.source.display(),
                        score.summary
                    );
                }
                let table = sources::markdown_table(&scores);
                println!("{table}");
                if let Some(path) = json {
                    write(&path, serde_json::to_string_pretty(&scores)? + "\n")?;
                }
                if let Some(path) = markdown {
                    write(&path, table)?;
                }
                return Ok(());
            };
            let mut options = SplitEval {
                split,
                scenes,
                frames_per_scene,
                map: match (no_map, lanelet2_maps) {
                    (true, _) => SceneMap::Without,
                    (_, true) => SceneMap::Lanelet2,
                    _ => SceneMap::GridMap,
                },
                box_fit,
                tracker,
                cameras: !no_cameras,
                ..SplitEval::default()
            };
            options.metrics.region = region;
            let result = evaluate_split(&model, &options, true)?;
            print!("{result}");
            if let Some(path) = json {
                write(&path, serde_json::to_string_pretty(&result)? + "\n")?;
            }
            if let Some(path) = markdown {
                write(&path, result.to_markdown())?;
            }
        }
        Command::Render {
            weights,
            baseline,
            split,
            scene,
            frames,
            out,
            min_score,
        } => {
            let device = default_device();
            let model = TrainedModel::load(&weights, &device)?;
            let baseline = baseline
                .map(|path| TrainedModel::load(&path, &device))
                .transpose()?;
            let models: Vec<&TrainedModel> = baseline.iter().chain([&model]).collect();
            let options = SceneRender {
                split,
                scene,
                frames,
                style: RenderConfig {
                    min_score,
                    ..RenderConfig::default()
                },
            };
            let written = render_scene(&models, &options, &out)?;
            println!("wrote {} frames to {}", written.len(), out.display());
        }
        Command::Node { ros_args } => run_node(NodeArgs::parse(&ros_args)?)?,
        Command::Latency {
            node,
            duration,
            enclave,
            json,
            every,
        } => {
            let shutdown = ShutdownSignal::install()?;
            let options = LatencyOptions {
                node,
                duration_s: duration,
                enclave,
                every_s: every,
                ..LatencyOptions::default()
            };
            let print_window = |window: &latency::LatencyReport| match serde_json::to_string(window)
            {
                Ok(line) => println!("{line}"),
                Err(e) => tracing::warn!("window report: {e}"),
            };
            let report = latency::measure(&options, || shutdown.is_requested(), print_window)?;
            print!("{}", report.to_markdown());
            if let Some(path) = json {
                std::fs::write(&path, serde_json::to_string_pretty(&report)?)?;
            }
        }
        Command::Replay {
            bags,
            weights,
            pointcloud_topic,
            max_frames,
            record,
            record_inputs,
            params,
            map_file,
            eval,
            no_cameras,
            render,
            render_every,
            json,
            publish,
            rate,
            loop_playback,
            clock,
            delay,
            enclave,
            faults,
        } => {
            let shutdown = ShutdownSignal::install()?;
            if publish {
                let [bag] = bags.as_slice() else {
                    return Err("--publish plays one bag".into());
                };
                let options = PlayOptions {
                    rate,
                    loop_playback,
                    clock,
                    delay_s: delay,
                    enclave,
                    faults: faults.map(FaultPlan::soak),
                    ..PlayOptions::default()
                };
                let summary = play_bag(bag, &options, || shutdown.is_requested())?;
                println!(
                    "published {} messages in {} pass(es); skipped {}{}",
                    summary.messages_published,
                    summary.passes,
                    summary.messages_skipped,
                    if summary.stopped_early {
                        " (stopped early)"
                    } else {
                        ""
                    }
                );
                if options.faults.is_some() {
                    println!(
                        "faults injected: {}",
                        serde_json::to_string(&summary.faults)?
                    );
                }
                return Ok(());
            }
            let model = TrainedModel::load(&weights, &default_device())?;
            let cameras = if no_cameras || !model.inference_net().has_image_stream() {
                Vec::new()
            } else {
                replay::cameras_of_bags(&bags)?
            };
            let DetectionParams { box_fit, tracker } = DetectionParams::load(params.as_deref())?;
            let config = PipelineConfig {
                cameras,
                box_fit,
                tracker,
                map: map_file.source(MapSource::Messages)?,
                ..PipelineConfig::lidar_only(model.config().perception.clone())
            };
            let mut pipeline = Pipeline::new(config, Some(Box::new(model)))?;
            let options = HarnessOptions {
                pointcloud_topic,
                max_frames,
                record,
                record_inputs,
                evaluate: eval,
                render_dir: render,
                render_every,
                progress: true,
                ..HarnessOptions::default()
            };
            let summary = harness::run(&bags, &mut pipeline, &options, Some(&shutdown))?;
            print!("{summary}");
            if let Some(path) = json {
                std::fs::write(&path, serde_json::to_string_pretty(&summary)?)?;
            }
        }
    }
    Ok(())
}
