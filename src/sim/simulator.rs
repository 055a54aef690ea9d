//! The scenario clock: steps the traffic at 10 ms ticks (kept ahead of the recording by the
//! label horizon, so futures are known), renders each sensor at its rate from the recorded
//! history, and emits the messages of each tick in a fixed order.

use std::collections::VecDeque;

use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector2, Vector3};

use super::config::{SimConfig, TICKS_PER_S};
use super::history::History;
use super::interact::blocked;
use super::labels::{lane_occupants, LabelConfig, LabelInput};
use super::lidar::{to_point_cloud, LidarPoint};
use super::localization::LocalizationError;
use super::noise::{sub_rng, Stream};
use super::scene::{Owner, Scene};
use super::traffic::{ActorFrame, Traffic, VehicleSpec};
use super::world::World;
use super::SimError;
use crate::ros::cdr::{self, CdrError};
use crate::ros::msgs::builtin_interfaces::Time;
use crate::ros::msgs::geometry_msgs::{Transform, TransformStamped};
use crate::ros::msgs::grid_map_msgs::GridMap;
use crate::ros::msgs::interaction_transformer_msgs::GroundTruthActors;
use crate::ros::msgs::sensor_msgs::{CameraInfo, CompressedImage, PointCloud2};
use crate::ros::msgs::std_msgs::Header;
use crate::ros::msgs::tf2_msgs::TFMessage;
use crate::ros::msgs::RosMessage;

/// Topic names of the stream.
pub mod topics {
    pub const LIDAR: &str = "/lidar/points";
    pub const CAMERA_IMAGE: &str = "/camera_front/image/compressed";
    pub const CAMERA_INFO: &str = "/camera_front/camera_info";
    pub const TF: &str = "/tf";
    pub const TF_STATIC: &str = "/tf_static";
    pub const MAP: &str = "/map";
    pub const GROUND_TRUTH: &str = "/ground_truth/actors";
}

/// Frame names.
const MAP_FRAME: &str = "map";
const BASE_FRAME: &str = "base_link";
const LIDAR_FRAME: &str = "lidar";
const CAMERA_FRAME: &str = "camera_front";

/// One message of the stream.
#[derive(Debug, Clone, PartialEq)]
pub enum SimMessage {
    PointCloud(PointCloud2),
    Image(CompressedImage),
    CameraInfo(CameraInfo),
    Tf(TFMessage),
    Map(GridMap),
    GroundTruth(GroundTruthActors),
}

impl SimMessage {
    /// The ROS type name (`pkg/msg/Type`).
    pub fn type_name(&self) -> &'static str {
        match self {
            Self::PointCloud(_) => PointCloud2::TYPE_NAME,
            Self::Image(_) => CompressedImage::TYPE_NAME,
            Self::CameraInfo(_) => CameraInfo::TYPE_NAME,
            Self::Tf(_) => TFMessage::TYPE_NAME,
            Self::Map(_) => GridMap::TYPE_NAME,
            Self::GroundTruth(_) => GroundTruthActors::TYPE_NAME,
        }
    }

    /// CDR bytes with the encapsulation header, as a bag stores them.
    pub fn encode(&self) -> Result<Vec<u8>, CdrError> {
        match self {
            Self::PointCloud(m) => cdr::encode(m),
            Self::Image(m) => cdr::encode(m),
            Self::CameraInfo(m) => cdr::encode(m),
            Self::Tf(m) => cdr::encode(m),
            Self::Map(m) => cdr::encode(m),
            Self::GroundTruth(m) => cdr::encode(m),
        }
    }
}

/// A message with its topic and the time it is logged (published) [ns].
#[derive(Debug, Clone, PartialEq)]
pub struct StampedMessage {
    pub topic: &'static str,
    pub log_time_ns: i64,
    pub message: SimMessage,
}

/// A finished sweep with what each point hit (the hit owner is not published).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRecord {
    /// Sweep start [ns] (the cloud's header stamp).
    pub stamp_ns: i64,
    pub points: Vec<LidarPoint>,
    pub cloud: PointCloud2,
    /// Returns per vehicle index.
    pub points_per_actor: Vec<u32>,
}

