//! Loading the JSON tables of `<dataroot>/<version>/` and following their token references,
//! each reference checked: a token that points to nothing is an error naming both ends.

use std::collections::{HashMap, HashSet};
use std::path::{Component, Path, PathBuf};

use super::schema::{
    Attribute, CalibratedSensor, Category, EgoPose, Instance, Log, Record, Sample,
    SampleAnnotation, SampleData, Scene, Sensor,
};
use super::NuScenesError;
use crate::files;

/// Largest JSON table read [bytes] (v1.0-trainval's largest, `sample_data`, is well below).
const MAX_TABLE_BYTES: u64 = 1 << 30;

/// One table: its records in file order and an index by token.
pub(crate) struct Table<T> {
    records: Vec<T>,
    by_token: HashMap<String, usize>,
}

impl<T: Record> Table<T> {
    fn load(dir: &Path) -> Result<Self, NuScenesError> {
        let path = dir.join(format!("{}.json", T::TABLE));
        let bytes = read_bounded(&path, MAX_TABLE_BYTES)?;
        let records: Vec<T> =
            serde_json::from_slice(&bytes).map_err(|source| NuScenesError::Json {
                table: T::TABLE,
                path: path.clone(),
                source,
            })?;
        let mut by_token = HashMap::with_capacity(records.len());
        for (i, record) in records.iter().enumerate() {
            if by_token.insert(record.token().to_owned(), i).is_some() {
                return Err(NuScenesError::DuplicateToken {
                    table: T::TABLE,
                    token: record.token().to_owned(),
                });
            }
        }
        Ok(Self { records, by_token })
    }

    pub fn records(&self) -> &[T] {
        &self.records
    }

    /// The record `token` that `from`'s `field` names; an error if there is none.
    pub fn resolve<F: Record>(
        &self,
        from: &F,
        field: &'static str,
        token: &str,
    ) -> Result<&T, NuScenesError> {
        self.by_token
            .get(token)
            .map(|&i| &self.records[i])
            .ok_or_else(|| NuScenesError::BrokenReference {
                table: F::TABLE,
                token: from.token().to_owned(),
                field,
                target: T::TABLE,
                missing: token.to_owned(),
            })
    }

    /// Follows `field` (`prev` or `next`) from `start` to the end of its chain, `start`
    /// excluded; bounded by the table's size, so a cycle is an error, not a hang.
    pub fn walk<'a>(
        &'a self,
        start: &'a T,
        field: &'static str,
        link: impl Fn(&T) -> &str,
    ) -> Result<Vec<&'a T>, NuScenesError> {
        let mut chain = Vec::new();
        let mut current = start;
        while !link(current).is_empty() {
            if chain.len() >= self.records.len() {
                return Err(NuScenesError::Cycle {
                    table: T::TABLE,
                    token: start.token().to_owned(),
                    field,
                });
            }
            current = self.resolve(current, field, link(current))?;
            chain.push(current);
        }
        Ok(chain)
    }
}

/// A nuScenes release (`v1.0-mini`, `v1.0-trainval`, ...) opened from its dataroot.
pub struct NuScenes {
    dataroot: PathBuf,
    pub(crate) scene: Table<Scene>,
    pub(crate) sample: Table<Sample>,
    pub(crate) sample_data: Table<SampleData>,
    pub(crate) ego_pose: Table<EgoPose>,
    pub(crate) calibrated_sensor: Table<CalibratedSensor>,
    pub(crate) sensor: Table<Sensor>,
    pub(crate) sample_annotation: Table<SampleAnnotation>,
    pub(crate) instance: Table<Instance>,
    pub(crate) category: Table<Category>,
    pub(crate) attribute: Table<Attribute>,
    pub(crate) log: Table<Log>,
}

impl NuScenes {
    /// Reads the tables of `<dataroot>/<version>/`. Blobs (`samples/`, `sweeps/`) are read
    /// later, one at a time, by the converter.
    pub fn load(dataroot: &Path, version: &str) -> Result<Self, NuScenesError> {
        let dir = dataroot.join(version);
        Ok(Self {
            dataroot: dataroot.to_owned(),
            scene: Table::load(&dir)?,
            sample: Table::load(&dir)?,
            sample_data: Table::load(&dir)?,
            ego_pose: Table::load(&dir)?,
            calibrated_sensor: Table::load(&dir)?,
            sensor: Table::load(&dir)?,
            sample_annotation: Table::load(&dir)?,
            instance: Table::load(&dir)?,
            category: Table::load(&dir)?,
            attribute: Table::load(&dir)?,
            log: Table::load(&dir)?,
        })
    }

    /// The scene names, in table order.
    pub fn scene_names(&self) -> Vec<&str> {
        self.scene
            .records()
            .iter()
            .map(|s| s.name.as_str())
            .collect()
    }

