//! Writes the seed corpora, `fuzz/corpus/<target>/seed-*`, from what the repository ships: the
//! first messages of every topic of the bundled bags (CDR as recorded, with sweeps, maps and
//! pictures made small; the compressed images' streams; small bags rewritten from them), the
//! bags' `metadata.yaml`, the parameter files and the committed model config. Seeds are
//! rewritten under the same names on every run, so what the fuzzer adds to a corpus stays.
//!
//! Usage: `seeds REPO_ROOT` (default: the parent of this package).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use interaction_transformer::bag::{BagMessage, BagReader, BagWriter};
use interaction_transformer::ros::cdr;
use interaction_transformer::ros::msgs::grid_map_msgs::GridMap;
use interaction_transformer::ros::msgs::sensor_msgs::{CameraInfo, CompressedImage, PointCloud2};
use interaction_transformer::ros::msgs::RosMessage;
use interaction_transformer_fuzz::check::{COMPRESSED_FORMATS, INPUT_TYPES};
// Linked for the coverage callbacks the instrumented crates call; this program defines its
// own `main`, so libFuzzer's driver is not pulled in.
use libfuzzer_sys as _;

/// Messages kept per topic and bag.
const PER_TOPIC: usize = 2;
/// Points kept of the one real sweep: a full one (700 KB) would slow every input of the
/// target down to the pace of its largest seed.
const REAL_POINTS: u32 = 1024;
/// Points kept of every other sweep: a real layout in a few KiB.
const THIN_POINTS: u32 = 64;
/// Pixels kept along the longer side of a camera picture.
const IMAGE_SIDE_PX: u32 = 64;
/// Cells kept along each side of a map.
const MAP_CELLS: usize = 32;
/// Bytes kept of the committed weights (the whole file is 2 MB; its start is the header).
const WEIGHTS_PREFIX_BYTES: usize = 4 << 10;

/// Small Lanelet2 maps in the forms the reader knows: a lanelet with a solid and a dashed
/// bound placed by `local_x`/`local_y`, one placed by lat/lon, a parking multipolygon with a
/// hole, an Autoware intersection area with a double line and a stop line.
const LANELET2_SEEDS: [(&str, &str); 3] = [
    (
        "lanelet",
        "<osm version='0.6'><node id='1' lat='49' lon='8.4'><tag k='local_x' v='0'/><tag k='local_y' v='3.5'/><tag k='ele' v='1'/></node><node id='2' lat='49' lon='8.4'><tag k='local_x' v='20'/><tag k='local_y' v='3.5'/><tag k='ele' v='1.5'/></node><node id='3' lat='49.00001' lon='8.4'/><node id='4' lat='49.00001' lon='8.40027'/><way id='10'><nd ref='1'/><nd ref='2'/><tag k='type' v='line_thin'/><tag k='subtype' v='solid'/></way><way id='11'><nd ref='4'/><nd ref='3'/><tag k='type' v='line_thin'/><tag k='subtype' v='dashed'/></way><relation id='20'><member type='way' ref='10' role='left'/><member type='way' ref='11' role='right'/><tag k='type' v='lanelet'/><tag k='subtype' v='road'/></relation></osm>",
    ),
    (
        "parking",
        "<osm><node id='1' lat='49' lon='8.4'/><node id='2' lat='49' lon='8.4001'/><node id='3' lat='49.0001' lon='8.4001'/><node id='4' lat='49.0001' lon='8.4'/><node id='5' lat='49.00004' lon='8.40004'/><node id='6' lat='49.00004' lon='8.40006'/><node id='7' lat='49.00006' lon='8.40006'/><way id='10'><nd ref='1'/><nd ref='2'/><nd ref='3'/></way><way id='11'><nd ref='3'/><nd ref='4'/><nd ref='1'/></way><way id='12'><nd ref='5'/><nd ref='6'/><nd ref='7'/><nd ref='5'/></way><relation id='20'><member type='way' ref='10' role='outer'/><member type='way' ref='11' role='outer'/><member type='way' ref='12' role='inner'/><tag k='type' v='multipolygon'/><tag k='subtype' v='parking'/></relation></osm>",
    ),
    (
        "intersection",
        "<osm><node id='1' lat='0' lon='0'><tag k='local_x' v='-10'/><tag k='local_y' v='-10'/></node><node id='2' lat='0' lon='0'><tag k='local_x' v='10'/><tag k='local_y' v='-10'/></node><node id='3' lat='0' lon='0'><tag k='local_x' v='10'/><tag k='local_y' v='10'/></node><node id='4' lat='0' lon='0'><tag k='local_x' v='-10'/><tag k='local_y' v='10'/></node><way id='10'><nd ref='1'/><nd ref='2'/><nd ref='3'/><nd ref='4'/><tag k='type' v='intersection_area'/><tag k='area' v='yes'/></way><way id='11'><nd ref='1'/><nd ref='3'/><tag k='type' v='line_thin'/><tag k='subtype' v='solid_dashed'/></way><way id='12'><nd ref='2'/><nd ref='4'/><tag k='type' v='stop_line'/><tag k='width' v='0.3'/></way></osm>",
    ),
];

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