/// What one 10 ms tick produced, in emission order.
#[derive(Debug, Clone, Default)]
pub struct Tick {
    pub log_time_ns: i64,
    pub tf_static: Option<TFMessage>,
    pub map: Option<GridMap>,
    pub camera: Option<(CameraInfo, CompressedImage)>,
    pub tf: Option<TFMessage>,
    pub sweep: Option<SweepRecord>,
    pub labels: Option<GroundTruthActors>,
    /// At labelled frames: track ids of the labelled actors the interact selector calls
    /// blocked ([`super::interact::blocked`]), ascending.
    pub blocked: Vec<u32>,
}

/// A scenario being simulated; iterate it for the message stream.
pub struct Simulator {
    config: SimConfig,
    world: World,
    traffic: Traffic,
    specs: Vec<VehicleSpec>,
    history: History,
    localization: LocalizationError,
    /// Next recording tick (0 is the first recorded instant).
    next_tick: u64,
    warmup_ticks: u64,
    pending: VecDeque<StampedMessage>,
    render_camera: bool,
}

impl Simulator {
    /// Generates the world and traffic of `config.seed`.
    pub fn new(config: SimConfig) -> Result<Self, SimError> {
        config.validate()?;
        let world = World::generate_with(config.seed, config.world);
        let horizon_s = config.warmup_s + config.duration_s;
        let traffic = Traffic::populate(&world, &config.traffic, config.seed, horizon_s);
        let specs = (0..traffic.vehicle_count())
            .map(|i| *traffic.spec(i))
            .collect();
        let mut history = History::default();
        history.push(traffic.frames(&world));
        let warmup_ticks = (config.warmup_s * TICKS_PER_S as f64).round() as u64;
        Ok(Self {
            localization: LocalizationError::new(config.seed),
            config,
            world,
            traffic,
            specs,
            history,
            next_tick: 0,
            warmup_ticks,
            pending: VecDeque::new(),
            render_camera: true,
        })
    }

    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    /// Fixed attributes of every vehicle, by track id (0 is the ego).
    pub fn specs(&self) -> &[VehicleSpec] {
        &self.specs
    }

    /// Fraction of the recording done, in [0, 1] (for progress bars).
    pub fn progress(&self) -> f64 {
        (self.next_tick as f64 / self.duration_ticks() as f64).min(1.0)
    }

    pub(crate) fn set_render_camera(&mut self, on: bool) {
        self.render_camera = on;
    }

    fn duration_ticks(&self) -> u64 {
        (self.config.duration_s * TICKS_PER_S as f64).round() as u64
    }

    fn sweep_ticks(&self) -> u64 {
        (TICKS_PER_S as f64 / self.config.lidar.rate_hz).round() as u64
    }

    /// Stamp of recording tick `r` [ns].
    fn stamp_ns(&self, r: u64) -> i64 {
        self.config.start_stamp_ns + r as i64 * (1_000_000_000 / TICKS_PER_S as i64)
    }

    /// Absolute traffic tick of a stamp (fractional between ticks).
    fn tick_of(&self, stamp_ns: i64) -> f64 {
        self.warmup_ticks as f64
            + (stamp_ns - self.config.start_stamp_ns) as f64 * TICKS_PER_S as f64 * 1e-9
    }

    /// Steps the traffic until the history holds absolute tick `tick`.
    fn simulate_to(&mut self, tick: u64) {
        let dt = 1.0 / TICKS_PER_S as f64;
        while self.history.end_tick() <= tick {
            self.traffic.step(&self.world, dt);
            self.history.push(self.traffic.frames(&self.world));
        }
    }

    /// Actor `track_id` at `stamp_ns`, interpolated, if still in the recorded window.
    pub fn actor_at(&self, track_id: usize, stamp_ns: i64) -> Option<ActorFrame> {
        self.history.interpolate(track_id, self.tick_of(stamp_ns))
    }

    /// The true pose of the ego's `base_link` in `map` at `stamp_ns`: on the ground under
    /// the box centre, tilted with the terrain.
    pub fn true_map_from_base(&self, stamp_ns: i64) -> Option<Isometry3<f64>> {
        self.actor_at(0, stamp_ns).map(|f| self.pose_on_ground(&f))
    }

    fn pose_on_ground(&self, f: &ActorFrame) -> Isometry3<f64> {
        let g = self.world.terrain.gradient(f.x_m, f.y_m);
        let up = Vector3::new(-g.x, -g.y, 1.0).normalize();
        let (s, c) = f.yaw_rad.sin_cos();
        let forward = Vector3::new(c, s, g.x * c + g.y * s).normalize();
        let left = up.cross(&forward).normalize();
        let forward = left.cross(&up);
        let rot = Rotation3::from_basis_unchecked(&[forward, left, up]);
        let z = self.world.ground_z_m(f.x_m, f.y_m);
        Isometry3::from_parts(
            Translation3::new(f.x_m, f.y_m, z),
            UnitQuaternion::from_rotation_matrix(&rot),
        )
    }

