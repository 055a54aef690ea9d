//! A running node measured from outside, as a user's subscriber sees it over DDS: the
//! percentiles of its `~/debug/pipeline_latency_ms` (sweep's source time → outputs published)
//! and `~/debug/processing_time_ms`, frames published per second, and the sweeps it superseded
//! (from `/diagnostics`). It subscribes to `~/output/actors` too, so the node runs its model
//! (inference is skipped while nobody listens). `scripts/latency.sh` runs it beside the node
//! and the bag player; `docs/performance.md` holds its numbers.

use std::time::{Duration, Instant};

use ros2_client::{NodeName, NodeOptions, Subscription};
use serde::Serialize;

use crate::bench::Percentiles;
use crate::node::topics::reliable_qos;
use crate::ros::dds::{context_from_env, create_subscription, DdsError};
use crate::ros::msgs::autoware_internal_debug_msgs::Float64Stamped;
use crate::ros::msgs::diagnostic_msgs::DiagnosticArray;
use crate::ros::msgs::interaction_transformer_msgs::PredictedActors;

/// What to measure, and for how long.
#[derive(Debug, Clone)]
pub struct LatencyOptions {
    /// The node's fully qualified name.
    pub node: String,
    /// Measure for this long after the first frame arrives [s].
    pub duration_s: f64,
    /// Give up when no frame arrives for this long [s].
    pub first_frame_timeout_s: f64,
    /// The SROS2 enclave to subscribe as when `ROS_SECURITY_ENABLE=true`.
    pub enclave: Option<String>,
    /// Also report each window of this length [s] (a long watch, e.g. a soak run).
    pub every_s: Option<f64>,
}

impl Default for LatencyOptions {
    fn default() -> Self {
        Self {
            node: "/perception/interaction_transformer".into(),
            duration_s: 30.0,
            first_frame_timeout_s: 60.0,
            enclave: None,
            every_s: None,
        }
    }
}

/// What the subscriber saw in the measuring window.
#[derive(Debug, Clone, Serialize)]
pub struct LatencyReport {
    pub duration_s: f64,
    /// Frames whose debug topics arrived.
    pub frames: u64,
    pub frames_per_s: f64,
    /// The longest wait between two frames' `~/debug/processing_time_ms` [ms]: how long
    /// the node's outputs stopped at worst.
    pub max_frame_gap_ms: Option<f64>,
    /// `~/output/actors` messages received.
    pub actor_messages: u64,
    pub pipeline_latency: Option<Percentiles>,
    pub processing_time: Option<Percentiles>,
    /// Sweeps the node's front end took in the window, from `/diagnostics`.
    pub sweeps_processed: Option<u64>,
    /// Sweeps replaced by a newer one before the worker got to them (newest wins), in the
    /// window, from `/diagnostics`; arrived = processed + superseded.
    pub sweeps_superseded: Option<u64>,
    /// Sweeps skipped for want of a transform in the window, from `/diagnostics`.
    pub sweeps_without_transform: Option<u64>,
}

/// One window's samples.
struct Tally {
    started: Instant,
    pipeline_ms: Vec<f64>,
    processing_ms: Vec<f64>,
    actor_messages: u64,
    max_gap: Option<Duration>,
    counters: Option<(Counters, Counters)>,
}

impl Tally {
    fn new(started: Instant) -> Self {
        Self {
            started,
            pipeline_ms: Vec::new(),
            processing_ms: Vec::new(),
            actor_messages: 0,
            max_gap: None,
            counters: None,
        }
    }

    fn counters(&mut self, now: Counters) {
        let first = self.counters.map_or(now, |(first, _)| first);
        self.counters = Some((first, now));
    }

    fn report(&self) -> LatencyReport {
        let duration_s = self.started.elapsed().as_secs_f64();
        let frames = self.pipeline_ms.len() as u64;
        let window = |f: fn(&Counters) -> u64| {
            self.counters
                .map(|(first, last)| f(&last).saturating_sub(f(&first)))
        };
        LatencyReport {
            duration_s,
            frames,
            frames_per_s: frames as f64 / duration_s.max(1e-9),
            max_frame_gap_ms: self.max_gap.map(|g| g.as_secs_f64() * 1e3),
            actor_messages: self.actor_messages,
            pipeline_latency: Percentiles::of_ms(self.pipeline_ms.clone()),
            processing_time: Percentiles::of_ms(self.processing_ms.clone()),
            sweeps_processed: window(|c| c.sweeps_received),
            sweeps_superseded: window(|c| c.sweeps_superseded),
            sweeps_without_transform: window(|c| c.sweeps_without_transform),
        }
    }
}

impl LatencyReport {
    /// The report as a Markdown table.
    pub fn to_markdown(&self) -> String {
        let row = |name: &str, p: Option<Percentiles>| match p {
            Some(p) => format!(
                "| {name} | {:.1} | {:.1} | {:.1} |\n",
                p.p50_ms, p.p90_ms, p.p99_ms
            ),
            None => format!("| {name} | – | – | – |\n"),
        };
        let count = |c: Option<u64>| c.map_or("–".into(), |c| c.to_string());
        format!(
            "| figure [ms] | p50 | p90 | p99 |\n| --- | ---: | ---: | ---: |\n{}{}\n\
             {} frames in {:.1} s: {:.2} frames/s; {} actor messages; sweeps processed {}, \
             superseded by a newer one {}\n",
            row("`~/debug/pipeline_latency_ms`", self.pipeline_latency),
            row("`~/debug/processing_time_ms`", self.processing_time),
            self.frames,
            self.duration_s,
            self.frames_per_s,
            self.actor_messages,
            count(self.sweeps_processed),
            count(self.sweeps_superseded),
        )
    }
}

