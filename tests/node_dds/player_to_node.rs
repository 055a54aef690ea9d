//! `itx replay --publish` into `itx node`, both over DDS: every sweep of the bundled bag is
//! processed, and the debug topics carry the sweeps' stamps.

use std::time::Duration;

use interaction_transformer::bag::BagReader;
use interaction_transformer::node::topics::reliable_qos;
use interaction_transformer::player::{play_bag, PlayOptions};
use interaction_transformer::ros::msgs::autoware_internal_debug_msgs::Float64Stamped;
use interaction_transformer::ros::msgs::diagnostic_msgs::DiagnosticArray;
use interaction_transformer::ros::msgs::rosgraph_msgs::Clock;
use interaction_transformer::ros::msgs::sensor_msgs::PointCloud2;

use crate::fixtures::{diagnostic_value, Probe, RunningNode, SIM_REMAPS};
use crate::netns::netns_test;

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

netns_test!(bag_played_onto_dds_is_processed_sweep_by_sweep, domain 41, {
    let bag = crate::support::synthetic_bag().to_str().unwrap().to_owned();
    let sweep_stamps: Vec<_> = BagReader::open(&bag)
        .unwrap()
        .messages(Some(&["/lidar/points"]))
        .map(|m| m.unwrap().decode::<PointCloud2>().unwrap().header.stamp)
        .collect();
    assert_eq!(sweep_stamps.len(), 20);

    let node = RunningNode::start(&SIM_REMAPS);
    let mut probe = Probe::new("probe");
    let debug = "/perception/interaction_transformer/debug";
    let processing = probe.subscribe::<Float64Stamped>(
        &format!("{debug}/processing_time_ms"),
        reliable_qos(50),
    );
    let latency =
        probe.subscribe::<Float64Stamped>(&format!("{debug}/pipeline_latency_ms"), reliable_qos(50));
    let diagnostics = probe.subscribe::<DiagnosticArray>("/diagnostics", reliable_qos(10));
    let clock = probe.subscribe::<Clock>(
        "/clock",
        ros2_client::QosProfile::subscription_default().reliability_best_effort(),
    );

    // Quarter speed (sweeps 200 ms apart), so a 2-core test machine running the other DDS
    // tests' models beside this one processes each sweep before the next arrives (at half
    // speed one was superseded under such load); at full speed a slow frame makes the next
    // sweep supersede the one waiting (the faults test covers that).
    let options = PlayOptions {
        rate: 0.25,
        clock: true,
        delay_s: 2.0,
        ..Default::default()
    };
    let summary = play_bag(bag.as_ref(), &options, || false).unwrap();
    assert_eq!(summary.messages_published, 93);
    assert_eq!((summary.messages_skipped, summary.passes), (0, 1));

    let processed = processing.wait_for(Duration::from_secs(5), |v| v.len() >= 20);
    let latencies = latency.wait_for(Duration::from_secs(5), |v| v.len() >= 20);
    let reports = diagnostics.wait_for(Duration::from_secs(3), |r| {
        diagnostic_value(r, "frames_published") == Some(20)
    });
    let counters = node.stop();

    let f = counters.frontend;
    assert_eq!(f.sweeps_received, 20, "{counters:?}");
    assert_eq!(f.frames_built, 20, "{counters:?}");
    assert_eq!(counters.frames_published, 20, "{counters:?}");
    assert_eq!(counters.sweeps_superseded, 0, "{counters:?}");
    assert_eq!(f.frames_without_map, 0, "the latched map was used: {counters:?}");
    assert_eq!(f.malformed_messages + f.point_cloud_errors + f.sweeps_without_transform, 0);
    assert_eq!(counters.undecodable_samples, 0);
    let stamps: Vec<_> = processed.iter().map(|m| m.stamp).collect();
    assert_eq!(stamps, sweep_stamps, "one debug message per sweep, stamped with the sweep");
    assert!(processed.iter().all(|m| m.data > 0.0 && m.data < 10_000.0));
    assert_eq!(diagnostic_value(&reports, "sweeps_received"), Some(20));
    assert_eq!(diagnostic_value(&reports, "frames_published"), Some(20));
    let clocks = clock.snapshot();
    assert!(clocks.len() >= 20, "{} /clock messages", clocks.len());
    let bag_range = BagReader::open(&bag).unwrap().time_range_ns().unwrap();
    assert!(clocks
        .iter()
        .all(|c| c.clock.as_nanos() >= bag_range.0 && c.clock.as_nanos() <= bag_range.1 + 100_000_000));
    assert!(clocks.windows(2).all(|w| w[0].clock <= w[1].clock));

    let mut ms: Vec<f64> = latencies.iter().map(|m| m.data).collect();
    ms.sort_by(f64::total_cmp);
    let mut proc_ms: Vec<f64> = processed.iter().map(|m| m.data).collect();
    proc_ms.sort_by(f64::total_cmp);
    println!(
        "pipeline latency (publisher write → debug publish) at 0.5x: p50 {:.2} ms, p99 {:.2} ms; \
         processing p50 {:.2} ms, p99 {:.2} ms ({} sweeps)",
        percentile(&ms, 0.5),
        percentile(&ms, 0.99),
        percentile(&proc_ms, 0.5),
        percentile(&proc_ms, 0.99),
        ms.len()
    );
});
