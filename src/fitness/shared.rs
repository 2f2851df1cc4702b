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
