//! ROS 2 parameter files and the `--ros-args` command line. The input is a parameter file, then
//! (after a NUL) NUL-separated arguments after `--ros-args --params-file FILE`: the parameter
//! files in `params/` seed it unchanged. The file is read as the node reads it (`/**` and its
//! own section, the perception and tracker sections typed and validated, every `-p` override
//! applied), and the topic names the node subscribes are resolved under the parsed remappings.
#![no_main]

use interaction_transformer::config::{PerceptionConfig, RosParams};
use interaction_transformer::node::topics;
use interaction_transformer::ros::args::NodeArgs;
use interaction_transformer::tracking::TrackerConfig;
use interaction_transformer_fuzz::{scratch::Scratch, split};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (file, args) = split::first_and_rest(data);
    let scratch = Scratch::new();
    let path = scratch.write("params.yaml", file);
    let mut argv = vec![
        "--ros-args".to_owned(),
        "--params-file".to_owned(),
        path.display().to_string(),
    ];
    if !args.is_empty() {
        argv.extend(split::nul_separated(args).map(|a| String::from_utf8_lossy(a).into_owned()));
    }
    let Ok(node_args) = NodeArgs::parse(&argv) else {
        return;
    };
    let _ = node_args.fully_qualified_name();
    for name in [
        topics::POINTCLOUD,
        topics::TF,
        topics::TF_STATIC,
        topics::MAP,
    ] {
        let _ = node_args.resolve(name);
    }
    let Ok(mut params) = RosParams::from_file(&path, &node_args.node_name) else {
        return;
    };
    for assignment in &node_args.param_overrides {
        let _ = params.set_override(assignment);
    }
    let _ = PerceptionConfig::from_params(&params);
    if let Ok(tracker) = params.section::<TrackerConfig>("tracker") {
        let _ = tracker.validate();
    }
});
