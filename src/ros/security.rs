//! DDS Security the SROS2 way: the same environment variables and keystore layout an `rclcpp`
//! node reads (`ROS_SECURITY_ENABLE`, `ROS_SECURITY_STRATEGY`, `ROS_SECURITY_KEYSTORE`,
//! `ROS_SECURITY_ENCLAVE_OVERRIDE`, `--enclave`), resolved as rcl resolves them, into the six
//! files of one enclave that RustDDS's builtin plugins load (authentication, access control and
//! encryption; see `docs/security.md`).
//!
//! `Enforce` never runs unsecured: a missing or unreadable file, files the plugins refuse, or a
//! build without the `security` feature stop the participant with the file or the fix named.
//! `Permissive` falls back to an unsecured participant, with a warning, when the enclave's
//! folder or files are missing, as rcl and the ROS 2 middlewares do.

use std::path::{Path, PathBuf};

use thiserror::Error;
use tracing::warn;

use crate::files::{self, FileError};

/// The enclave of a participant that names none (`--enclave` absent), as in rcl.
pub const DEFAULT_ENCLAVE: &str = "/";

/// The files of one enclave, named as SROS2 writes them (`enclaves/<name>/...`) and as
/// RustDDS's `with_ros_default_names` reads them.
pub const ENCLAVE_FILES: [&str; 6] = [
    "identity_ca.cert.pem",
    "cert.pem",
    "key.pem",
    "permissions_ca.cert.pem",
    "governance.p7s",
    "permissions.p7s",
];

/// Largest enclave file read (certificates and signed XML are a few KiB).
const MAX_FILE_BYTES: u64 = 1 << 20;

/// What a participant does when security is enabled but cannot be set up
/// (`ROS_SECURITY_STRATEGY`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SecurityStrategy {
    /// `Enforce`: refuse to start.
    Enforce,
    /// Anything else: start unsecured, with a warning.
    Permissive,
}

/// Security could not be set up, so the participant was not created.
#[derive(Debug, Error)]
pub enum SecurityError {
    #[error(
        "ROS_SECURITY_ENABLE=true with ROS_SECURITY_STRATEGY=Enforce, but this build has no DDS \
         Security: rebuild with `cargo build --release --features security` (needs the system \
         OpenSSL: Debian `libssl-dev pkg-config`), or unset ROS_SECURITY_ENABLE to run unsecured"
    )]
    NotBuilt,
    #[error("ROS_SECURITY_ENABLE=true but ROS_SECURITY_KEYSTORE is not set")]
    NoKeystore,
    #[error(
        "enclave `{0}` is not an absolute ROS name (e.g. `/perception/itx`: `/`-separated \
         letters, digits and `_`)"
    )]
    BadEnclave(String),
    #[error(
        "no enclave `{enclave}` in keystore {}: {} does not exist (create it with `ros2 security \
         create_enclave`)",
        keystore.display(), folder.display()
    )]
    NoEnclaveFolder {
        enclave: String,
        keystore: PathBuf,
        folder: PathBuf,
    },
    #[error("enclave file {} is missing", .0.display())]
    MissingFile(PathBuf),
    #[error("enclave file {} is not valid: {reason}", file.display())]
    InvalidFile { file: PathBuf, reason: String },
    #[error("the security plugins refused enclave {}: {reason}", folder.display())]
    Refused { folder: PathBuf, reason: String },
}

/// Security as the environment and the command line ask for it, before the keystore is read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SecuritySettings {
    /// `ROS_SECURITY_ENABLE` is exactly `true`.
    pub enabled: bool,
    pub strategy: SecurityStrategy,
    /// `ROS_SECURITY_KEYSTORE`.
    pub keystore: Option<PathBuf>,
    /// `ROS_SECURITY_ENCLAVE_OVERRIDE`, else `--enclave`, else [`DEFAULT_ENCLAVE`].
    pub enclave: String,
}

impl SecuritySettings {
    /// The settings of this process: its environment and the `--enclave` it was given.
    pub fn from_env(enclave_arg: Option<&str>) -> Self {
        Self::from_lookup(|name| std::env::var(name).ok(), enclave_arg)
    }

