//! `itx latency` against a running node fed by the player: it counts the frames the node
//! publishes and reports their latency percentiles and the node's sweep counters.

use interaction_transformer::latency::{measure, LatencyOptions};
use interaction_transformer::player::{play_bag, PlayOptions};

use crate::fixtures::{RunningNode, SIM_REMAPS};
use crate::netns::netns_test;

netns_test!(the_latency_probe_measures_every_frame_the_node_publishes, domain 54, {
    let node = RunningNode::start(&SIM_REMAPS);
    let bag = crate::support::synthetic_bag();
    let player = std::thread::spawn(move || {
        let options = PlayOptions {
            rate: 0.5,
            delay_s: 2.0,
            ..Default::default()
        };
        play_bag(bag, &options, || false).unwrap()
    });
    let options = LatencyOptions {
        // The synthetic bag's 20 sweeps at half speed last 4 s; measure past its end.
        duration_s: 6.0,
        first_frame_timeout_s: 20.0,
        every_s: Some(2.0),
        ..LatencyOptions::default()
    };
    let mut windows = Vec::new();
    let report = measure(&options, || false, |w| windows.push(w.clone())).unwrap();
    player.join().unwrap();
    let counters = node.stop();
    // Every sweep is published, or superseded by the next when the machine is too busy to
    // keep up (the node drops the older sweep, never the newer).
    assert_eq!(
        counters.frames_published + counters.sweeps_superseded,
        20,
        "{counters:?}"
    );
    assert!(counters.frames_published >= 18, "{counters:?}");
    // The probe may join a frame or two late, never invent one.
    assert!((18..=20).contains(&report.frames), "{report:?}");
    let latency = report.pipeline_latency.expect("latency percentiles");
    let processing = report.processing_time.expect("processing percentiles");
    assert!(latency.p50_ms > 0.0 && latency.p50_ms <= latency.p90_ms);
    assert!(latency.p90_ms <= latency.p99_ms, "{report:?}");
    assert!(processing.p50_ms <= latency.p99_ms, "{report:?}");
    // No model, so no actors; the counters come from `/diagnostics`.
    assert_eq!(report.actor_messages, 0);
    assert!(report.sweeps_processed.is_some(), "{report:?}");
    assert!(report.to_markdown().contains("`~/debug/pipeline_latency_ms`"));
    // Two whole 2 s windows; frames at ~5 Hz, so the outputs never stopped for a second.
    assert_eq!(windows.len(), 2, "{windows:?}");
    assert!(windows.iter().map(|w| w.frames).sum::<u64>() <= report.frames);
    let first_gap_ms = windows[0].max_frame_gap_ms.expect("frames in the first window");
    assert!((50.0..1000.0).contains(&first_gap_ms), "{windows:?}");
    assert!(report.max_frame_gap_ms.is_some_and(|g| g >= first_gap_ms));
});
