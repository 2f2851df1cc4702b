//! Derived random streams: every stream of a run comes from the one seed
//! of its configuration and two indices (e.g. round and island, or
//! environment and run), never from a stream shared across them.

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The stream for indices `(a, b)` under `seed`: SplitMix64 mixing of the
/// three into a Xoshiro256++ seed.
pub fn stream(seed: u64, a: u32, b: u32) -> Xoshiro256PlusPlus {
    let mut x = seed;
    for word in [u64::from(a), u64::from(b)] {
        x = splitmix64(x ^ splitmix64(word));
    }
    Xoshiro256PlusPlus::seed_from_u64(x)
}

/// The stream for a name and an index under `seed` (e.g. a map's name and
/// a run): the name's FNV-1a hash in place of the first index.
pub fn keyed_stream(seed: u64, key: &str, b: u32) -> Xoshiro256PlusPlus {
    let mut x = splitmix64(seed ^ splitmix64(fnv1a(key.as_bytes())));
    x = splitmix64(x ^ splitmix64(u64::from(b)));
    Xoshiro256PlusPlus::seed_from_u64(x)
}

// FNV-1a lives with the wire's digests, one function for both.
pub use crate::wire::fnv1a;

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_differ_by_every_index_and_repeat_for_the_same_ones() {
        let first = |s, a, b| stream(s, a, b).next_u64();
        assert_eq!(first(1, 2, 3), first(1, 2, 3));
        assert_ne!(first(1, 2, 3), first(2, 2, 3));
        assert_ne!(first(1, 2, 3), first(1, 3, 3));
        assert_ne!(first(1, 2, 3), first(1, 2, 4));
        assert_ne!(first(1, 2, 3), first(1, 3, 2));
        let keyed = |s, k, b| keyed_stream(s, k, b).next_u64();
        assert_eq!(keyed(1, "a", 3), keyed(1, "a", 3));
        assert_ne!(keyed(1, "a", 3), keyed(2, "a", 3));
        assert_ne!(keyed(1, "a", 3), keyed(1, "b", 3));
        assert_ne!(keyed(1, "a", 3), keyed(1, "a", 4));
    }
}