    pub(crate) fn scene_named(&self, name: &str) -> Result<&Scene, NuScenesError> {
        self.scene
            .records()
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| NuScenesError::UnknownScene {
                name: name.to_owned(),
                available: self.scene_names().iter().map(|n| n.to_string()).collect(),
            })
    }

    /// The scene's samples in time order, through the `next` chain from its first sample.
    pub(crate) fn samples_of(&self, scene: &Scene) -> Result<Vec<&Sample>, NuScenesError> {
        let first = self
            .sample
            .resolve(scene, "first_sample_token", &scene.first_sample_token)?;
        let mut samples = vec![first];
        samples.extend(self.sample.walk(first, "next", |s| &s.next)?);
        if let Some(stray) = samples.iter().find(|s| s.scene_token != scene.token) {
            return Err(NuScenesError::InvalidValue {
                table: Sample::TABLE,
                token: stray.token.clone(),
                field: "scene_token",
                reason: format!(
                    "is not scene `{}`, whose `next` chain reaches it",
                    scene.name
                ),
            });
        }
        for pair in samples.windows(2) {
            if pair[1].timestamp <= pair[0].timestamp {
                return Err(not_increasing::<Sample>(&pair[1].token, "timestamp"));
            }
        }
        Ok(samples)
    }

    /// The channel a reading came from (`LIDAR_TOP`, `CAM_FRONT`).
    pub(crate) fn channel_of(&self, data: &SampleData) -> Result<&str, NuScenesError> {
        let calibration = self.calibration_of(data)?;
        let sensor = self
            .sensor
            .resolve(calibration, "sensor_token", &calibration.sensor_token)?;
        Ok(&sensor.channel)
    }

    pub(crate) fn calibration_of(
        &self,
        data: &SampleData,
    ) -> Result<&CalibratedSensor, NuScenesError> {
        self.calibrated_sensor.resolve(
            data,
            "calibrated_sensor_token",
            &data.calibrated_sensor_token,
        )
    }

    /// Every reading of `channel` in the scene, in time order: the keyframe of the first
    /// sample, the sweeps before it (its `prev` chain), and everything after it (`next`).
    pub(crate) fn channel_in_scene(
        &self,
        scene: &Scene,
        first_sample: &Sample,
        channel: &str,
    ) -> Result<Vec<&SampleData>, NuScenesError> {
        let mut keyframe = None;
        for data in self.sample_data.records() {
            if data.sample_token == first_sample.token
                && data.is_key_frame
                && self.channel_of(data)? == channel
            {
                keyframe = Some(data);
                break;
            }
        }
        let keyframe = keyframe.ok_or_else(|| NuScenesError::MissingChannel {
            scene: scene.name.clone(),
            channel: channel.to_owned(),
        })?;
        let mut chain = self.sample_data.walk(keyframe, "prev", |d| &d.prev)?;
        chain.reverse();
        chain.push(keyframe);
        chain.extend(self.sample_data.walk(keyframe, "next", |d| &d.next)?);
        for pair in chain.windows(2) {
            if pair[1].timestamp <= pair[0].timestamp {
                return Err(not_increasing::<SampleData>(&pair[1].token, "timestamp"));
            }
        }
        Ok(chain)
    }

    /// The annotations of the scene's samples, grouped by instance (first-seen order).
    pub(crate) fn instances_in(
        &self,
        samples: &[&Sample],
    ) -> Result<Vec<&Instance>, NuScenesError> {
        let in_scene: HashSet<&str> = samples.iter().map(|s| s.token.as_str()).collect();
        let mut seen = HashSet::new();
        let mut instances = Vec::new();
        for annotation in self.sample_annotation.records() {
            if !in_scene.contains(annotation.sample_token.as_str()) {
                continue;
            }
            let instance =
                self.instance
                    .resolve(annotation, "instance_token", &annotation.instance_token)?;
            if seen.insert(instance.token.as_str()) {
                instances.push(instance);
            }
        }
        Ok(instances)
    }

    /// The file a reading's `filename` names, which must stay inside the dataroot.
    pub(crate) fn blob_path(&self, data: &SampleData) -> Result<PathBuf, NuScenesError> {
        let relative = Path::new(&data.filename);
        let inside = !data.filename.is_empty()
            && relative
                .components()
                .all(|c| matches!(c, Component::Normal(_) | Component::CurDir));
        if !inside {
            return Err(NuScenesError::InvalidValue {
                table: SampleData::TABLE,
                token: data.token.clone(),
                field: "filename",
                reason: format!("`{}` is not a path inside the dataroot", data.filename),
            });
        }
        Ok(self.dataroot.join(relative))
    }
}

pub(crate) fn not_increasing<T: Record>(token: &str, field: &'static str) -> NuScenesError {
    NuScenesError::InvalidValue {
        table: T::TABLE,
        token: token.to_owned(),
        field,
        reason: "is not later than its predecessor's".into(),
    }
}

/// A dataset file of at most `limit` bytes.
pub(crate) fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, NuScenesError> {
    Ok(files::read_bytes(path, limit, "dataset file")?)
}

/// The size of the file at `path`, which must exist and hold at most `limit` bytes.
pub(crate) fn blob_size(path: &Path, limit: u64) -> Result<u64, NuScenesError> {
    Ok(files::checked_size(path, limit, "dataset file")?)
}
