//! `itx bag reindex`: makes a bag whose recording was cut short (SIGKILL, power loss) whole
//! again, the way `ros2 bag reindex` does. An MCAP file without its summary and footer is
//! rewritten with every message of its complete chunks (the cut-off original is kept beside
//! it as `<file>.damaged`), then `metadata.yaml` is rebuilt from the files themselves.

use std::path::{Path, PathBuf};

use super::mcap_reader::McapFile;
use super::metadata::{BagMetadata, StorageFileContents, MAX_FILES};
use super::sqlite_reader::SqliteFile;
use super::writer::{mcap_write_options, DEFAULT_ZSTD_LEVEL};
use super::{BagError, StorageId};

/// What [`reindex`] did to one storage file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReindexedFile {
    pub path: PathBuf,
    /// Messages the file holds now.
    pub message_count: u64,
    /// Set when the file was cut short and rewritten: where the original now is.
    pub damaged_original: Option<PathBuf>,
}

/// Repairs cut-off MCAP files in the bag directory `dir` and writes its `metadata.yaml` anew
/// from the storage files (`*.mcap` or `*.db3`, in name order) it holds.
pub fn reindex(dir: &Path) -> Result<Vec<ReindexedFile>, BagError> {
    let io = |path: &Path| {
        let path = path.to_owned();
        move |source| BagError::Io { path, source }
    };
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io(dir))? {
        let path = entry.map_err(io(dir))?.path();
        let storage = match path.extension().and_then(|e| e.to_str()) {
            Some("mcap") => StorageId::Mcap,
            Some("db3") => StorageId::Sqlite3,
            _ => continue,
        };
        if files.len() == MAX_FILES {
            return Err(BagError::TooLarge {
                path: dir.to_owned(),
                what: "number of storage files",
                size: MAX_FILES as u64 + 1,
                limit: MAX_FILES as u64,
            });
        }
        files.push((path, storage));
    }
    files.sort_by(|a, b| a.0.cmp(&b.0));
    let storage = match files.first() {
        None => {
            return Err(BagError::NotABag {
                path: dir.to_owned(),
            })
        }
        Some(&(_, storage)) => storage,
    };
    if let Some((other, _)) = files.iter().find(|(_, s)| *s != storage) {
        return Err(BagError::Unsupported {
            path: other.clone(),
            what: format!("a {storage} bag with a file of another storage format"),
        });
    }
    let mut contents = Vec::new();
    let mut report = Vec::new();
    for (path, _) in files {
        let damaged_original = match storage {
            StorageId::Mcap => recover_mcap(&path)?,
            StorageId::Sqlite3 => None,
        };
        let (topics, time_range_ns) = match storage {
            StorageId::Mcap => {
                let c = McapFile::open(&path)?.contents();
                (c.topics, c.time_range_ns)
            }
            StorageId::Sqlite3 => {
                let c = SqliteFile::open(&path)?.contents()?;
                (c.topics, c.time_range_ns)
            }
        };
        report.push(ReindexedFile {
            path: path.clone(),
            message_count: topics.iter().map(|t| t.message_count).sum(),
            damaged_original,
        });
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .expect("listed by extension");
        contents.push(StorageFileContents {
            path: name.to_owned(),
            topics,
            time_range_ns,
        });
    }
    BagMetadata::describe(storage, &contents, None).write_to(dir)?;
    Ok(report)
}

/// Rewrites `path` with the messages of its complete chunks if it has no intact summary and
/// footer; returns where the original went.
fn recover_mcap(path: &Path) -> Result<Option<PathBuf>, BagError> {
    let file = McapFile::open(path)?;
    let bytes = file.bytes();
    let whole = bytes.ends_with(mcap::MAGIC) && matches!(file.summary(), Ok(Some(_)));
    if whole {
        return Ok(None);
    }
    let mcap_error = |source| BagError::Mcap {
        path: path.to_owned(),
        offset: 0,
        source,
    };
    let io = |path: &Path| {
        let path = path.to_owned();
        move |source| BagError::Io { path, source }
    };
    let staging = path.with_extension("mcap.partial");
    let out = std::fs::File::create(&staging).map_err(io(&staging))?;
    let mut writer = mcap_write_options(DEFAULT_ZSTD_LEVEL)
        .create(std::io::BufWriter::new(out))
        .map_err(mcap_error)?;
    // Messages come chunk by chunk; the stream ends with the damage, which is what is dropped.
    for message in mcap::MessageStream::new(bytes).map_err(mcap_error)? {
        let Ok(message) = message else { break };
        writer.write(&message).map_err(mcap_error)?;
    }
    writer.finish().map_err(mcap_error)?;
    let out = writer.into_inner().into_inner().map_err(|e| BagError::Io {
        path: staging.clone(),
        source: e.into_error(),
    })?;
    out.sync_all().map_err(io(&staging))?;
    drop(file);
    let damaged = path.with_extension("mcap.damaged");
    std::fs::rename(path, &damaged).map_err(io(&damaged))?;
    std::fs::rename(&staging, path).map_err(io(path))?;
    Ok(Some(damaged))
}
