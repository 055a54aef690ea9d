//! Shared helpers of the integration tests.
#![allow(dead_code)] // each test binary uses its own subset

pub mod actors;
pub mod tiny;

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The repository root.
pub fn repo_root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A Lanelet2 map (OSM XML) holding one Autoware `intersection_area` polygon (drivable)
/// through `corners` [m], placed by `local_x`/`local_y` in `map`, every point at height `ele_m`
/// when one is given.
pub fn lanelet2_polygon(corners: &[(f64, f64)], ele_m: Option<f64>) -> String {
    let ele = ele_m.map_or(String::new(), |z| format!("<tag k='ele' v='{z}'/>"));
    let nodes: String = corners
        .iter()
        .enumerate()
        .map(|(i, (x, y))| {
            format!(
                "<node id='{}' lat='0' lon='0'><tag k='local_x' v='{x}'/>\
                 <tag k='local_y' v='{y}'/>{ele}</node>",
                i + 1
            )
        })
        .collect();
    let refs: String = (1..=corners.len())
        .map(|id| format!("<nd ref='{id}'/>"))
        .collect();
    format!(
        "<osm>{nodes}<way id='{}'>{refs}<tag k='type' v='intersection_area'/>\
         <tag k='area' v='yes'/></way></osm>",
        corners.len() + 1
    )
}

/// A Python interpreter with the packages of `tests/requirements.txt`.
///
/// `ITX_TEST_PYTHON` names one explicitly; otherwise a virtual environment is created under
/// the target directory on first use (a file lock keeps concurrent test binaries from racing).
pub fn python() -> &'static Path {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON.get_or_init(|| {
        if let Some(explicit) = std::env::var_os("ITX_TEST_PYTHON") {
            return PathBuf::from(explicit);
        }
        let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
        std::fs::create_dir_all(tmp).expect("create target tmp dir");
        let venv = tmp.join("test-venv");
        let interpreter = venv.join("bin/python");
        let requirements = repo_root().join("tests/requirements.txt");
        let stamp = venv.join("requirements.txt");
        let lock = File::create(tmp.join("test-venv.lock")).expect("create venv lock");
        lock.lock().expect("lock venv");
        let wanted = std::fs::read_to_string(&requirements).expect("read tests/requirements.txt");
        if std::fs::read_to_string(&stamp).ok().as_deref() != Some(wanted.as_str()) {
            run(Command::new("python3").args(["-m", "venv"]).arg(&venv));
            run(Command::new(&interpreter)
                .args(["-m", "pip", "install", "-q", "-r"])
                .arg(&requirements));
            std::fs::write(&stamp, wanted).expect("write venv stamp");
        }
        interpreter
    })
}

/// `bags/`-style rosbag2 directory of the analytic scene that `tests/py/make_synthetic_bag.py`
/// writes with rosbags (an implementation independent of ours): 1 s, 20 sweeps, 93 messages,
/// with exactly known ground truth. Generated once per target directory.
pub fn synthetic_bag() -> &'static Path {
    static BAG: OnceLock<PathBuf> = OnceLock::new();
    BAG.get_or_init(|| {
        let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
        let bag = tmp.join("synthetic_straight_road");
        let script = repo_root().join("tests/py/make_synthetic_bag.py");
        let source = std::fs::read_to_string(&script).expect("read the generator");
        let stamp = tmp.join("synthetic_straight_road.source");
        let python = python();
        let lock = File::create(tmp.join("synthetic_straight_road.lock")).expect("create bag lock");
        lock.lock().expect("lock bag");
        if std::fs::read_to_string(&stamp).ok().as_deref() != Some(source.as_str()) || !bag.exists()
        {
            let _ = std::fs::remove_dir_all(&bag);
            run(Command::new(python)
                .arg(&script)
                .arg(&bag)
                .arg(repo_root().join("msg/msg"))
                .arg(repo_root().join("src/ros/msgs/idl")));
            std::fs::write(&stamp, source).expect("write bag stamp");
        }
        bag
    })
}

/// Runs a Python script from `tests/py/` with arguments; panics with its output on failure.
pub fn run_python(script: &str, args: &[&std::ffi::OsStr]) -> String {
    let output = Command::new(python())
        .arg(repo_root().join("tests/py").join(script))
        .args(args)
        .output()
        .expect("start python");
    assert!(
        output.status.success(),
        "{script} failed:\n{}\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout).expect("python printed UTF-8")
}

/// The losses of a run stopped after `part` and resumed for `rest`, checked against `whole`,
/// the same run without a stop; returns `whole`'s losses.
pub fn assert_resumed_losses(
    part: &interaction_transformer::train::TrainSummary,
    rest: &interaction_transformer::train::TrainSummary,
    whole: &interaction_transformer::train::TrainSummary,
) -> Vec<f32> {
    let resumed: Vec<f32> = part
        .steps
        .iter()
        .chain(&rest.steps)
        .map(|s| s.total)
        .collect();
    let straight: Vec<f32> = whole.steps.iter().map(|s| s.total).collect();
    for (a, b) in resumed.iter().zip(&straight) {
        assert!(
            (a - b).abs() <= 1e-4 * b.abs().max(1.0),
            "{resumed:?} vs {straight:?}"
        );
    }
    straight
}

fn run(command: &mut Command) {
    let status = command.status().expect("start setup command");
    assert!(status.success(), "setup command failed: {command:?}");
}