    /// The settings `lookup` (an environment) and `enclave_arg` make, as rcl reads them.
    pub fn from_lookup(lookup: impl Fn(&str) -> Option<String>, enclave_arg: Option<&str>) -> Self {
        let non_empty = |name: &str| lookup(name).filter(|v| !v.is_empty());
        Self {
            enabled: lookup("ROS_SECURITY_ENABLE").as_deref() == Some("true"),
            strategy: match lookup("ROS_SECURITY_STRATEGY").as_deref() {
                Some("Enforce") => SecurityStrategy::Enforce,
                _ => SecurityStrategy::Permissive,
            },
            keystore: non_empty("ROS_SECURITY_KEYSTORE").map(PathBuf::from),
            enclave: non_empty("ROS_SECURITY_ENCLAVE_OVERRIDE")
                .or_else(|| enclave_arg.map(str::to_owned))
                .unwrap_or_else(|| DEFAULT_ENCLAVE.to_owned()),
        }
    }

    /// The enclave folder to secure the participant with, `None` to run unsecured; a warning
    /// is logged for each fallback `Permissive` takes.
    pub fn resolve(&self) -> Result<Option<PathBuf>, SecurityError> {
        if !self.enabled {
            return Ok(None);
        }
        if !cfg!(feature = "security") {
            return match self.strategy {
                SecurityStrategy::Enforce => Err(SecurityError::NotBuilt),
                SecurityStrategy::Permissive => {
                    warn!(
                        "ROS_SECURITY_ENABLE=true, but this build has no DDS Security (build \
                         with `--features security`): running UNSECURED (ROS_SECURITY_STRATEGY \
                         is not Enforce)"
                    );
                    Ok(None)
                }
            };
        }
        match (self.find_enclave(), self.strategy) {
            (Ok(folder), _) => Ok(Some(folder)),
            (Err(e @ SecurityError::InvalidFile { .. }), _)
            | (Err(e), SecurityStrategy::Enforce) => Err(e),
            (Err(e), SecurityStrategy::Permissive) => {
                warn!("{e}: running UNSECURED (ROS_SECURITY_STRATEGY is not Enforce)");
                Ok(None)
            }
        }
    }

    /// The enclave's folder, checked to hold all six files, each readable, bounded in size
    /// and of the expected kind (PEM or S/MIME), with a warning when the governance protects
    /// payloads; the plugins check signatures and chains.
    fn find_enclave(&self) -> Result<PathBuf, SecurityError> {
        let keystore = self.keystore.as_ref().ok_or(SecurityError::NoKeystore)?;
        validate_enclave_name(&self.enclave)?;
        let folder = keystore
            .join("enclaves")
            .join(self.enclave.trim_start_matches('/'));
        if !folder.is_dir() {
            return Err(SecurityError::NoEnclaveFolder {
                enclave: self.enclave.clone(),
                keystore: keystore.clone(),
                folder,
            });
        }
        for name in ENCLAVE_FILES {
            let path = folder.join(name);
            let text = read_enclave_file(&path)?;
            if name == "governance.p7s" {
                warn_if_payloads_are_protected(&path, &text);
            }
        }
        Ok(folder)
    }
}

/// RustDDS 0.15 drops every fragmented sample (larger than one UDP datagram: sweeps, maps,
/// images) of a topic whose governance protects its payload (`data_protection_kind` `SIGN` or
/// `ENCRYPT`, SROS2's default): the receiver's fragment check counts the crypto header in the
/// payload. `metadata_protection_kind` `ENCRYPT` with `data_protection_kind` `NONE` encrypts
/// the same bytes (the whole submessage) and works, as `scripts/keystore.sh` writes it.
fn warn_if_payloads_are_protected(governance: &Path, text: &str) {
    let protected = text
        .split("<data_protection_kind>")
        .skip(1)
        .any(|rest| !rest.trim_start().starts_with("NONE"));
    if protected {
        warn!(
            "{} protects sample payloads (data_protection_kind is not NONE): RustDDS then drops \
             fragmented samples (sweeps, maps, images). Use data_protection_kind NONE with \
             metadata_protection_kind ENCRYPT, which encrypts them too (docs/security.md)",
            governance.display()
        );
    }
}

