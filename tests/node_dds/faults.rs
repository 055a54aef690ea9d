//! Bad input over DDS: the node keeps publishing, and its counters say what happened.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use interaction_transformer::bag::BagReader;

use interaction_transformer::node::topics::{latched_qos, reliable_qos};
use interaction_transformer::ros::msgs::autoware_internal_debug_msgs::Float64Stamped;
use interaction_transformer::ros::msgs::builtin_interfaces::Time;
use interaction_transformer::ros::msgs::diagnostic_msgs::DiagnosticArray;
use interaction_transformer::ros::msgs::grid_map_msgs::GridMap;
use interaction_transformer::ros::msgs::nav_msgs::{MapMetaData, OccupancyGrid};
use interaction_transformer::ros::msgs::sensor_msgs::{Image, PointCloud2};
use interaction_transformer::ros::msgs::std_msgs::Header;
use interaction_transformer::ros::msgs::tf2_msgs::TFMessage;
use interaction_transformer::ros::msgs::RosMessage;

use interaction_transformer::frontend::BevFrame;
use interaction_transformer::node::NodeError;
use interaction_transformer::pipeline::{
    ActorPredictor, CameraSnapshot, ModelAnswer, PredictError,
};
use interaction_transformer::ros::msgs::interaction_transformer_msgs::PredictedActors;

use crate::fixtures::{
    base_from_lidar, cloud, diagnostic_value, header, map_from_base, tf, Probe, RunningNode,
};
use crate::netns::netns_test;

const T0_NS: i64 = 1_700_000_000_000_000_000;
const MS: i64 = 1_000_000;
const NODE: &str = "/interaction_transformer";