    /// `base_link` ← `lidar`.
    pub fn base_from_lidar(&self) -> Isometry3<f64> {
        let lidar = &self.config.lidar;
        let [x, y, z] = lidar.mount_xyz_m;
        let [roll, pitch, yaw] = lidar.mount_rpy_rad;
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(roll, pitch, yaw),
        )
    }

    fn header(&self, r: u64, frame: &str) -> Header {
        Header {
            stamp: Time::from_nanos(self.stamp_ns(r)),
            frame_id: frame.into(),
        }
    }

    fn transform(
        &self,
        r: u64,
        parent: &str,
        child: &str,
        iso: &Isometry3<f64>,
    ) -> TransformStamped {
        TransformStamped {
            header: self.header(r, parent),
            child_frame_id: child.into(),
            transform: Transform::from(iso),
        }
    }

    /// Renders the sweep that starts at recording tick `r`.
    fn sweep(&self, r: u64) -> SweepRecord {
        let lidar = &self.config.lidar;
        let start_tick = self.warmup_ticks + r;
        let frames = self.history.at(start_tick).expect("simulated ahead");
        let ego = frames[0];
        let scene = Scene::build(
            &self.world,
            frames,
            &self.specs,
            Some(0),
            Vector2::new(ego.x_m, ego.y_m),
            lidar.max_range_m + 5.0,
            lidar.period_s(),
        );
        let base_from_lidar = self.base_from_lidar();
        let map_from_lidar = |t_s: f64| {
            let f = self
                .history
                .interpolate(0, start_tick as f64 + t_s * TICKS_PER_S as f64)
                .expect("simulated ahead");
            self.pose_on_ground(&f) * base_from_lidar
        };
        let sweep_index = r / self.sweep_ticks();
        let mut rng = sub_rng(self.config.seed, Stream::Lidar, sweep_index);
        let points = lidar.scan(&scene, map_from_lidar, &mut rng);
        let mut points_per_actor = vec![0u32; self.specs.len()];
        for p in &points {
            if let Owner::Actor(id) = p.owner {
                points_per_actor[id as usize] += 1;
            }
        }
        let cloud = to_point_cloud(&points, self.header(r, LIDAR_FRAME));
        SweepRecord {
            stamp_ns: self.stamp_ns(r),
            points,
            cloud,
            points_per_actor,
        }
    }

    fn camera(&self, r: u64) -> Result<(CameraInfo, CompressedImage), SimError> {
        let cam = &self.config.camera;
        let tick = self.warmup_ticks + r;
        let frames = self.history.at(tick).expect("simulated ahead");
        let ego = frames[0];
        let scene = Scene::build(
            &self.world,
            frames,
            &self.specs,
            Some(0),
            Vector2::new(ego.x_m, ego.y_m),
            cam.far_m,
            0.0,
        );
        let map_from_camera = self.pose_on_ground(&ego) * cam.base_from_camera();
        let header = self.header(r, CAMERA_FRAME);
        Ok((
            cam.camera_info(header.clone()),
            cam.capture(&scene, &map_from_camera, header)?,
        ))
    }

    fn labels(&self, r: u64, sweep: &SweepRecord, cfg: &LabelConfig) -> Option<GroundTruthActors> {
        cfg.labels(&LabelInput {
            world: &self.world,
            history: &self.history,
            specs: &self.specs,
            ego: 0,
            tick: self.warmup_ticks + r,
            ticks_per_s: TICKS_PER_S as f64,
            stamp_ns: self.stamp_ns(r),
            lidar_points: &sweep.points_per_actor,
        })
    }

    /// Advances one tick; `None` once the recording is complete. The message iterator and
    /// [`super::TrainingSamples`] are both built on this.
    pub fn tick(&mut self) -> Option<Result<Tick, SimError>> {
        let r = self.next_tick;
        if r > self.duration_ticks() {
            return None;
        }
        self.next_tick += 1;
        let lookahead_ticks =
            ((self.config.labels.lookahead_s() + 0.2) * TICKS_PER_S as f64).ceil() as u64;
        self.simulate_to(self.warmup_ticks + r + lookahead_ticks);
        let keep_ticks = ((self.config.labels.lookbehind_s() + 2.0) * TICKS_PER_S as f64) as u64;
        self.history
            .forget_before((self.warmup_ticks + r).saturating_sub(keep_ticks));
        let sweep_ticks = self.sweep_ticks();
        let mut out = Tick {
            log_time_ns: self.stamp_ns(r),
            ..Default::default()
        };
        if r == 0 {
            let base_from_camera = self.config.camera.base_from_camera();
            out.tf_static = Some(TFMessage {
                transforms: vec![
                    self.transform(0, BASE_FRAME, LIDAR_FRAME, &self.base_from_lidar()),
                    self.transform(0, BASE_FRAME, CAMERA_FRAME, &base_from_camera),
                ],
            });
        }
        let map_ticks = ((self.config.map.period_s * TICKS_PER_S as f64).round() as u64).max(1);
        if r.is_multiple_of(map_ticks) {
            let ego = self.history.at(self.warmup_ticks + r).expect("simulated")[0];
            let header = self.header(r, MAP_FRAME);
            out.map = Some(self.config.map.local_map(
                &self.world,
                Vector2::new(ego.x_m, ego.y_m),
                header,
            ));
        }
        if r.is_multiple_of(sweep_ticks * self.config.camera_every_sweeps as u64)
            && self.render_camera
        {
            out.camera = match self.camera(r) {
                Ok(c) => Some(c),
                Err(e) => return Some(Err(e)),
            };
        }
        let tf_ticks = (TICKS_PER_S as f64 / self.config.tf_hz).round() as u64;
        if r.is_multiple_of(tf_ticks) {
            let truth = self
                .true_map_from_base(self.stamp_ns(r))
                .expect("simulated");
            let estimate = self.localization.estimate(&truth, 1.0 / self.config.tf_hz);
            out.tf = Some(TFMessage {
                transforms: vec![self.transform(r, MAP_FRAME, BASE_FRAME, &estimate)],
            });
        }
        if r >= sweep_ticks && r.is_multiple_of(sweep_ticks) {
            let start = r - sweep_ticks;
            let sweep = self.sweep(start);
            if (start / sweep_ticks).is_multiple_of(self.config.label_every_sweeps as u64) {
                out.labels = self.labels(start, &sweep, &self.config.labels);
                if let Some(labels) = &out.labels {
                    let frames = self
                        .history
                        .at(self.warmup_ticks + start)
                        .expect("simulated");
                    let labelled: Vec<u32> = labels.actors.iter().map(|a| a.track_id).collect();
                    out.blocked = blocked(&lane_occupants(frames, &self.specs))
                        .into_iter()
                        .filter(|id| labelled.contains(id))
                        .collect();
                }
            }
            out.sweep = Some(sweep);
        }
        Some(Ok(out))
    }
}