fn main() -> Result<()> {
    let root = std::env::args().nth(1).map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join(".."),
        PathBuf::from,
    );
    let corpus = Corpus(root.join("fuzz/corpus"));
    let mut bags = sorted_entries(&root.join("bags"))?;
    bags.retain(|p| p.is_dir());
    for (b, bag) in bags.iter().enumerate() {
        let messages = first_messages(bag)?;
        seed_messages(&corpus, b, &messages)?;
        seed_bags(&corpus, b, bag, &messages)?;
    }
    for (i, file) in sorted_entries(&root.join("params"))?.iter().enumerate() {
        let mut seed = std::fs::read(file)?;
        // One seed with a command line, to show the fuzzer the argument part.
        if i == 0 {
            seed.extend_from_slice(b"\0-r\0__ns:=/perception\0-r\0~/input/pointcloud:=/lidar/points\0-p\0bev.max_sweeps:=3");
        }
        corpus.write("ros_params", &format!("seed-{i}"), &seed)?;
    }
    let weights = root.join("weights/compact");
    let config = std::fs::read(weights.join("config.json"))?;
    let model = std::fs::read(weights.join("model.bpk"))?;
    for (name, weights) in [
        ("empty", &[][..]),
        ("prefix", &model[..WEIGHTS_PREFIX_BYTES]),
    ] {
        corpus.write(
            "model_weights",
            &format!("seed-{name}"),
            &[&config[..], &b"\0"[..], weights].concat(),
        )?;
    }
    for (name, map) in LANELET2_SEEDS {
        corpus.write("lanelet2_map", &format!("seed-{name}"), map.as_bytes())?;
    }
    // The structured targets start from libFuzzer's own inputs.
    for target in ["point_cloud", "tf_buffer", "sqlite_bag"] {
        std::fs::create_dir_all(corpus.0.join(target))?;
    }
    Ok(())
}

struct Corpus(PathBuf);

impl Corpus {
    fn write(&self, target: &str, name: &str, bytes: &[u8]) -> Result<()> {
        let dir = self.0.join(target);
        std::fs::create_dir_all(&dir)?;
        std::fs::write(dir.join(name), bytes)?;
        Ok(())
    }
}

fn sorted_entries(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut entries = std::fs::read_dir(dir)?
        .map(|e| e.map(|e| e.path()))
        .collect::<std::io::Result<Vec<_>>>()?;
    entries.sort();
    Ok(entries)
}

/// The first [`PER_TOPIC`] messages of each topic, in log-time order.
fn first_messages(bag: &Path) -> Result<Vec<BagMessage>> {
    let mut per_topic = BTreeMap::<String, usize>::new();
    let mut kept = vec![];
    for message in BagReader::open(bag)?.messages(None) {
        let message = message?;
        let count = per_topic.entry(message.topic.to_string()).or_default();
        if *count < PER_TOPIC {
            *count += 1;
            kept.push(message);
        }
    }
    Ok(kept)
}

/// `message` made small, so that no seed slows a target down to its own pace: sweeps cut to
/// `cloud_points`, maps cropped, pictures shrunk; other messages as recorded.
fn small(message: &BagMessage, cloud_points: u32) -> Result<Vec<u8>> {
    let type_name = &*message.type_name;
    if type_name == PointCloud2::TYPE_NAME {
        thinned(&message.data, cloud_points)
    } else if type_name == GridMap::TYPE_NAME {
        cropped(&message.data)
    } else if type_name == CompressedImage::TYPE_NAME {
        shrunk(&message.data)
    } else {
        Ok(message.data.clone())
    }
}

/// A compressed picture scaled down to at most [`IMAGE_SIDE_PX`] a side and re-encoded in its
/// own format (a full camera frame takes tens of milliseconds to decode in the instrumented
/// build; the decoders' code paths do not depend on the size).
fn shrunk(image: &[u8]) -> Result<Vec<u8>> {
    let mut msg: CompressedImage = cdr::decode(image)?;
    let format = image::guess_format(&msg.data)?;
    let picture = image::load_from_memory_with_format(&msg.data, format)?;
    let mut stream = std::io::Cursor::new(vec![]);
    picture
        .thumbnail(IMAGE_SIDE_PX, IMAGE_SIDE_PX)
        .write_to(&mut stream, format)?;
    msg.data = stream.into_inner();
    Ok(cdr::encode(&msg)?)
}

/// A sweep cut to its first `points` points, as one row: the same fields and encoding.
fn thinned(cloud: &[u8], points: u32) -> Result<Vec<u8>> {
    let mut msg: PointCloud2 = cdr::decode(cloud)?;
    msg.width = msg.width.min(points);
    msg.height = msg.height.min(1);
    msg.row_step = msg.width * msg.point_step;
    msg.data.truncate((msg.row_step * msg.height) as usize);
    Ok(cdr::encode(&msg)?)
}

