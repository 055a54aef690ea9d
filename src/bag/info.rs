//! The summary `itx info BAG` prints, laid out like `ros2 bag info`.

use std::fmt;
use std::path::PathBuf;

use super::{StorageId, TopicInfo};

const NANOS_PER_SEC: i64 = 1_000_000_000;
/// Column where `ros2 bag info` starts its values.
const LABEL_WIDTH: usize = 19;

/// What a bag holds; its `Display` is the `ros2 bag info` layout.
#[derive(Debug, Clone, PartialEq)]
pub struct BagInfo {
    /// Storage files with their sizes in bytes.
    pub files: Vec<(PathBuf, u64)>,
    pub storage_id: StorageId,
    pub ros_distro: Option<String>,
    /// First and last log time, nanoseconds since the epoch (`None`: no messages).
    pub time_range_ns: Option<(i64, i64)>,
    pub topics: Vec<TopicInfo>,
}

impl BagInfo {
    /// Total size of the storage files in bytes.
    pub fn bag_size_bytes(&self) -> u64 {
        self.files
            .iter()
            .fold(0, |total, (_, size)| total.saturating_add(*size))
    }

    /// Messages on all topics (saturating: the counts are what a file claims).
    pub fn message_count(&self) -> u64 {
        self.topics
            .iter()
            .fold(0, |total, t| total.saturating_add(t.message_count))
    }

    /// Time from the first to the last message, in nanoseconds.
    pub fn duration_ns(&self) -> i64 {
        self.time_range_ns
            .map_or(0, |(start, end)| end.saturating_sub(start))
    }
}

impl fmt::Display for BagInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let w = LABEL_WIDTH;
        for (i, (path, _)) in self.files.iter().enumerate() {
            let name = path.file_name().map_or_else(
                || path.display().to_string(),
                |n| n.to_string_lossy().into(),
            );
            let label = if i == 0 { "Files:" } else { "" };
            writeln!(f, "{label:w$}{name}")?;
        }
        writeln!(f, "{:w$}{}", "Bag size:", human_size(self.bag_size_bytes()))?;
        writeln!(f, "{:w$}{}", "Storage id:", self.storage_id)?;
        if let Some(distro) = &self.ros_distro {
            writeln!(f, "{:w$}{distro}", "ROS Distro:")?;
        }
        writeln!(f, "{:w$}{}s", "Duration:", seconds(self.duration_ns()))?;
        match self.time_range_ns {
            Some((start, end)) => {
                writeln!(f, "{:w$}{} ({})", "Start:", utc(start), seconds(start))?;
                writeln!(f, "{:w$}{} ({})", "End:", utc(end), seconds(end))?;
            }
            None => {
                writeln!(f, "{:w$}-", "Start:")?;
                writeln!(f, "{:w$}-", "End:")?;
            }
        }
        writeln!(f, "{:w$}{}", "Messages:", self.message_count())?;
        if self.topics.is_empty() {
            writeln!(f, "Topic information:")?;
        }
        for (i, t) in self.topics.iter().enumerate() {
            let label = if i == 0 { "Topic information:" } else { "" };
            writeln!(
                f,
                "{label:w$}Topic: {} | Type: {} | Count: {} | Serialization Format: {}",
                t.name, t.type_name, t.message_count, t.serialization_format
            )?;
        }
        Ok(())
    }
}

/// `1234.000000005`: seconds with nanosecond digits.
fn seconds(ns: i64) -> String {
    let sign = if ns < 0 { "-" } else { "" };
    let abs = ns.unsigned_abs();
    format!(
        "{sign}{}.{:09}",
        abs / NANOS_PER_SEC as u64,
        abs % NANOS_PER_SEC as u64
    )
}

/// `2023-11-14T22:13:20.000000000Z`: the UTC wall time of `ns` after the epoch.
fn utc(ns: i64) -> String {
    let secs = ns.div_euclid(NANOS_PER_SEC);
    let nanos = ns.rem_euclid(NANOS_PER_SEC);
    let (days, secs_of_day) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let (year, month, day) = civil_from_days(days);
    let (h, m, s) = (secs_of_day / 3600, secs_of_day / 60 % 60, secs_of_day % 60);
    format!("{year:04}-{month:02}-{day:02}T{h:02}:{m:02}:{s:02}.{nanos:09}Z")
}

/// Proleptic Gregorian (year, month, day) of a day count since 1970-01-01 (H. Hinnant's
/// `civil_from_days`).
fn civil_from_days(days: i64) -> (i64, i64, i64) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    (year, month, day)
}

/// `512 B`, `1.5 KiB`, `16.3 MiB`: binary units, as `ros2 bag info` prints them.
fn human_size(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut value = bytes as f64;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} B")
    } else {
        format!("{value:.1} {}", UNITS[unit])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wall_time_matches_known_dates() {
        assert_eq!(utc(0), "1970-01-01T00:00:00.000000000Z");
        assert_eq!(
            utc(1_700_000_000_123_456_789),
            "2023-11-14T22:13:20.123456789Z"
        );
        // 2000-02-29 (leap day in a century leap year) 12:34:56 UTC.
        assert_eq!(
            utc(951_827_696 * NANOS_PER_SEC),
            "2000-02-29T12:34:56.000000000Z"
        );
        assert_eq!(utc(-1), "1969-12-31T23:59:59.999999999Z");
        assert_eq!(seconds(-1_500_000_000), "-1.500000000");
    }

    #[test]
    fn sizes_in_binary_units() {
        assert_eq!(human_size(1023), "1023 B");
        assert_eq!(human_size(1536), "1.5 KiB");
        assert_eq!(human_size(17_091_788), "16.3 MiB");
    }

    #[test]
    fn prints_the_ros2_bag_info_layout() {
        let topic = |name: &str, count| TopicInfo {
            name: name.into(),
            type_name: "std_msgs/msg/Header".into(),
            serialization_format: "cdr".into(),
            offered_qos_profiles: String::new(),
            message_count: count,
        };
        let info = BagInfo {
            files: vec![
                ("bag/bag_0.mcap".into(), 1000),
                ("bag/bag_1.mcap".into(), 24),
            ],
            storage_id: StorageId::Mcap,
            ros_distro: Some("jazzy".into()),
            time_range_ns: Some((1_700_000_000_000_000_000, 1_700_000_002_500_000_000)),
            topics: vec![topic("/a", 3), topic("/b", 4)],
        };
        let expected = "\
Files:             bag_0.mcap
                   bag_1.mcap
Bag size:          1.0 KiB
Storage id:        mcap
ROS Distro:        jazzy
Duration:          2.500000000s
Start:             2023-11-14T22:13:20.000000000Z (1700000000.000000000)
End:               2023-11-14T22:13:22.500000000Z (1700000002.500000000)
Messages:          7
Topic information: Topic: /a | Type: std_msgs/msg/Header | Count: 3 | Serialization Format: cdr
                   Topic: /b | Type: std_msgs/msg/Header | Count: 4 | Serialization Format: cdr
";
        assert_eq!(info.to_string(), expected);
    }
}