impl Iterator for Simulator {
    type Item = Result<StampedMessage, SimError>;

    /// The next message, in log-time order (within a tick: `/tf_static`, `/map`, camera info
    /// and image, `/tf`, LiDAR, ground truth). A sweep is logged when it completes, 50 ms after
    /// its stamp; everything else at its stamp.
    fn next(&mut self) -> Option<Self::Item> {
        while self.pending.is_empty() {
            let out = match self.tick()? {
                Ok(out) => out,
                Err(e) => return Some(Err(e)),
            };
            let t = out.log_time_ns;
            let mut push = |topic: &'static str, message: SimMessage| {
                self.pending.push_back(StampedMessage {
                    topic,
                    log_time_ns: t,
                    message,
                })
            };
            if let Some(m) = out.tf_static {
                push(topics::TF_STATIC, SimMessage::Tf(m));
            }
            if let Some(m) = out.map {
                push(topics::MAP, SimMessage::Map(m));
            }
            if let Some((info, image)) = out.camera {
                push(topics::CAMERA_INFO, SimMessage::CameraInfo(info));
                push(topics::CAMERA_IMAGE, SimMessage::Image(image));
            }
            if let Some(m) = out.tf {
                push(topics::TF, SimMessage::Tf(m));
            }
            if let Some(s) = out.sweep {
                push(topics::LIDAR, SimMessage::PointCloud(s.cloud));
            }
            if let Some(m) = out.labels {
                push(topics::GROUND_TRUTH, SimMessage::GroundTruth(m));
            }
        }
        self.pending.pop_front().map(Ok)
    }
}
