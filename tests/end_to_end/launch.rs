//! `launch/interaction_transformer.launch.xml` starts the node as `ros2 launch` would: its
//! command line parses as the node's, every remapping names one of the node's topics, the
//! files it names exist, and the process is respawned.

use std::collections::BTreeMap;

use interaction_transformer::node::topics;
use interaction_transformer::ros::args::NodeArgs;

use crate::support::repo_root;

#[test]
fn the_launch_file_starts_the_node_with_remaps_of_its_own_topics() {
    let text =
        std::fs::read_to_string(repo_root().join("launch/interaction_transformer.launch.xml"))
            .unwrap();
    let xml = roxmltree::Document::parse(&text).expect("well-formed XML");
    let launch = xml.root_element();
    assert_eq!(launch.tag_name().name(), "launch");
    let defaults: BTreeMap<&str, &str> = launch
        .children()
        .filter(|n| n.has_tag_name("arg"))
        .map(|n| {
            (
                n.attribute("name").unwrap(),
                n.attribute("default").unwrap(),
            )
        })
        .collect();
    let executable = launch
        .children()
        .find(|n| n.has_tag_name("executable"))
        .expect("an executable");
    assert_eq!(executable.attribute("respawn"), Some("true"));
    let mut command = executable.attribute("cmd").unwrap().to_owned();
    for (name, value) in &defaults {
        command = command.replace(&format!("$(var {name})"), value);
    }
    assert!(
        !command.contains("$("),
        "every substitution is an argument: {command}"
    );
    let words: Vec<&str> = command.split_whitespace().collect();
    assert_eq!(&words[..2], ["itx", "node"]);
    let args = NodeArgs::parse(&words[2..]).expect("the node's ROS arguments");
    assert_eq!(args.namespace, defaults["namespace"]);
    let (_, front_image, front_info) = topics::camera_topics("camera_front");
    let own = [
        topics::POINTCLOUD,
        topics::MAP,
        topics::ACTORS,
        topics::OBJECTS,
        topics::MARKERS,
        topics::PROCESSING_TIME,
        topics::PIPELINE_LATENCY,
        &front_image,
        &front_info,
    ];
    assert!(!args.remaps.is_empty());
    for (from, to) in &args.remaps {
        assert!(
            own.contains(&from.as_str()),
            "{from} is not a topic of the node"
        );
        assert!(to.starts_with('/'), "{to} is absolute");
        assert_eq!(args.resolve(from).unwrap(), *to);
    }
    for file in [defaults["params_file"], defaults["weights"]] {
        assert!(repo_root().join(file).is_file(), "{file} exists");
    }
}