netns_test!(faults_are_counted_and_the_node_keeps_publishing, domain 42, {
    let node = RunningNode::start(&["-p", "node.cameras:=[front]", "-p", "node.diagnostics_period_s:=0.2"]);
    let mut probe = Probe::new("fault_probe");
    let processed =
        probe.subscribe::<Float64Stamped>(&format!("{NODE}/debug/processing_time_ms"), reliable_qos(100));
    let diagnostics = probe.subscribe::<DiagnosticArray>("/diagnostics", reliable_qos(10));
    let tf_static = probe.publisher::<TFMessage>("/tf_static", latched_qos(1));
    let tf_pub = probe.publisher::<TFMessage>("/tf", reliable_qos(100));
    let sweeps = probe.publisher::<PointCloud2>(&format!("{NODE}/input/pointcloud"), reliable_qos(5));
    let not_a_cloud = probe.publisher_as::<Header>(
        &format!("{NODE}/input/pointcloud"),
        PointCloud2::TYPE_NAME,
        reliable_qos(5),
    );
    let images = probe.publisher::<Image>(&format!("{NODE}/input/camera/front/image"), reliable_qos(5));
    // Discovery is done both ways once the node's reports arrive.
    assert!(!diagnostics.wait_for(Duration::from_secs(10), |r| !r.is_empty()).is_empty());
    std::thread::sleep(Duration::from_millis(300));

    tf_static.publish(tf("base_link", "lidar", T0_NS, &base_from_lidar())).unwrap();
    let send_tf = |from_ns: i64, to_ns: i64| {
        for t in (from_ns..=to_ns).step_by(50 * MS as usize) {
            tf_pub.publish(tf("map", "base_link", t, &map_from_base(t))).unwrap();
        }
    };
    send_tf(T0_NS, T0_NS + 3_000 * MS);
    let step = || std::thread::sleep(Duration::from_millis(250));
    step();

    // 1. A good sweep, no map ever sent: processed with zero map channels.
    sweeps.publish(cloud(T0_NS + 100 * MS, "lidar", 1000)).unwrap();
    step();
    // 2. Malformed: the data is shorter than width × point_step.
    let mut short = cloud(T0_NS + 150 * MS, "lidar", 1000);
    short.data.truncate(100);
    sweeps.publish(short).unwrap();
    step();
    // 3. Not a PointCloud2 at all on the point-cloud topic.
    not_a_cloud.publish(header(0, "garbage")).unwrap();
    step();
    // 4. A frame TF has never heard of.
    sweeps.publish(cloud(T0_NS + 200 * MS, "no_such_frame", 1000)).unwrap();
    step();
    // 5. An image whose data is smaller than step × height.
    images
        .publish(Image {
            header: header(T0_NS + 200 * MS, "front_optical"),
            height: 480,
            width: 640,
            encoding: "rgb8".into(),
            is_bigendian: 0,
            step: 640 * 3,
            data: vec![0; 1000],
        })
        .unwrap();
    step();
    // 6. Time jumps 60 s back (a restarted simulator); sweeps at the new times work again.
    let back_ns = T0_NS - 60_000 * MS;
    send_tf(back_ns, back_ns + 1_000 * MS);
    step();
    sweeps.publish(cloud(back_ns + 300 * MS, "lidar", 1000)).unwrap();
    step();
    // 7. A burst far faster than processing: the newest sweep wins. Sweeps of 5000 points
    // (80 kB) keep the burst within loopback's buffers: with 60 000 points (1 MB each, 25 MB
    // in all) best effort lost the burst's last sweep on a busy machine now and then.
    let burst: Vec<i64> = (0..25).map(|i| back_ns + 400 * MS + i * 20 * MS).collect();
    for &stamp_ns in &burst {
        sweeps.publish(cloud(stamp_ns, "lidar", 5_000)).unwrap();
    }
    let last = Time::from_nanos(*burst.last().unwrap());
    let published = processed.wait_for(Duration::from_secs(10), |p| p.iter().any(|m| m.stamp == last));
    let reports = diagnostics.wait_for(Duration::from_secs(3), |r| {
        diagnostic_value(r, "camera_errors") == Some(1)
            && diagnostic_value(r, "sweeps_received").is_some_and(|n| n >= 4)
    });
    let counters = node.stop();
    let f = counters.frontend;

    let stamps: Vec<_> = published.iter().map(|m| m.stamp).collect();
    assert_eq!(stamps[0], Time::from_nanos(T0_NS + 100 * MS), "{stamps:?}");
    assert_eq!(stamps[1], Time::from_nanos(back_ns + 300 * MS), "{stamps:?}");
    assert_eq!(*stamps.last().unwrap(), last, "the newest sweep of the burst was processed");
    assert_eq!(f.point_cloud_errors, 1, "{counters:?}");
    assert_eq!(counters.undecodable_samples, 1, "{counters:?}");
    assert_eq!(f.sweeps_without_transform, 1, "{counters:?}");
    assert_eq!(counters.camera_errors, 1, "{counters:?}");
    assert!(f.time_jumps_back >= 1, "{counters:?}");
    assert_eq!(f.frames_without_map, f.frames_built, "no map was ever sent: {counters:?}");
    assert!(counters.sweeps_superseded >= 1, "the burst outran the worker: {counters:?}");
    // Each sweep taken from DDS was processed or superseded; the best-effort keep-last reader
    // may itself drop some of the burst before the node takes them.
    let taken = f.sweeps_received + counters.sweeps_superseded;
    assert!(
        (5..=4 + burst.len() as u64).contains(&taken),
        "{taken} sweeps taken: {counters:?}"
    );
    assert_eq!(counters.frames_published, f.frames_built);
    assert_eq!(published.len() as u64, counters.frames_published);
    assert_eq!(diagnostic_value(&reports, "camera_errors"), Some(1));
    assert_eq!(diagnostic_value(&reports, "undecodable_samples"), Some(1));
});

netns_test!(a_silent_sweep_topic_is_named_in_the_diagnostics_until_sweeps_arrive, domain 49, {
    let node = RunningNode::start(&["-p", "node.diagnostics_period_s:=0.2"]);
    let mut probe = Probe::new("silence_probe");
    let diagnostics = probe.subscribe::<DiagnosticArray>("/diagnostics", reliable_qos(10));
    // Sweeps on a topic the node does not listen to (an unremapped driver).
    let elsewhere = probe.publisher::<PointCloud2>("/lidar/points", reliable_qos(5));
    let listened = probe.publisher::<PointCloud2>(&format!("{NODE}/input/pointcloud"), reliable_qos(5));
    let message = |reports: &[DiagnosticArray]| {
        reports
            .last()
            .and_then(|r| r.status.first())
            .map(|s| s.message.clone())
            .unwrap_or_default()
    };
    let silent = format!("no sweep for 5 s on {NODE}/input/pointcloud");
    for k in 0..30 {
        elsewhere.publish(cloud(T0_NS + k * 100 * MS, "lidar", 10)).unwrap();
        std::thread::sleep(Duration::from_millis(250));
    }
    let reports = diagnostics.wait_for(Duration::from_secs(5), |r| message(r).contains(&silent));
    assert!(message(&reports).contains(&silent), "{}", message(&reports));
    // Once sweeps arrive where the node listens, it says so no more.
    for k in 0..8 {
        listened.publish(cloud(T0_NS + k * 100 * MS, "lidar", 10)).unwrap();
        std::thread::sleep(Duration::from_millis(100));
    }
    let reports = diagnostics.wait_for(Duration::from_secs(5), |r| {
        !r.is_empty() && !message(r).contains("no sweep")
    });
    assert!(!message(&reports).contains("no sweep"), "{}", message(&reports));
    node.stop();
});