/// Subscribes to the node's topics and measures until `duration_s` after the first frame (or
/// `stop` returns true), handing `on_window` a report of each `every_s` on the way; an error
/// when no frame came within `first_frame_timeout_s`.
pub fn measure(
    options: &LatencyOptions,
    stop: impl Fn() -> bool,
    mut on_window: impl FnMut(&LatencyReport),
) -> Result<LatencyReport, DdsError> {
    let context = context_from_env(options.enclave.as_deref())?;
    let mut node = context
        .new_node(
            NodeName::new("/", "itx_latency").map_err(|e| DdsError::create("node", e))?,
            NodeOptions::new(),
        )
        .map_err(|e| DdsError::create("node `/itx_latency`", e))?;
    let base = options.node.trim_end_matches('/');
    let pipeline: Subscription<Float64Stamped> = create_subscription(
        &mut node,
        &format!("{base}/debug/pipeline_latency_ms"),
        reliable_qos(50),
    )?;
    let processing: Subscription<Float64Stamped> = create_subscription(
        &mut node,
        &format!("{base}/debug/processing_time_ms"),
        reliable_qos(50),
    )?;
    let actors: Subscription<PredictedActors> =
        create_subscription(&mut node, &format!("{base}/output/actors"), reliable_qos(5))?;
    let diagnostics: Subscription<DiagnosticArray> =
        create_subscription(&mut node, "/diagnostics", reliable_qos(10))?;

    let waiting_since = Instant::now();
    // The whole run, and the current window when reporting every `every_s`.
    let mut tallies: Option<(Tally, Tally)> = None;
    let mut last_frame_at: Option<Instant> = None;
    loop {
        let mut idle = true;
        let now = Instant::now();
        while let Ok(Some((sample, _))) = pipeline.take() {
            let (run, window) = tallies.get_or_insert_with(|| (Tally::new(now), Tally::new(now)));
            run.pipeline_ms.push(sample.data);
            window.pipeline_ms.push(sample.data);
            idle = false;
        }
        while let Ok(Some((sample, _))) = processing.take() {
            if let Some((run, window)) = tallies.as_mut() {
                if let Some(gap) = last_frame_at.map(|t| now - t) {
                    for tally in [&mut *run, &mut *window] {
                        tally.max_gap = Some(tally.max_gap.map_or(gap, |g| g.max(gap)));
                    }
                }
                last_frame_at = Some(now);
                run.processing_ms.push(sample.data);
                window.processing_ms.push(sample.data);
            }
            idle = false;
        }
        while let Ok(Some(_)) = actors.take() {
            if let Some((run, window)) = tallies.as_mut() {
                run.actor_messages += 1;
                window.actor_messages += 1;
            }
            idle = false;
        }
        while let Ok(Some((report, _))) = diagnostics.take() {
            let counters = Counters::of(&report, base);
            if let Some((run, window)) = tallies.as_mut() {
                run.counters(counters);
                window.counters(counters);
            }
            idle = false;
        }
        match &mut tallies {
            None if waiting_since.elapsed().as_secs_f64() > options.first_frame_timeout_s => {
                return Err(DdsError::create(
                    format!("a latency report of {base}"),
                    format!(
                        "no frame on {base}/debug/pipeline_latency_ms within {} s",
                        options.first_frame_timeout_s
                    ),
                ))
            }
            Some((run, _)) if run.started.elapsed().as_secs_f64() >= options.duration_s => break,
            Some((_, window))
                if options
                    .every_s
                    .is_some_and(|s| window.started.elapsed().as_secs_f64() >= s) =>
            {
                on_window(&window.report());
                let counters = window.counters.map(|(_, last)| last);
                *window = Tally::new(Instant::now());
                window.counters = counters.map(|c| (c, c));
            }
            _ if stop() => break,
            _ => {}
        }
        if idle {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
    Ok(tallies.map_or_else(
        || Tally::new(Instant::now()).report(),
        |(run, _)| run.report(),
    ))
}

/// The node's counters a `/diagnostics` report carries (0 where a key is missing).
#[derive(Debug, Clone, Copy)]
struct Counters {
    sweeps_received: u64,
    sweeps_superseded: u64,
    sweeps_without_transform: u64,
}

impl Counters {
    /// From the status the node `node_fqn` reports (other nodes share `/diagnostics`).
    fn of(report: &DiagnosticArray, node_fqn: &str) -> Self {
        let value = |key: &str| {
            report
                .status
                .iter()
                .filter(|s| s.hardware_id == node_fqn)
                .flat_map(|s| &s.values)
                .find(|kv| kv.key == key)
                .and_then(|kv| kv.value.parse().ok())
                .unwrap_or(0)
        };
        Self {
            sweeps_received: value("sweeps_received"),
            sweeps_superseded: value("sweeps_superseded"),
            sweeps_without_transform: value("sweeps_without_transform"),
        }
    }
}
