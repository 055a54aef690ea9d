//! One sweep's way from sensor messages to output messages, with no ROS transport in it: the
//! [`Frontend`] (TF, map, sweeps → BEV tensor), the cameras near the sweep in time, the model
//! behind [`ActorPredictor`], its boxes fitted to the sweep's returns ([`crate::box_fit`]),
//! the [`Tracker`] that gives its actors stable ids, and the
//! `~/output/*` messages built from their plain results ([`model_outputs`]). The ROS 2 node (DDS in and out) and the bag replay (bag in; bag,
//! metrics and pictures out) are two drivers of this one object: both hand every sweep to
//! [`Pipeline::on_sweep`], so what a recorded replay writes is what the node publishes.

mod cameras;
mod markers;
mod objects;
mod outputs;
mod predictor;

use thiserror::Error;

use crate::bev::voxelizer::InvalidConfig;
use crate::box_fit::{fit_boxes, BoxFitConfig, InvalidBoxFit};
use crate::config::PerceptionConfig;
use crate::frontend::{BevFrame, Frontend, FrontendError, MapSource};
use crate::map::OccupancyLayer;
use crate::model::ActorForecast;
use crate::ros::cdr::{self, CdrError};
use crate::ros::msgs::grid_map_msgs::GridMap;
use crate::ros::msgs::nav_msgs::OccupancyGrid;
use crate::ros::msgs::sensor_msgs::{CameraInfo, CompressedImage, Image, PointCloud2};
use crate::ros::msgs::tf2_msgs::TFMessage;
use crate::ros::msgs::RosMessage;
use crate::tracking::{InvalidTrackerConfig, TrackUpdate, Tracker, TrackerConfig};

pub use cameras::{CameraError, CameraMessage, CameraStore};
pub use markers::actor_markers;
pub use objects::{object_uuid, predicted_objects, tracked_objects, MAX_PATH_POSES};
pub use outputs::{
    model_outputs, ModelOutputs, ACTORS_TOPIC, MARKERS_TOPIC, NOMINAL_HEIGHT_M, OBJECTS_TOPIC,
    TRACKED_OBJECTS_TOPIC,
};
pub use predictor::{ActorPredictor, CameraSnapshot, ModelAnswer, PredictError};

/// A camera's topics after its name (`<name>/image`, …): raw images, compressed images and
/// calibration, as `image_transport` and `camera_info_manager` name them.
pub const CAMERA_IMAGE_SUFFIX: &str = "/image";
pub const CAMERA_COMPRESSED_SUFFIX: &str = "/image/compressed";
pub const CAMERA_INFO_SUFFIX: &str = "/camera_info";
const CAMERA_TOPIC_SUFFIXES: [&str; 3] = [
    CAMERA_IMAGE_SUFFIX,
    CAMERA_COMPRESSED_SUFFIX,
    CAMERA_INFO_SUFFIX,
];

/// What the pipeline is built from.
#[derive(Debug, Clone, PartialEq)]
pub struct PipelineConfig {
    /// The BEV input (the weights' own, see [`crate::inference::TrainedModel::config`]).
    pub perception: PerceptionConfig,
    /// Camera names, indexing [`Pipeline::on_camera`]; empty: LiDAR only. In a bag
    /// ([`Pipeline::on_cdr`]) a camera's name is its topics' prefix: `<name>/image`,
    /// `<name>/image/compressed` and `<name>/camera_info`.
    pub cameras: Vec<String>,
    /// A camera image goes to the model only if its stamp is this close to the sweep's [s].
    pub camera_tolerance_s: f64,
    /// Where the frames' map comes from (default: map messages).
    pub map: MapSource,
    /// How the detected boxes are fitted to the returns.
    pub box_fit: BoxFitConfig,
    /// How predicted actors are joined into tracks across frames.
    pub tracker: TrackerConfig,
}