/// Answers two sweeps, then panics: a bug in a model.
struct PanicsOnThirdCall(u32);

impl ActorPredictor for PanicsOnThirdCall {
    fn predict(
        &mut self,
        _frame: &BevFrame<'_>,
        _cameras: &[CameraSnapshot<'_>],
    ) -> Result<ModelAnswer, PredictError> {
        self.0 += 1;
        assert!(self.0 < 3, "a bug in the model");
        Ok(ModelAnswer::default())
    }
}

netns_test!(a_panicking_model_stops_the_node_with_an_error_so_it_is_restarted, domain 50, {
    let node = RunningNode::start_with_predictor(&[], Some(Box::new(PanicsOnThirdCall(0))), None);
    let mut probe = Probe::new("panic_probe");
    let actors = probe.subscribe::<PredictedActors>(&format!("{NODE}/output/actors"), reliable_qos(10));
    let tf_static = probe.publisher::<TFMessage>("/tf_static", latched_qos(1));
    let tf_pub = probe.publisher::<TFMessage>("/tf", reliable_qos(100));
    let sweeps = probe.publisher::<PointCloud2>(&format!("{NODE}/input/pointcloud"), reliable_qos(5));
    std::thread::sleep(Duration::from_secs(2));
    tf_static.publish(tf("base_link", "lidar", T0_NS, &base_from_lidar())).unwrap();
    for k in 0..40 {
        let t = T0_NS + k * 50 * MS;
        tf_pub.publish(tf("map", "base_link", t, &map_from_base(t))).unwrap();
    }
    std::thread::sleep(Duration::from_millis(300));
    for k in 0..10 {
        if node.has_stopped() {
            break;
        }
        sweeps.publish(cloud(T0_NS + (10 + k) * 100 * MS, "lidar", 100)).unwrap();
        std::thread::sleep(Duration::from_millis(400));
    }
    assert_eq!(actors.snapshot().len(), 2, "two frames answered before the panic");
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    while !node.has_stopped() {
        assert!(std::time::Instant::now() < deadline, "the node kept running without a worker");
        std::thread::sleep(Duration::from_millis(100));
    }
    match node.finish() {
        Err(NodeError::WorkerPanicked(reason)) => assert!(reason.contains("a bug in the model"), "{reason}"),
        other => panic!("expected the worker's panic, got {other:?}"),
    }
});

/// Stalls `stall` on its first call, then answers at once; records whether each frame had
/// the map.
struct StallsOnFirstCall {
    stall: Duration,
    map_used: Arc<Mutex<Vec<bool>>>,
}

impl ActorPredictor for StallsOnFirstCall {
    fn predict(
        &mut self,
        frame: &BevFrame<'_>,
        _cameras: &[CameraSnapshot<'_>],
    ) -> Result<ModelAnswer, PredictError> {
        let mut calls = self.map_used.lock().unwrap();
        if calls.is_empty() {
            std::thread::sleep(self.stall);
        }
        calls.push(frame.map_used);
        Ok(ModelAnswer::default())
    }
}

netns_test!(a_camera_flood_while_the_model_stalls_keeps_static_tf_and_the_map, domain 55, {
    let map_used = Arc::new(Mutex::new(Vec::new()));
    let model = StallsOnFirstCall {
        stall: Duration::from_secs(5),
        map_used: Arc::clone(&map_used),
    };
    // A queue of 128 updates: room for the burst of 100 TF messages below (dropped first,
    // being unlatched), not for the flood of 200 images after it.
    let args = [
        "-p",
        "node.cameras:=[front]",
        "-p",
        "node.input_queue_depth:=128",
        "-r",
        "~/input/map:=/map",
    ];
    let node = RunningNode::start_with_predictor(&args, Some(Box::new(model)), None);
    let mut probe = Probe::new("flood_probe");
    let actors = probe.subscribe::<PredictedActors>(&format!("{NODE}/output/actors"), reliable_qos(10));
    let tf_static = probe.publisher::<TFMessage>("/tf_static", latched_qos(1));
    let map = probe.publisher::<GridMap>("/map", latched_qos(1));
    let tf_pub = probe.publisher::<TFMessage>("/tf", reliable_qos(100));
    let sweeps = probe.publisher::<PointCloud2>(&format!("{NODE}/input/pointcloud"), reliable_qos(5));
    let images = probe.publisher::<Image>(&format!("{NODE}/input/camera/front/image"), reliable_qos(50));
    std::thread::sleep(Duration::from_secs(2));
    for k in 0..100 {
        let t = T0_NS + k * 50 * MS;
        tf_pub.publish(tf("map", "base_link", t, &map_from_base(t))).unwrap();
    }
    std::thread::sleep(Duration::from_millis(300));
    // A sweep already in base_link (no static TF needed) starts the 5 s stall.
    sweeps.publish(cloud(T0_NS + 100 * MS, "base_link", 100)).unwrap();
    std::thread::sleep(Duration::from_millis(500));
    // While the worker is stalled: the latched inputs, then 200 images.
    tf_static.publish(tf("base_link", "lidar", T0_NS, &base_from_lidar())).unwrap();
    let bag = BagReader::open(crate::support::synthetic_bag().to_str().unwrap()).unwrap();
    let first_map = bag.messages(Some(&["/map"])).next().unwrap().unwrap();
    map.publish(first_map.decode().unwrap()).unwrap();
    std::thread::sleep(Duration::from_millis(100));
    for k in 0..200 {
        let image = Image {
            header: header(T0_NS + k * 20 * MS, "front_optical"),
            height: 48,
            width: 64,
            encoding: "rgb8".into(),
            is_bigendian: 0,
            step: 64 * 3,
            data: vec![0; 64 * 48 * 3],
        };
        images.publish(image).unwrap();
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_secs(4));
    // After the stall, sweeps in the LiDAR's frame need the static TF; the map is used.
    for k in 0..3 {
        sweeps.publish(cloud(T0_NS + (20 + k) * 100 * MS, "lidar", 100)).unwrap();
        std::thread::sleep(Duration::from_millis(400));
    }
    let answered = actors.wait_for(Duration::from_secs(10), |a| a.len() >= 4);
    let counters = node.stop();
    let calls = map_used.lock().unwrap().clone();
    assert_eq!(answered.len(), 4, "{calls:?} {counters:?}");
    assert_eq!(calls, [false, true, true, true], "{counters:?}");
    assert_eq!(counters.frontend.sweeps_without_transform, 0, "{counters:?}");
    assert!(counters.inputs_superseded >= 150, "the flood kept only newest images: {counters:?}");
    assert_eq!(counters.input_queue_overflows, 0, "superseded, never overflowed: {counters:?}");
});

netns_test!(a_sample_over_the_size_limit_is_dropped_before_it_is_reassembled, domain 56, {
    let node = RunningNode::start(&["-p", "node.max_sample_mib:=1", "-p", "node.diagnostics_period_s:=0.2"]);
    let mut probe = Probe::new("oversize_probe");
    let processed =
        probe.subscribe::<Float64Stamped>(&format!("{NODE}/debug/processing_time_ms"), reliable_qos(10));
    let diagnostics = probe.subscribe::<DiagnosticArray>("/diagnostics", reliable_qos(10));
    let sweeps = probe.publisher::<PointCloud2>(&format!("{NODE}/input/pointcloud"), reliable_qos(5));
    let tf_pub = probe.publisher::<TFMessage>("/tf", reliable_qos(100));
    assert!(!diagnostics.wait_for(Duration::from_secs(10), |r| !r.is_empty()).is_empty());
    std::thread::sleep(Duration::from_millis(300));
    for k in 0..10 {
        let t = T0_NS + k * 50 * MS;
        tf_pub.publish(tf("map", "base_link", t, &map_from_base(t))).unwrap();
    }
    std::thread::sleep(Duration::from_millis(300));
    // 2.4 MB, over the 1 MiB limit: its fragments are dropped on arrival.
    sweeps.publish(cloud(T0_NS, "base_link", 200_000)).unwrap();
    std::thread::sleep(Duration::from_secs(2));
    // 240 kB, under it: taken.
    sweeps.publish(cloud(T0_NS + 100 * MS, "base_link", 20_000)).unwrap();
    let published = processed.wait_for(Duration::from_secs(10), |p| !p.is_empty());
    let counters = node.stop();
    assert_eq!(published.len(), 1, "{counters:?}");
    assert_eq!(published[0].stamp, Time::from_nanos(T0_NS + 100 * MS));
    assert_eq!(counters.frontend.sweeps_received, 1, "{counters:?}");
});

/// This process's resident memory [MiB] (the node runs on a thread of it), after the allocator
/// has handed back what is free, so that the figure is the memory still in use.
fn resident_mib() -> f64 {
    // SAFETY: malloc_trim takes no pointers and may be called at any time.
    unsafe { libc::malloc_trim(0) };
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let kib: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmRSS in /proc/self/status");
    kib / 1024.0
}

netns_test!(maps_replaced_by_newer_ones_are_not_kept_in_memory, domain 59, {
    // RustDDS kept 64 samples of every topic whatever its keep-last depth (vendor/PATCHES.md):
    // the 47 maps of 4 MiB below stayed in memory, 190 MiB, behind a keep-last-1 subscription.
    const SIDE: u32 = 2048;
    let node = RunningNode::start(&[
        "-r",
        "~/input/map/road:=/map/road",
        "-p",
        "map.occupancy_grids:=true",
    ]);
    let mut probe = Probe::new("map_flood");
    let road = probe.publisher::<OccupancyGrid>("/map/road", latched_qos(1));
    let grid = |k: i64| OccupancyGrid {
        header: header(T0_NS + k * 100 * MS, "map"),
        info: MapMetaData {
            resolution: 0.5,
            width: SIDE,
            height: SIDE,
            ..MapMetaData::default()
        },
        data: vec![(k % 100) as i8; (SIDE * SIDE) as usize],
    };
    std::thread::sleep(Duration::from_secs(2));
    road.publish(grid(0)).unwrap();
    std::thread::sleep(Duration::from_secs(1));
    let before_mib = resident_mib();
    for k in 1..48 {
        road.publish(grid(k)).unwrap();
        std::thread::sleep(Duration::from_millis(50));
    }
    // The publisher keeps its samples until its history is cleaned, every 6 s.
    std::thread::sleep(Duration::from_secs(8));
    let grown_mib = resident_mib() - before_mib;
    let counters = node.stop();
    assert_eq!(counters.frontend.map_errors, 0, "{counters:?}");
    assert!(
        grown_mib < 64.0,
        "memory grew {grown_mib:.0} MiB while 47 maps of 4 MiB replaced each other"
    );
});

/// Sends `signal` to every thread of this process.
fn signal_every_thread(signal: i32) {
    for task in std::fs::read_dir("/proc/self/task").unwrap() {
        let tid: i32 = task.unwrap().file_name().to_str().unwrap().parse().unwrap();
        // SAFETY: tgkill takes no pointers; a thread that has exited since gets ESRCH.
        unsafe { libc::syscall(libc::SYS_tgkill, std::process::id() as i32, tid, signal) };
    }
}

netns_test!(a_signal_on_the_dds_threads_does_not_stop_them, domain 60, {
    // A handled signal interrupts the wait of whichever thread it lands on. RustDDS's event
    // loops ended on an interrupted wait (vendor/PATCHES.md): after a debugger, a profiler or
    // any handled signal touched them, the node received and sent nothing, and said nothing.
    let node = RunningNode::start(&["-p", "node.diagnostics_period_s:=0.2"]);
    let mut probe = Probe::new("signal_probe");
    let diagnostics = probe.subscribe::<DiagnosticArray>("/diagnostics", reliable_qos(10));
    assert!(!diagnostics.wait_for(Duration::from_secs(10), |r| !r.is_empty()).is_empty());
    let handled = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGUSR2, Arc::clone(&handled)).unwrap();
    for _ in 0..3 {
        signal_every_thread(signal_hook::consts::SIGUSR2);
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(handled.load(Ordering::SeqCst));
    let before = diagnostics.snapshot().len();
    let after = diagnostics.wait_for(Duration::from_secs(5), |r| r.len() >= before + 5);
    node.stop();
    assert!(
        after.len() >= before + 5,
        "{} reports in the 5 s after the signals",
        after.len() - before
    );
});