/// An enclave name is an absolute ROS name (rcl's `rcl_validate_enclave_name`); `..` and
/// empty parts would leave the keystore.
fn validate_enclave_name(name: &str) -> Result<(), SecurityError> {
    let valid_part =
        |p: &str| !p.is_empty() && p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    let valid = name == "/"
        || name
            .strip_prefix('/')
            .is_some_and(|rest| rest.split('/').all(valid_part));
    if valid {
        Ok(())
    } else {
        Err(SecurityError::BadEnclave(name.to_owned()))
    }
}

/// One enclave file's text: present, at most [`MAX_FILE_BYTES`], and PEM (`.pem`) or S/MIME
/// (`.p7s`).
fn read_enclave_file(path: &Path) -> Result<String, SecurityError> {
    let invalid = |reason: String| SecurityError::InvalidFile {
        file: path.to_owned(),
        reason,
    };
    let bytes = match files::read_bytes(path, MAX_FILE_BYTES, "keystore file") {
        Ok(bytes) => bytes,
        Err(FileError::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => {
            return Err(SecurityError::MissingFile(path.to_owned()))
        }
        Err(e) => return Err(invalid(e.to_string())),
    };
    let text = String::from_utf8_lossy(&bytes).into_owned();
    let is_signed_document = path.extension().is_some_and(|e| e == "p7s");
    let (expected, kind) = if is_signed_document {
        ("MIME-Version", "an S/MIME signed document")
    } else {
        ("-----BEGIN ", "a PEM file")
    };
    if text.contains(expected) {
        Ok(text)
    } else {
        Err(invalid(format!("not {kind}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(vars: &[(&str, &str)], enclave_arg: Option<&str>) -> SecuritySettings {
        SecuritySettings::from_lookup(
            |name| {
                vars.iter()
                    .find(|(k, _)| *k == name)
                    .map(|(_, v)| v.to_string())
            },
            enclave_arg,
        )
    }

    fn keystore_with(enclave: &str, files: &[&str]) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        let folder = dir.path().join("enclaves").join(enclave);
        std::fs::create_dir_all(&folder).unwrap();
        for name in files {
            let body = if name.ends_with(".p7s") {
                "MIME-Version: 1.0\n"
            } else {
                "-----BEGIN CERTIFICATE-----\n"
            };
            std::fs::write(folder.join(name), body).unwrap();
        }
        dir
    }

    #[test]
    fn variables_are_read_as_rcl_reads_them() {
        let unset = settings(&[], None);
        assert!(!unset.enabled);
        assert_eq!(unset.strategy, SecurityStrategy::Permissive);
        assert_eq!(unset.enclave, "/");
        assert!(!settings(&[("ROS_SECURITY_ENABLE", "1")], None).enabled);
        assert!(!settings(&[("ROS_SECURITY_ENABLE", "True")], None).enabled);
        let set = settings(
            &[
                ("ROS_SECURITY_ENABLE", "true"),
                ("ROS_SECURITY_STRATEGY", "Enforce"),
                ("ROS_SECURITY_KEYSTORE", "/keys"),
            ],
            Some("/perception/itx"),
        );
        assert!(set.enabled);
        assert_eq!(set.strategy, SecurityStrategy::Enforce);
        assert_eq!(set.keystore.as_deref(), Some(Path::new("/keys")));
        assert_eq!(set.enclave, "/perception/itx");
        let overridden = settings(&[("ROS_SECURITY_ENCLAVE_OVERRIDE", "/other")], Some("/a"));
        assert_eq!(overridden.enclave, "/other");
        assert_eq!(
            settings(&[("ROS_SECURITY_STRATEGY", "enforce")], None).strategy,
            SecurityStrategy::Permissive,
            "rcl matches `Enforce` exactly"
        );
    }

    #[test]
    fn disabled_security_reads_nothing() {
        let s = settings(&[("ROS_SECURITY_KEYSTORE", "/nonexistent")], None);
        assert!(s.resolve().unwrap().is_none());
    }

    #[test]
    fn enclave_names_stay_inside_the_keystore() {
        for good in ["/", "/a", "/perception/itx_node", "/A1/b_2"] {
            validate_enclave_name(good).unwrap();
        }
        for bad in ["", "a", "/a/../b", "/a//b", "/a/", "/a b", "/../x", "/a/."] {
            assert!(
                matches!(
                    validate_enclave_name(bad),
                    Err(SecurityError::BadEnclave(_))
                ),
                "{bad}"
            );
        }
    }

    fn enabled(keystore: &Path, strategy: &str, enclave: &str) -> SecuritySettings {
        settings(
            &[
                ("ROS_SECURITY_ENABLE", "true"),
                ("ROS_SECURITY_STRATEGY", strategy),
                ("ROS_SECURITY_KEYSTORE", keystore.to_str().unwrap()),
            ],
            Some(enclave),
        )
    }

    #[test]
    fn the_enclave_check_names_what_is_missing_or_invalid() {
        let no_keystore = settings(&[("ROS_SECURITY_ENABLE", "true")], None);
        assert!(matches!(
            no_keystore.find_enclave(),
            Err(SecurityError::NoKeystore)
        ));

        let keystore = keystore_with("node", &ENCLAVE_FILES[..5]);
        let err = enabled(keystore.path(), "Enforce", "/elsewhere")
            .find_enclave()
            .unwrap_err();
        assert!(
            matches!(err, SecurityError::NoEnclaveFolder { .. }),
            "{err}"
        );
        assert!(err.to_string().contains("elsewhere"), "{err}");

        let node = enabled(keystore.path(), "Enforce", "/node");
        match node.find_enclave().unwrap_err() {
            SecurityError::MissingFile(path) => assert!(path.ends_with("node/permissions.p7s")),
            other => panic!("expected the missing permissions.p7s, got {other}"),
        }

        let permissions = keystore.path().join("enclaves/node/permissions.p7s");
        std::fs::write(&permissions, "<permissions/>").unwrap();
        let err = node.find_enclave().unwrap_err();
        assert!(
            err.to_string()
                .contains("permissions.p7s is not valid: not an S/MIME signed document"),
            "{err}"
        );

        std::fs::write(&permissions, vec![b'M'; MAX_FILE_BYTES as usize + 1]).unwrap();
        let err = node.find_enclave().unwrap_err();
        assert!(err.to_string().contains("more than the"), "{err}");

        std::fs::write(&permissions, "MIME-Version: 1.0\n").unwrap();
        assert_eq!(
            node.find_enclave().unwrap(),
            keystore.path().join("enclaves/node")
        );
    }

    #[cfg(feature = "security")]
    #[test]
    fn enforce_refuses_and_permissive_falls_back_only_when_files_are_missing() {
        let keystore = keystore_with("node", &ENCLAVE_FILES[..2]);
        let enforce = enabled(keystore.path(), "Enforce", "/node");
        let permissive = enabled(keystore.path(), "Permissive", "/node");
        assert!(matches!(
            enforce.resolve(),
            Err(SecurityError::MissingFile(_))
        ));
        assert!(permissive.resolve().unwrap().is_none());
        let elsewhere = enabled(keystore.path(), "Permissive", "/nowhere");
        assert!(elsewhere.resolve().unwrap().is_none());

        let folder = keystore.path().join("enclaves/node");
        for name in &ENCLAVE_FILES[2..] {
            std::fs::write(folder.join(name), "garbage").unwrap();
        }
        assert!(matches!(
            permissive.resolve(),
            Err(SecurityError::InvalidFile { .. })
        ));
        let complete = keystore_with("node", &ENCLAVE_FILES);
        assert_eq!(
            enabled(complete.path(), "Enforce", "/node")
                .resolve()
                .unwrap(),
            Some(complete.path().join("enclaves/node"))
        );
    }

    #[cfg(not(feature = "security"))]
    #[test]
    fn a_build_without_security_refuses_enforce_and_warns_otherwise() {
        let keystore = keystore_with("node", &ENCLAVE_FILES);
        let err = enabled(keystore.path(), "Enforce", "/node")
            .resolve()
            .unwrap_err();
        assert!(matches!(err, SecurityError::NotBuilt), "{err}");
        assert!(err.to_string().contains("--features security"), "{err}");
        assert!(enabled(keystore.path(), "Permissive", "/node")
            .resolve()
            .unwrap()
            .is_none());
    }
}
