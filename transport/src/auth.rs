//! Message authentication for transports that cross a network (cargo
//! feature `zenoh`): every message carries an HMAC-SHA256 tag under the
//! run's key, with the sender's id and a counter, so a message from
//! someone without the key, or a replayed one, is dropped and never
//! applied.
//!
//! A sealed message is `payload ‖ sender (8 bytes) ‖ counter (8) ‖ tag
//! (32)`, all integers little-endian; the tag covers the run id, the
//! channel name, the sender, the counter and the payload, so a message
//! cannot be moved to another run or channel either. A receiver accepts a
//! sender's counter on a channel only if it is above the last one it
//! accepted from that sender there (messages of one publisher arrive in
//! order). The key never travels: the coordinator and its workers read it
//! from a file (`--key-file`) or, for workers a local coordinator starts,
//! from [`KEY_ENV`].
//!
//! What this protects: integrity and who may take part (a process without
//! the key can neither send nor replay a message that is applied). What it
//! does not: confidentiality (payloads travel in clear unless Zenoh's TLS
//! is configured), nor a flood of junk (each is dropped and logged, at a
//! cost).

use std::collections::HashMap;
use std::io::Write;
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

use hmac::{Hmac, KeyInit, Mac};
use sha2::Sha256;

/// The environment variable that hands a run's key (64 hex digits) to the
/// workers a coordinator starts.
pub const KEY_ENV: &str = "FUZZY_IRL_RUN_KEY";

/// Bytes a sealed message has beyond its payload.
pub const SEAL_BYTES: usize = 8 + 8 + 32;

/// Errors of keys and sealed messages.
#[derive(Debug, thiserror::Error)]
pub enum AuthError {
    /// The key file could not be read or written.
    #[error("{path}: {why}")]
    KeyFile {
        /// The file.
        path: String,
        /// What went wrong.
        why: String,
    },
    /// A key's text is not 64 hex digits.
    #[error("expected a key of 64 hex digits")]
    BadKey,
    /// No random bytes for a key or a sender id.
    #[error("no randomness from the system: {0}")]
    Random(String),
    /// A message shorter than its seal.
    #[error("{0} bytes, shorter than a seal")]
    Short(usize),
    /// The tag does not match: another key, another run or channel, or
    /// altered bytes.
    #[error("bad tag (another key, run or channel, or altered)")]
    BadTag,
    /// A counter not above the last one accepted from that sender.
    #[error("replayed (counter {counter} of sender {sender:016x}, last {last})")]
    Replayed {
        /// The sender.
        sender: u64,
        /// Its counter in this message.
        counter: u64,
        /// The last one accepted.
        last: u64,
    },
}

/// A run's 256-bit key.
#[derive(Clone, PartialEq, Eq)]
pub struct RunKey([u8; 32]);

impl std::fmt::Debug for RunKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("RunKey(…)")
    }
}

fn random<const N: usize>() -> Result<[u8; N], AuthError> {
    let mut b = [0u8; N];
    getrandom::fill(&mut b).map_err(|e| AuthError::Random(e.to_string()))?;
    Ok(b)
}

impl RunKey {
    /// A fresh random key.
    pub fn generate() -> Result<Self, AuthError> {
        random().map(Self)
    }

    /// The key as 64 lowercase hex digits.
    pub fn to_hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// A key from 64 hex digits (surrounding whitespace ignored).
    pub fn from_hex(text: &str) -> Result<Self, AuthError> {
        let t = text.trim();
        if t.len() != 64 || !t.is_ascii() {
            return Err(AuthError::BadKey);
        }
        let mut k = [0u8; 32];
        for (i, b) in k.iter_mut().enumerate() {
            *b = u8::from_str_radix(&t[2 * i..2 * i + 2], 16).map_err(|_| AuthError::BadKey)?;
        }
        Ok(Self(k))
    }

    /// The key in `path`.
    pub fn load(path: &Path) -> Result<Self, AuthError> {
        let err = |why: String| AuthError::KeyFile {
            path: path.display().to_string(),
            why,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        Self::from_hex(&text).map_err(|e| err(e.to_string()))
    }

    /// The key in `path`, or a fresh one written there (mode 0600, whole
    /// or not at all) when the file does not exist; true if created.
    pub fn load_or_create(path: &Path) -> Result<(Self, bool), AuthError> {
        use std::os::unix::fs::OpenOptionsExt;
        if path.exists() {
            return Self::load(path).map(|k| (k, false));
        }
        let err = |why: String| AuthError::KeyFile {
            path: path.display().to_string(),
            why,
        };
        let key = Self::generate()?;
        let tmp = path.with_extension(format!("tmp{}", std::process::id()));
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .open(&tmp)
            .map_err(|e| err(format!("cannot create {}: {e}", tmp.display())))?;
        let written = f
            .write_all(format!("{}\n", key.to_hex()).as_bytes())
            .and_then(|()| f.sync_all());
        drop(f);
        // A hard link never replaces a key another process made meanwhile.
        let linked = written.and_then(|()| std::fs::hard_link(&tmp, path));
        let _ = std::fs::remove_file(&tmp);
        match linked {
            Ok(()) => Ok((key, true)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                Self::load(path).map(|k| (k, false))
            }
            Err(e) => Err(err(e.to_string())),
        }
    }

    fn mac(&self, run_id: &str, channel: &str) -> Hmac<Sha256> {
        // Any key length is valid for HMAC.
        let mut mac = <Hmac<Sha256> as KeyInit>::new_from_slice(&self.0)
            .unwrap_or_else(|_| unreachable!("HMAC takes keys of any length"));
        mac.update(&(run_id.len() as u64).to_le_bytes());
        mac.update(run_id.as_bytes());
        mac.update(&(channel.len() as u64).to_le_bytes());
        mac.update(channel.as_bytes());
        mac
    }
}

/// One process's sealing and opening of a run's messages.
#[derive(Debug)]
pub struct Seal {
    key: RunKey,
    run_id: String,
    sender: u64,
    counter: AtomicU64,
    /// Per (sender, channel), the last counter accepted.
    seen: Mutex<HashMap<(u64, String), u64>>,
}

impl Seal {
    /// Seals and opens run `run_id`'s messages under `key`, as a sender
    /// with a fresh random id.
    pub fn new(key: RunKey, run_id: &str) -> Result<Self, AuthError> {
        Ok(Self {
            key,
            run_id: run_id.to_string(),
            sender: u64::from_le_bytes(random()?),
            counter: AtomicU64::new(0),
            seen: Mutex::default(),
        })
    }

