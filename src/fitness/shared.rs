//! Score tables in a file, so worker processes on the coordinator's host
//! map them read-only instead of building their own: the coordinator
//! writes its evaluator's tables once (`Evaluator::write_tables_file`) and
//! maps them itself too (`Evaluator::from_tables_file`), so the pages are
//! held once, whatever the number of workers. Workers on other hosts get
//! the same bytes in the prepare message when they are small
//! (`Evaluator::tables_bytes`, only between little-endian hosts), or build
//! their own.
//!
//! Layout (native endianness for the cells: the file never leaves its
//! host, and its bytes are sent only by and to little-endian hosts): a header of
//! eight little-endian `u64` (magic, workload digest, evaluator kind,
//! examples, actions, table cells, SF bits, δ's bits), then `max_sf`
//! (`f64` per example), `best_action` (`u32` per example), padding to 8
//! bytes, and the table's cells (`u16` for `grid`, `u64` words for `scan`).

use std::fmt;
use std::marker::PhantomData;
use std::sync::Arc;

use memmap2::{Mmap, MmapMut};

use super::*;

/// The first eight bytes of a tables file.
pub(super) const MAGIC: u64 = u64::from_le_bytes(*b"FZIRLTB1");

/// Bytes of the header.
pub(super) const HEADER_BYTES: usize = 64;

/// Cells of a table: built in this process, a slice of a mapped file, or
/// a slice of a tables file this process is building in place.
pub(super) enum Cells<T> {
    /// Built here.
    Owned(Vec<T>),
    /// `len` cells from byte `offset` of a mapped tables file.
    Mapped {
        map: Arc<Mmap>,
        offset: usize,
        len: usize,
        cell: PhantomData<T>,
    },
    /// `len` cells from byte `offset` of a tables file mapped for writing
    /// while this process builds it ([`Cells::freeze`] then maps it
    /// read-only); the bytes before `offset` are the file's header.
    Writable {
        map: MmapMut,
        offset: usize,
        len: usize,
        cell: PhantomData<T>,
    },
}

impl<T: bytemuck::Pod> Cells<T> {
    /// The mapped cells at `offset`, if the file holds them there,
    /// aligned.
    pub(super) fn mapped(map: Arc<Mmap>, offset: usize, len: usize) -> Option<Self> {
        let end = offset.checked_add(len.checked_mul(size_of::<T>())?)?;
        bytemuck::try_cast_slice::<u8, T>(map.get(offset..end)?).ok()?;
        Some(Self::Mapped {
            map,
            offset,
            len,
            cell: PhantomData,
        })
    }

    /// The cells at `offset` of a map to build them in, if it holds them
    /// there, aligned.
    pub(super) fn writable(mut map: MmapMut, offset: usize, len: usize) -> Option<Self> {
        let end = offset.checked_add(len.checked_mul(size_of::<T>())?)?;
        bytemuck::try_cast_slice_mut::<u8, T>(map.get_mut(offset..end)?).ok()?;
        Some(Self::Writable {
            map,
            offset,
            len,
            cell: PhantomData,
        })
    }

    /// The bytes before the cells of a map being built (its header), or
    /// `None` for cells of another kind.
    pub(super) fn header_mut(&mut self) -> Option<&mut [u8]> {
        match self {
            Self::Writable { map, offset, .. } => Some(&mut map[..*offset]),
            _ => None,
        }
    }

    /// Cells being built, mapped read-only from now on (the same pages);
    /// other cells as they are.
    pub(super) fn freeze(self) -> std::io::Result<Self> {
        match self {
            Self::Writable {
                map, offset, len, ..
            } => Ok(Self::Mapped {
                map: Arc::new(map.make_read_only()?),
                offset,
                len,
                cell: PhantomData,
            }),
            other => Ok(other),
        }
    }

    /// A copy of the `len` cells at byte `offset` of `bytes`, if they hold
    /// them there (any alignment).
    pub(super) fn copied(bytes: &[u8], offset: usize, len: usize) -> Option<Self> {
        let end = offset.checked_add(len.checked_mul(size_of::<T>())?)?;
        Some(Self::Owned(bytemuck::pod_collect_to_vec(
            bytes.get(offset..end)?,
        )))
    }

    /// The cells (inlined: the evaluator's hot path reads them per
    /// evaluation).
    #[inline(always)]
    pub(super) fn as_slice(&self) -> &[T] {
        match self {
            Self::Owned(v) => v,
            // Checked in `mapped`: in bounds and aligned.
            Self::Mapped {
                map, offset, len, ..
            } => bytemuck::cast_slice(&map[*offset..*offset + len * size_of::<T>()]),
            // Checked in `writable`.
            Self::Writable {
                map, offset, len, ..
            } => bytemuck::cast_slice(&map[*offset..*offset + len * size_of::<T>()]),
        }
    }