/// A map cut to its first [`MAP_CELLS`]² cells (the whole map is megabytes): the same layers,
/// resolution and column-major layout, unwrapped (start indices 0).
fn cropped(map: &[u8]) -> Result<Vec<u8>> {
    let mut msg: GridMap = cdr::decode(map)?;
    let resolution = msg.info.resolution;
    let rows = (msg.info.length_x / resolution).round() as usize;
    let cols = (msg.info.length_y / resolution).round() as usize;
    let (kept_rows, kept_cols) = (rows.min(MAP_CELLS), cols.min(MAP_CELLS));
    msg.info.length_x = kept_rows as f64 * resolution;
    msg.info.length_y = kept_cols as f64 * resolution;
    (msg.outer_start_index, msg.inner_start_index) = (0, 0);
    for layer in &mut msg.data {
        let offset = layer.layout.data_offset as usize;
        layer.data = (0..kept_cols)
            .flat_map(|c| (0..kept_rows).map(move |r| offset + c * rows + r))
            .map(|i| layer.data.get(i).copied().unwrap_or(f32::NAN))
            .collect();
        layer.layout.data_offset = 0;
        let sizes = [(kept_cols, kept_rows * kept_cols), (kept_rows, kept_rows)];
        for (dim, (size, stride)) in layer.layout.dim.iter_mut().zip(sizes) {
            (dim.size, dim.stride) = (size as u32, stride as u32);
        }
    }
    Ok(cdr::encode(&msg)?)
}

/// The CDR, camera and map seeds of bag number `b`. The first sweep of the first bag is kept
/// at [`REAL_POINTS`], every other one thinned to [`THIN_POINTS`]; maps are cropped.
fn seed_messages(corpus: &Corpus, b: usize, messages: &[BagMessage]) -> Result<()> {
    let real_cloud = (b == 0).then(|| first_cloud(messages));
    for (m, message) in messages.iter().enumerate() {
        let name = format!("seed-{b}-{m}");
        let type_name = &*message.type_name;
        let Some(selector) = INPUT_TYPES.iter().position(|t| t == &type_name) else {
            continue;
        };
        let points = if real_cloud == Some(m) {
            REAL_POINTS
        } else {
            THIN_POINTS
        };
        let data = small(message, points)?;
        corpus.write(
            "cdr_messages",
            &name,
            &[&[selector as u8][..], &data[..]].concat(),
        )?;
        if type_name == CompressedImage::TYPE_NAME {
            let image: CompressedImage = cdr::decode(&data)?;
            let format = COMPRESSED_FORMATS
                .iter()
                .position(|f| *f == image.format)
                .unwrap_or(0);
            corpus.write(
                "camera",
                &name,
                &[&[0, format as u8][..], &image.data[..]].concat(),
            )?;
        } else if type_name == CameraInfo::TYPE_NAME {
            corpus.write("camera", &name, &[&[2][..], &data[..]].concat())?;
        } else if type_name == GridMap::TYPE_NAME {
            corpus.write("map_raster", &name, &[&[0][..], &data[..]].concat())?;
        }
    }
    Ok(())
}

fn first_cloud(messages: &[BagMessage]) -> usize {
    messages
        .iter()
        .position(|m| &*m.type_name == PointCloud2::TYPE_NAME)
        .unwrap_or(usize::MAX)
}

/// The MCAP and metadata seeds of bag number `b`: a small bag rewritten from its messages
/// (messages made small), its first half (a bag cut short), and both `metadata.yaml`s.
fn seed_bags(corpus: &Corpus, b: usize, bag: &Path, messages: &[BagMessage]) -> Result<()> {
    let dir = std::env::temp_dir().join(format!("itx-fuzz-seeds-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut writer = BagWriter::create(&dir)?;
    for message in messages {
        let data = small(message, THIN_POINTS)?;
        writer.write_raw(
            &message.topic,
            &message.type_name,
            message.log_time_ns,
            &data,
        )?;
    }
    let written = writer.finish()?;
    let mcap = std::fs::read(&BagReader::open(&written)?.info().files[0].0)?;
    corpus.write("mcap_bag", &format!("seed-{b}-small"), &mcap)?;
    corpus.write(
        "mcap_bag",
        &format!("seed-{b}-cut"),
        &mcap[..mcap.len() / 2],
    )?;
    corpus.write(
        "bag_metadata",
        &format!("seed-{b}-small"),
        &std::fs::read(written.join("metadata.yaml"))?,
    )?;
    std::fs::remove_dir_all(&dir)?;
    corpus.write(
        "bag_metadata",
        &format!("seed-{b}"),
        &std::fs::read(bag.join("metadata.yaml"))?,
    )?;
    Ok(())
}
