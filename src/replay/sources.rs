//! Scoring labelled bags by source (`itx eval --bags`): each source is a bag, or a folder of
//! bags from one dataset and sensor, replayed with evaluation on; the result is one table row
//! per source — the paper's AP on its vehicles and the breakdown by range and LiDAR points
//! ([`crate::metrics::Breakdown`]).

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::harness::{self, HarnessError, HarnessOptions, HarnessSummary};
use crate::pipeline::Pipeline;
use crate::shutdown::ShutdownSignal;

/// A source's bags and what replaying them gave.
#[derive(Debug, Clone, Serialize)]
pub struct SourceScore {
    pub source: PathBuf,
    pub bags: Vec<PathBuf>,
    pub summary: HarnessSummary,
}

/// Whether `path` is a bag: a rosbag2 directory or a single `.mcap` / `.db3` file.
fn is_bag(path: &Path) -> bool {
    if path.is_dir() {
        return path.join("metadata.yaml").is_file();
    }
    path.extension().is_some_and(|e| e == "mcap" || e == "db3")
}

/// The bags of `source`: itself, or the bags directly inside it, in name order.
pub fn bags_of(source: &Path) -> Result<Vec<PathBuf>, HarnessError> {
    if is_bag(source) {
        return Ok(vec![source.to_owned()]);
    }
    let io = |source_error| HarnessError::Io {
        path: source.to_owned(),
        source: source_error,
    };
    let mut bags = Vec::new();
    for entry in std::fs::read_dir(source).map_err(io)? {
        let path = entry.map_err(io)?.path();
        if is_bag(&path) {
            bags.push(path);
        }
    }
    bags.sort();
    if bags.is_empty() {
        return Err(io(std::io::Error::other("holds no bag")));
    }
    Ok(bags)
}

/// Replays every source through `pipeline` with evaluation on.
pub fn score_sources(
    sources: &[PathBuf],
    pipeline: &mut Pipeline,
    options: &HarnessOptions,
    shutdown: Option<&ShutdownSignal>,
) -> Result<Vec<SourceScore>, HarnessError> {
    let options = HarnessOptions {
        evaluate: true,
        ..options.clone()
    };
    sources
        .iter()
        .map(|source| {
            let bags = bags_of(source)?;
            let summary = harness::run(&bags, pipeline, &options, shutdown)?;
            Ok(SourceScore {
                source: source.clone(),
                bags,
                summary,
            })
        })
        .collect()
}

/// One row per source: frames, AP, recall of well-seen vehicles near and far, false
/// positives per frame near the ego, and the operating point.
pub fn markdown_table(scores: &[SourceScore]) -> String {
    let mut out = String::from(
        "| source | frames | AP@0.5 / 0.7 (%) | recall@0.5, 0–30 m, ≥ 20 pts | recall@0.3, 0–30 m, ≥ 20 pts | recall@0.5, 30–50 m, ≥ 20 pts | FP / frame < 30 m | recall@0.5 at ≤ 1 FP / frame |\n\
         | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n",
    );
    for score in scores {
        let name = score.source.file_name().map_or_else(
            || score.source.display().to_string(),
            |n| n.to_string_lossy().into(),
        );
        let ap = score.summary.report.as_ref().map_or("–".into(), |r| {
            let at = |iou| {
                r.ap_at(iou)
                    .map_or("–".into(), |ap| format!("{:.1}", 100.0 * ap))
            };
            format!("{} / {}", at(0.5), at(0.7))
        });
        let Some(b) = &score.summary.breakdown else {
            continue;
        };
        let cell = |bin: usize, iou: usize| {
            b.recall
                .get(bin)
                .and_then(|r| r.cells.get(iou))
                .map_or("–".into(), |c| {
                    c.recall().map_or("–".into(), |v| {
                        format!("{:.0} % of {}", 100.0 * v, c.vehicles)
                    })
                })
        };
        let op = &b.operating_point;
        let op_recall = op
            .recall
            .recall()
            .map_or("–".into(), |v| format!("{:.0} %", 100.0 * v));
        out += &format!(
            "| {name} | {} | {ap} | {} | {} | {} | {:.2} | {op_recall} (score > {}) |\n",
            b.frames,
            cell(0, 0),
            cell(0, 1),
            cell(1, 0),
            b.false_positives_per_frame,
            op.score_above.map_or("any".into(), |s| format!("{s:.2}")),
        );
    }
    out
}
