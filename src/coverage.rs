//! The covered-example mask of the IRL loop (paper, section 3: penalisation
//! marks the examples a committed rule covers).

use serde::{Deserialize, Serialize};

/// A bit per example: set when a rule of the final rule base covers it.
/// Bits are only ever set, never cleared.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(into = "MaskRepr", try_from = "MaskRepr")]
pub struct CoverageMask {
    len: usize,
    count: usize,
    words: Vec<u64>,
}

/// Serialised form: length and words; decoding checks they agree.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct MaskRepr {
    len: usize,
    words: Vec<u64>,
}

impl From<CoverageMask> for MaskRepr {
    fn from(m: CoverageMask) -> Self {
        Self {
            len: m.len,
            words: m.words,
        }
    }
}

impl TryFrom<MaskRepr> for CoverageMask {
    type Error = String;
    fn try_from(r: MaskRepr) -> Result<Self, Self::Error> {
        let n = r.words.len();
        CoverageMask::from_words(r.len, r.words)
            .ok_or_else(|| format!("coverage mask of {} examples does not fit {n} words", r.len))
    }
}

impl CoverageMask {
    /// A mask of `len` examples, none covered.
    pub fn new(len: usize) -> Self {
        Self {
            len,
            count: 0,
            words: vec![0; len.div_ceil(64)],
        }
    }

    /// Rebuilds a mask from its words; fails when the words do not fit `len`.
    pub fn from_words(len: usize, words: Vec<u64>) -> Option<Self> {
        if words.len() != len.div_ceil(64) {
            return None;
        }
        if !len.is_multiple_of(64) {
            let last = words.last().copied().unwrap_or(0);
            if last >> (len % 64) != 0 {
                return None;
            }
        }
        let count = words.iter().map(|w| w.count_ones() as usize).sum();
        Some(Self { len, count, words })
    }

    /// Number of examples.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True for a mask of no examples.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Number of covered examples.
    pub fn covered(&self) -> usize {
        self.count
    }

    /// True when every example is covered.
    pub fn is_complete(&self) -> bool {
        self.count == self.len
    }

    /// Whether example `l` is covered.
    pub fn is_covered(&self, l: usize) -> bool {
        self.words[l / 64] >> (l % 64) & 1 == 1
    }

    /// Marks example `l`; returns true if it was not covered before.
    pub fn cover(&mut self, l: usize) -> bool {
        let (w, b) = (l / 64, l % 64);
        let was = self.words[w] >> b & 1 == 1;
        self.words[w] |= 1 << b;
        if !was {
            self.count += 1;
        }
        !was
    }

    /// The raw words (64 examples each, example `l` at bit `l % 64` of word `l / 64`).
    pub fn words(&self) -> &[u64] {
        &self.words
    }

    /// The first uncovered example, if any.
    pub fn first_uncovered(&self) -> Option<usize> {
        self.words
            .iter()
            .enumerate()
            .find(|&(_, &w)| w != u64::MAX)
            .map(|(i, &w)| 64 * i + (!w).trailing_zeros() as usize)
            .filter(|&l| l < self.len)
    }

    /// Indices of the uncovered examples, in increasing order.
    pub fn uncovered(&self) -> Vec<u32> {
        let mut out = Vec::with_capacity(self.len - self.count);
        for (w, &word) in self.words.iter().enumerate() {
            // Bits past `len` in the last word are zero: mask them out.
            let valid_bits = (self.len - 64 * w).min(64);
            let mut free = !word & (u64::MAX >> (64 - valid_bits));
            while free != 0 {
                out.push((64 * w) as u32 + free.trailing_zeros());
                free &= free - 1;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn mask_only_grows(len in 1usize..500, marks in proptest::collection::vec(0usize..500, 0..200)) {
            let mut m = CoverageMask::new(len);
            let mut before = m.clone();
            for l in marks.into_iter().filter(|&l| l < len) {
                m.cover(l);
                prop_assert!(m.is_covered(l));
                prop_assert!(m.covered() >= before.covered());
                for i in 0..len {
                    prop_assert!(!before.is_covered(i) || m.is_covered(i));
                }
                before = m.clone();
            }
            prop_assert_eq!(m.uncovered().len(), len - m.covered());
            let by_definition: Vec<u32> =
                (0..len).filter(|&l| !m.is_covered(l)).map(|l| l as u32).collect();
            prop_assert_eq!(&m.uncovered(), &by_definition);
            prop_assert_eq!(m.first_uncovered(), by_definition.first().map(|&l| l as usize));
            let back = CoverageMask::from_words(len, m.words().to_vec()).unwrap();
            prop_assert_eq!(back, m);
        }
    }

    #[test]
    fn from_words_rejects_bits_past_the_end() {
        assert!(CoverageMask::from_words(3, vec![0b1000]).is_none());
        assert!(CoverageMask::from_words(3, vec![0b111]).is_some());
        assert!(CoverageMask::from_words(65, vec![0]).is_none());
    }
}
