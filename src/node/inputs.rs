//! The node's subscriptions (see [`super::topics`] for names and QoS), merged into one stream of
//! [`Input`]s for the DDS task.

use futures::stream::{self, BoxStream, StreamExt};
use ros2_client::{MessageInfo, Node, QosProfile, Subscription};

use super::params::{CameraTransport, NodeConfig};
use super::topics;
use super::worker::StateUpdate;
use crate::map::OccupancyLayer;
use crate::pipeline::CameraMessage;
use crate::ros::args::NodeArgs;
use crate::ros::dds::{create_subscription, DdsError};
use crate::ros::msgs::grid_map_msgs::GridMap;
use crate::ros::msgs::nav_msgs::OccupancyGrid;
use crate::ros::msgs::sensor_msgs::{CameraInfo, CompressedImage, Image, PointCloud2};
use crate::ros::msgs::tf2_msgs::TFMessage;
use crate::ros::msgs::RosMessage;

/// One received sample.
pub enum Input {
    Sweep(PointCloud2, MessageInfo),
    State(StateUpdate),
    /// A sample that did not deserialize as its topic's type.
    Undecodable {
        topic: String,
        error: String,
    },
}

struct CameraSubscriptions {
    raw: Option<(String, Subscription<Image>)>,
    compressed: Option<(String, Subscription<CompressedImage>)>,
    info: (String, Subscription<CameraInfo>),
}

/// The subscriptions of a running node.
pub struct Subscriptions {
    /// (resolved topic name, subscription)
    pointcloud: (String, Subscription<PointCloud2>),
    tf: (String, Subscription<TFMessage>),
    tf_static: (String, Subscription<TFMessage>),
    map: (String, Subscription<GridMap>),
    /// The road and lane `OccupancyGrid`s, when `map.occupancy_grids` asks for them.
    grids: Option<[(String, Subscription<OccupancyGrid>); 2]>,
    cameras: Vec<CameraSubscriptions>,
}

fn subscribe<T: RosMessage + 'static>(
    node: &mut Node,
    args: &NodeArgs,
    name: &str,
    qos: QosProfile,
) -> Result<(String, Subscription<T>), DdsError> {
    let fqn = args
        .resolve(name)
        .map_err(|e| DdsError::create(format!("subscription `{name}`"), e))?;
    let subscription = create_subscription(node, &fqn, qos)?;
    Ok((fqn, subscription))
}

/// `(name, subscription)` as a stream of inputs, each sample mapped by `wrap`.
fn each<'a, T: RosMessage + Send + Sync + 'static>(
    (topic, subscription): &'a (String, Subscription<T>),
    wrap: impl Fn(T, MessageInfo) -> Input + Send + 'a,
) -> BoxStream<'a, Input> {
    subscription
        .async_stream()
        .map(move |sample| match sample {
            Ok((msg, info)) => wrap(msg, info),
            Err(e) => Input::Undecodable {
                topic: topic.clone(),
                error: format!("{e:?}"),
            },
        })
        .boxed()
}

impl Subscriptions {
    pub fn create(
        node: &mut Node,
        args: &NodeArgs,
        config: &NodeConfig,
        occupancy_grids: bool,
    ) -> Result<Self, DdsError> {
        let mut cameras = vec![];
        for name in &config.cameras {
            let (raw_topic, compressed_topic, info_topic) = topics::camera_topics(name);
            let (raw, compressed) = match config.camera_transport {
                CameraTransport::Raw => (
                    Some(subscribe(node, args, &raw_topic, topics::sensor_qos())?),
                    None,
                ),
                CameraTransport::Compressed => (
                    None,
                    Some(subscribe(
                        node,
                        args,
                        &compressed_topic,
                        topics::sensor_qos(),
                    )?),
                ),
            };
            cameras.push(CameraSubscriptions {
                raw,
                compressed,
                info: subscribe(node, args, &info_topic, topics::sensor_qos())?,
            });
        }
        Ok(Self {
            pointcloud: subscribe(node, args, topics::POINTCLOUD, topics::sensor_qos())?,
            tf: subscribe(node, args, topics::TF, topics::reliable_qos(100))?,
            tf_static: subscribe(node, args, topics::TF_STATIC, topics::latched_qos(100))?,
            map: subscribe(node, args, topics::MAP, topics::latched_qos(1))?,
            grids: if occupancy_grids {
                Some([
                    subscribe(node, args, topics::MAP_ROAD, topics::latched_qos(1))?,
                    subscribe(node, args, topics::MAP_LANE, topics::latched_qos(1))?,
                ])
            } else {
                None
            },
            cameras,
        })
    }

    /// The resolved input topics, for the start-up log.
    pub fn describe(&self) -> String {
        format!(
            "point clouds on {}, map on {}{}, TF on {} and {}, {} camera(s)",
            self.pointcloud.0,
            self.map.0,
            match &self.grids {
                Some([road, lane]) =>
                    format!(" (or road and lane grids on {} and {})", road.0, lane.0),
                None => String::new(),
            },
            self.tf.0,
            self.tf_static.0,
            self.cameras.len()
        )
    }

    /// Every subscription's samples, merged.
    pub fn stream(&self) -> BoxStream<'_, Input> {
        let state = |update: StateUpdate| Input::State(update);
        let mut streams = vec![
            each(&self.pointcloud, Input::Sweep),
            each(&self.tf, move |msg, _| {
                state(StateUpdate::Tf {
                    msg,
                    is_static: false,
                })
            }),
            each(&self.tf_static, move |msg, _| {
                state(StateUpdate::Tf {
                    msg,
                    is_static: true,
                })
            }),
            each(&self.map, move |msg, _| state(StateUpdate::Map(msg))),
        ];
        if let Some(grids) = &self.grids {
            for (grid, layer) in grids
                .iter()
                .zip([OccupancyLayer::Road, OccupancyLayer::Lane])
            {
                streams.push(each(grid, move |grid, _| {
                    state(StateUpdate::Occupancy { layer, grid })
                }));
            }
        }
        for (index, camera) in self.cameras.iter().enumerate() {
            let update = move |message| state(StateUpdate::Camera { index, message });
            if let Some(raw) = &camera.raw {
                streams.push(each(raw, move |m, _| update(CameraMessage::Image(m))));
            }
            if let Some(compressed) = &camera.compressed {
                streams.push(each(compressed, move |m, _| {
                    update(CameraMessage::Compressed(m))
                }));
            }
            streams.push(each(&camera.info, move |m, _| {
                update(CameraMessage::Info(Box::new(m)))
            }));
        }
        stream::select_all(streams).boxed()
    }
}