/// A bag message the pipeline could not use.
#[derive(Debug, Error)]
pub enum InputError {
    #[error(transparent)]
    FrontEnd(#[from] FrontendError),
    #[error(transparent)]
    Camera(#[from] CameraError),
    #[error("camera message on {topic}: {source}")]
    CameraCdr { topic: String, source: CdrError },
}

/// A pipeline setting out of range.
#[derive(Debug, Error)]
pub enum PipelineConfigError {
    #[error(transparent)]
    FrontEnd(#[from] InvalidConfig),
    #[error(transparent)]
    BoxFit(#[from] InvalidBoxFit),
    #[error(transparent)]
    Tracker(#[from] InvalidTrackerConfig),
}

impl PipelineConfig {
    /// LiDAR and map only.
    pub fn lidar_only(perception: PerceptionConfig) -> Self {
        Self {
            perception,
            cameras: Vec::new(),
            camera_tolerance_s: 0.05,
            map: MapSource::Messages,
            box_fit: BoxFitConfig::default(),
            tracker: TrackerConfig::default(),
        }
    }
}

/// The model's answer to one sweep.
#[derive(Debug, Clone)]
pub struct Prediction {
    /// As the network gave them, for metrics and pictures.
    pub forecasts: Vec<ActorForecast>,
    /// The tracks after this frame, and which track each forecast joined.
    pub tracks: TrackUpdate,
    /// As they are published.
    pub messages: ModelOutputs,
    /// Cameras the detector fused; 0: LiDAR (and map) only.
    pub cameras_fused: usize,
}

/// What one sweep produced.
#[derive(Debug)]
pub struct SweepOutputs<'a> {
    /// The model input the sweep built (in the sweep's `base_link`).
    pub frame: BevFrame<'a>,
    /// The model's answer: `None` without a model or when none was asked for.
    pub prediction: Option<Result<Prediction, PredictError>>,
}

/// The state of one drive: front end, cameras and model.
pub struct Pipeline {
    frontend: Frontend,
    /// Cameras, model and output frame: what answers a built frame.
    answer: Answer,
}

/// What turns a BEV frame into the model's answer; apart from the front end, so it can run
/// while the frame still borrows it.
struct Answer {
    cameras: CameraStore,
    predictor: Option<Box<dyn ActorPredictor>>,
    camera_tolerance_ns: i64,
    /// `sweeps.base_frame`: the outputs' frame.
    base_frame: String,
    box_fit: BoxFitConfig,
    tracker: Tracker,
}

impl Answer {
    fn to<'a>(&mut self, frame: BevFrame<'a>, predict: bool) -> SweepOutputs<'a> {
        let prediction = match self.predictor.as_mut() {
            Some(predictor) if predict => {
                let cameras = self.cameras.near(frame.stamp_ns, self.camera_tolerance_ns);
                Some(predictor.predict(&frame, &cameras).map(|answer| {
                    let ModelAnswer {
                        mut forecasts,
                        cameras_fused,
                    } = answer;
                    fit_boxes(
                        &self.box_fit,
                        frame.returns,
                        frame.sensor_xy_m,
                        &mut forecasts,
                    );
                    let tracks =
                        self.tracker
                            .update(frame.stamp_ns, &frame.fixed_from_base, &forecasts);
                    Prediction {
                        messages: model_outputs(
                            frame.stamp_ns,
                            &self.base_frame,
                            &forecasts,
                            &tracks,
                        ),
                        forecasts,
                        tracks,
                        cameras_fused,
                    }
                }))
            }
            _ => None,
        };
        SweepOutputs { frame, prediction }
    }
}

impl Pipeline {
    pub fn new(
        config: PipelineConfig,
        predictor: Option<Box<dyn ActorPredictor>>,
    ) -> Result<Self, PipelineConfigError> {
        config.box_fit.validate()?;
        let answer = Answer {
            cameras: CameraStore::new(&config.cameras),
            predictor,
            camera_tolerance_ns: (config.camera_tolerance_s * 1e9) as i64,
            base_frame: config.perception.sweeps.base_frame.clone(),
            box_fit: config.box_fit,
            tracker: Tracker::new(config.tracker)?,
        };
        Ok(Self {
            frontend: Frontend::new(config.perception)?.with_map_source(config.map),
            answer,
        })
    }

    pub fn frontend(&self) -> &Frontend {
        &self.frontend
    }

    /// Starts a new drive (the next bag): a fresh front end, cameras and tracks, the same model.
    pub fn restart(&mut self) -> Result<(), InvalidConfig> {
        self.frontend = Frontend::new(self.frontend.config().clone())?
            .with_map_source(self.frontend.map_source().clone());
        self.answer.cameras.clear();
        self.answer.tracker.clear();
        Ok(())
    }

    pub fn has_model(&self) -> bool {
        self.answer.predictor.is_some()
    }

    /// A `/tf` (`is_static` false) or `/tf_static` message; returns the transforms stored.
    pub fn on_tf(&mut self, msg: &TFMessage, is_static: bool) -> Result<usize, FrontendError> {
        self.frontend.on_tf(msg, is_static)
    }

    /// A new map; replaces the previous one.
    pub fn on_grid_map(&mut self, msg: &GridMap) -> Result<(), FrontendError> {
        self.frontend.on_grid_map(msg)
    }

    /// A `nav_msgs/OccupancyGrid` of one map layer ([`Frontend::on_occupancy_grid`]).
    pub fn on_occupancy_grid(
        &mut self,
        layer: OccupancyLayer,
        msg: OccupancyGrid,
    ) -> Result<(), FrontendError> {
        self.frontend.on_occupancy_grid(layer, msg)
    }

    /// An image or calibration of camera `index` (its place in [`PipelineConfig::cameras`]).
    /// An image is placed by TF (`sweeps.base_frame` → its `frame_id` at its stamp) as it
    /// arrives; one TF cannot place yet is kept but not fused.
    pub fn on_camera(&mut self, index: usize, message: CameraMessage) -> Result<(), CameraError> {
        let (tf, base_frame) = (self.frontend.tf(), &self.answer.base_frame);
        self.answer.cameras.on_message(index, message, |image| {
            tf.lookup(&image.frame_id, base_frame, image.stamp_ns).ok()
        })
    }

    /// A LiDAR sweep: its BEV frame, and with `predict` (and a model) the frame's outputs,
    /// stamped with the sweep's stamp in `sweeps.base_frame`.
    pub fn on_sweep(
        &mut self,
        msg: &PointCloud2,
        predict: bool,
    ) -> Result<SweepOutputs<'_>, FrontendError> {
        let frame = self.frontend.on_point_cloud(msg)?;
        Ok(self.answer.to(frame, predict))
    }

    /// A CDR-encoded message routed by its ROS type, as a bag holds it: TF and maps update the
    /// state, a configured camera's image or calibration is kept ([`Self::on_camera`]), a point
    /// cloud is a sweep ([`Self::on_sweep`], with `predict`), other types are ignored
    /// (`Ok(None)`). `/tf_static` is recognised by its topic name.
    pub fn on_cdr(
        &mut self,
        topic: &str,
        type_name: &str,
        data: &[u8],
        predict: bool,
    ) -> Result<Option<SweepOutputs<'_>>, InputError> {
        if let Some(index) = self.camera_of_topic(topic) {
            let decode_error = |source| InputError::CameraCdr {
                topic: topic.to_owned(),
                source,
            };
            let message = match type_name {
                Image::TYPE_NAME => CameraMessage::Image(cdr::decode(data).map_err(decode_error)?),
                CompressedImage::TYPE_NAME => {
                    CameraMessage::Compressed(cdr::decode(data).map_err(decode_error)?)
                }
                CameraInfo::TYPE_NAME => {
                    CameraMessage::Info(Box::new(cdr::decode(data).map_err(decode_error)?))
                }
                _ => return Ok(None),
            };
            self.on_camera(index, message)?;
            return Ok(None);
        }
        let frame = self.frontend.on_cdr(topic, type_name, data)?;
        Ok(frame.map(|frame| self.answer.to(frame, predict)))
    }

    /// The configured camera whose bag topics `topic` is one of.
    fn camera_of_topic(&self, topic: &str) -> Option<usize> {
        self.answer.cameras.names().position(|name| {
            topic
                .strip_prefix(name)
                .is_some_and(|rest| CAMERA_TOPIC_SUFFIXES.contains(&rest))
        })
    }
}