    /// `payload` sealed for `channel`.
    pub fn seal(&self, channel: &str, payload: &[u8]) -> Vec<u8> {
        let counter = self.counter.fetch_add(1, Ordering::Relaxed) + 1;
        let mut out = Vec::with_capacity(payload.len() + SEAL_BYTES);
        out.extend_from_slice(payload);
        out.extend_from_slice(&self.sender.to_le_bytes());
        out.extend_from_slice(&counter.to_le_bytes());
        let mut mac = self.key.mac(&self.run_id, channel);
        mac.update(&out);
        out.extend_from_slice(&mac.finalize().into_bytes());
        out
    }

    /// The payload of a message sealed for `channel` under this run's key,
    /// if its tag is right and it is not a replay.
    pub fn open<'a>(&self, channel: &str, sealed: &'a [u8]) -> Result<&'a [u8], AuthError> {
        let n = sealed.len();
        if n < SEAL_BYTES {
            return Err(AuthError::Short(n));
        }
        let (signed, tag) = sealed.split_at(n - 32);
        let mut mac = self.key.mac(&self.run_id, channel);
        mac.update(signed);
        mac.verify_slice(tag).map_err(|_| AuthError::BadTag)?;
        let (payload, ids) = signed.split_at(signed.len() - 16);
        let word = |b: &[u8]| {
            let mut w = [0u8; 8];
            w.copy_from_slice(b);
            u64::from_le_bytes(w)
        };
        let (sender, counter) = (word(&ids[..8]), word(&ids[8..]));
        let mut seen = self.seen.lock().unwrap_or_else(|p| p.into_inner());
        let last = seen.entry((sender, channel.to_string())).or_insert(0);
        if counter <= *last {
            return Err(AuthError::Replayed {
                sender,
                counter,
                last: *last,
            });
        }
        *last = counter;
        Ok(payload)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(b: u8) -> RunKey {
        RunKey([b; 32])
    }

    #[test]
    fn a_sealed_message_opens_once_and_only_under_its_key_run_and_channel() {
        let a = Seal::new(key(1), "run").unwrap();
        let b = Seal::new(key(1), "run").unwrap();
        let m = a.seal("coord", b"hello");
        assert_eq!(b.open("coord", &m).unwrap(), b"hello");
        assert!(matches!(
            b.open("coord", &m),
            Err(AuthError::Replayed { .. })
        ));
        let m2 = a.seal("coord", b"again");
        assert_eq!(b.open("coord", &m2).unwrap(), b"again");
        // An older message after a newer one is a replay too.
        let (m3, m4) = (a.seal("coord", b"3"), a.seal("coord", b"4"));
        assert!(b.open("coord", &m4).is_ok());
        assert!(matches!(
            b.open("coord", &m3),
            Err(AuthError::Replayed { .. })
        ));
        let fresh = a.seal("coord", b"x");
        let other_key = Seal::new(key(2), "run").unwrap();
        assert!(matches!(
            other_key.open("coord", &fresh),
            Err(AuthError::BadTag)
        ));
        let other_run = Seal::new(key(1), "run2").unwrap();
        assert!(matches!(
            other_run.open("coord", &fresh),
            Err(AuthError::BadTag)
        ));
        assert!(matches!(b.open("result", &fresh), Err(AuthError::BadTag)));
        for i in 0..fresh.len() {
            let mut bad = fresh.clone();
            bad[i] ^= 1;
            assert!(
                matches!(b.open("coord", &bad), Err(AuthError::BadTag)),
                "byte {i}"
            );
        }
        assert!(matches!(
            b.open("coord", &fresh[..10]),
            Err(AuthError::Short(10))
        ));
        assert_eq!(b.open("coord", &fresh).unwrap(), b"x");
    }

    #[test]
    fn a_key_file_is_created_once_with_mode_0600_and_read_back() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.key");
        let (k1, created) = RunKey::load_or_create(&path).unwrap();
        assert!(created);
        let mode = std::fs::metadata(&path).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o600);
        let (k2, created) = RunKey::load_or_create(&path).unwrap();
        assert!(!created);
        assert_eq!(k1, k2);
        assert_eq!(RunKey::from_hex(&k1.to_hex()).unwrap(), k1);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        std::fs::write(&path, "not a key").unwrap();
        let e = RunKey::load(&path).unwrap_err().to_string();
        assert!(e.contains("run.key") && e.contains("64 hex digits"), "{e}");
        assert!(RunKey::load(&dir.path().join("missing")).is_err());
        assert!(RunKey::from_hex(&"g".repeat(64)).is_err());
    }
}