    /// Whether the cells are read from a mapped file.
    #[cfg(test)]
    pub(super) fn is_mapped(&self) -> bool {
        matches!(self, Self::Mapped { .. })
    }

    /// The cells to fill: only a table built here can be written.
    pub(super) fn owned_mut(&mut self) -> Option<&mut [T]> {
        match self {
            Self::Owned(v) => Some(v),
            Self::Mapped { .. } => None,
            // Checked in `writable`.
            Self::Writable {
                map, offset, len, ..
            } => Some(bytemuck::cast_slice_mut(
                &mut map[*offset..*offset + *len * size_of::<T>()],
            )),
        }
    }
}

impl<T> fmt::Debug for Cells<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Owned(v) => write!(f, "Owned({} cells)", v.len()),
            Self::Mapped { len, .. } => write!(f, "Mapped({len} cells)"),
            Self::Writable { len, .. } => write!(f, "Writable({len} cells)"),
        }
    }
}

/// `n` rounded up to a multiple of 8.
pub(super) fn align8(n: usize) -> usize {
    n.div_ceil(8) * 8
}

/// Maps `file` for writing (a tables file this process builds in place).
pub(super) fn map_file_mut(file: &std::fs::File) -> std::io::Result<MmapMut> {
    // SAFETY: the file is this process's own, just created under a
    // temporary name no other process is told; nothing else maps or
    // truncates it while it is written, and it is renamed into place only
    // once it is whole.
    unsafe { MmapMut::map_mut(file) }
}

/// Maps `file` read-only.
pub(super) fn map_file(file: &std::fs::File) -> std::io::Result<Mmap> {
    // SAFETY: a tables file is written whole under a temporary name and
    // renamed into place before any process is told its name, and nothing
    // writes it afterwards (the coordinator only removes it at the end of
    // the run, which leaves existing maps valid). The map is read-only, and
    // every slice taken from it is bounds- and alignment-checked
    // (`Cells::mapped`).
    unsafe { Mmap::map(file) }
}

impl Evaluator {
    /// Writes the score table and the tables into `path` (a temporary
    /// file beside it, then a rename, so no reader sees half a file),
    /// tagged with `digest` (the workload's) for
    /// [`Self::from_tables_file`].
    pub fn write_tables_file(&self, path: &std::path::Path, digest: u64) -> std::io::Result<()> {
        let tmp = beside_as_tmp(path);
        let written = (|| {
            let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
            self.write_tables(&mut w, digest)?;
            w.into_inner()
                .map_err(std::io::IntoInnerError::into_error)?
                .sync_all()
        })();
        match written {
            Ok(()) => std::fs::rename(&tmp, path),
            Err(e) => {
                let _ = std::fs::remove_file(&tmp);
                Err(e)
            }
        }
    }

    /// The bytes of a tables file ([`Self::write_tables_file`]) for a
    /// worker on another host ([`Self::from_tables_bytes`]), if they are
    /// at most `max_bytes` and this host is little-endian (the cells are
    /// in native order); `None` otherwise (such a worker builds its own).
    pub fn tables_bytes(&self, digest: u64, max_bytes: usize) -> Option<Vec<u8>> {
        let (_, _, cells) = self.tables.file_shape();
        let len = self.cells_offset() + cells.len();
        if !cfg!(target_endian = "little") || len > max_bytes {
            return None;
        }
        let mut bytes = Vec::with_capacity(len);
        self.write_tables(&mut bytes, digest).ok()?;
        Some(bytes)
    }

    /// Writes the layout of a tables file ([`shared`]) into `w`.
    fn write_tables(&self, w: &mut impl std::io::Write, digest: u64) -> std::io::Result<()> {
        self.write_header(w, digest)?;
        w.write_all(self.tables.file_shape().2)
    }

    /// Byte offset of the cells in a tables file: the header and the
    /// score table (12 bytes per example), padded to 8.
    pub(super) fn cells_offset(&self) -> usize {
        shared::align8(shared::HEADER_BYTES + 12 * self.examples.len())
    }

    /// Writes a tables file's bytes before its cells into `w`: the
    /// header, the score table, the padding.
    pub(super) fn write_header(
        &self,
        w: &mut impl std::io::Write,
        digest: u64,
    ) -> std::io::Result<()> {
        let (n_ex, n_act) = (self.examples.len(), self.actions.len());
        let (kind, cells_len, _) = self.tables.file_shape();
        let header = [
            shared::MAGIC,
            digest,
            kind,
            n_ex as u64,
            n_act as u64,
            cells_len as u64,
            u64::from(self.table.sf_bits),
            self.table.delta.to_bits(),
        ];
        for h in header {
            w.write_all(&h.to_le_bytes())?;
        }
        w.write_all(bytemuck::cast_slice(&self.table.max_sf))?;
        w.write_all(bytemuck::cast_slice(&self.table.best_action))?;
        let at = shared::HEADER_BYTES + 12 * n_ex;
        w.write_all(&vec![0u8; self.cells_offset() - at])
    }

    /// The evaluator of `problem` with the tables of a file written by
    /// [`Self::write_tables_file`] for the same workload (`digest`),
    /// mapped read-only rather than built: a worker's prepare step. The
    /// file must match in every size, δ and the digest; a mismatch is an
    /// error (the caller builds its own tables instead).
    pub fn from_tables_file(
        problem: Arc<dyn Problem + Send + Sync>,
        delta: f64,
        kind: EvaluatorKind,
        path: &std::path::Path,
        digest: u64,
    ) -> Result<Self, FitnessError> {
        let bad = tables_file_error(path);
        let mut eval = Self::skeleton(problem, delta, kind)?;
        let file = std::fs::File::open(path).map_err(|e| bad(e.to_string()))?;
        let map = Arc::new(shared::map_file(&file).map_err(|e| bad(e.to_string()))?);
        let (at, len) = eval.read_score_table(&map, digest).map_err(bad)?;
        eval.tables
            .map_cells(map, at, len)
            .ok_or_else(|| bad("the table is cut short or misaligned".into()))?;
        Ok(eval)
    }

    /// [`Self::from_tables_file`] for the bytes of such a file, received
    /// from the coordinator ([`Self::tables_bytes`]): the evaluator owns a
    /// copy of the cells. Refused on a big-endian host.
    pub fn from_tables_bytes(
        problem: Arc<dyn Problem + Send + Sync>,
        delta: f64,
        kind: EvaluatorKind,
        bytes: &[u8],
        digest: u64,
    ) -> Result<Self, FitnessError> {
        let bad = |why: String| FitnessError::TablesFile {
            path: "<the coordinator's tables>".into(),
            why,
        };
        if !cfg!(target_endian = "little") {
            return Err(bad("this host is big-endian".into()));
        }
        let mut eval = Self::skeleton(problem, delta, kind)?;
        let (at, len) = eval.read_score_table(bytes, digest).map_err(bad)?;
        eval.tables
            .own_cells(bytes, at, len)
            .ok_or_else(|| bad("the table is cut short".into()))?;
        Ok(eval)
    }

    /// Checks the header of tables-file `bytes` against this evaluator
    /// and `digest`, and reads the score table; where the cells start and
    /// how many they are.
    fn read_score_table(&mut self, bytes: &[u8], digest: u64) -> Result<(usize, usize), String> {
        let word = |i: usize| -> Option<u64> {
            let b = bytes.get(8 * i..8 * i + 8)?;
            Some(u64::from_le_bytes(b.try_into().ok()?))
        };
        let header: Vec<u64> = (0..8).map_while(word).collect();
        if header.len() != 8 || header[0] != shared::MAGIC {
            return Err("not a fuzzy-irl tables file".into());
        }
        let (n_ex, n_act) = (self.examples.len(), self.actions.len());
        let (kind_code, cells_len, _) = self.tables.file_shape();
        let expected = [
            ("workload digest", digest),
            ("evaluator", kind_code),
            ("examples", n_ex as u64),
            ("actions", n_act as u64),
            ("table cells", cells_len as u64),
            ("SF bits", u64::from(self.table.sf_bits)),
            ("delta", self.table.delta.to_bits()),
        ];
        for (i, (what, want)) in expected.iter().enumerate() {
            if header[i + 1] != *want {
                return Err(format!("{what} is {}, this run's is {want}", header[i + 1]));
            }
        }
        let max_at = shared::HEADER_BYTES;
        let best_at = max_at + 8 * n_ex;
        let cells_at = self.cells_offset();
        let read = |at: usize, len: usize| {
            bytes
                .get(at..at + len)
                .ok_or_else(|| format!("shorter than its {cells_at}-byte score table"))
        };
        // Copied (not cast): received bytes need not be aligned.
        self.table.max_sf = bytemuck::pod_collect_to_vec(read(max_at, 8 * n_ex)?);
        self.table.best_action = bytemuck::pod_collect_to_vec(read(best_at, 4 * n_ex)?);
        if self.table.best_action.iter().any(|&a| a as usize >= n_act) {
            return Err("a best action beyond the action grid".into());
        }
        Ok((cells_at, cells_len))
    }
}
