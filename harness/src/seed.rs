//! Seed derivation. Every random draw in the harness comes from a seed derived from (run seed, task,
//! episode, and where relevant camera and step), so outcomes do not depend on worker count or order.
//! SplitMix64 over a stable byte encoding: unlike std's hashers it is fixed forever.

/// One SplitMix64 mixing round.
pub fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A part of a seed's derivation path.
pub enum Part<'a> {
    Str(&'a str),
    U64(u64),
}

/// Derives a child seed from a parent seed and a path of labels and numbers.
pub fn derive(parent: u64, path: &[Part<'_>]) -> u64 {
    let mut h = mix(parent);
    for p in path {
        match p {
            Part::Str(s) => {
                for chunk in s.as_bytes().chunks(8) {
                    let mut b = [0u8; 8];
                    b[..chunk.len()].copy_from_slice(chunk);
                    h = mix(h ^ u64::from_le_bytes(b));
                }
                h = mix(h ^ s.len() as u64 ^ 0xA5A5_0000);
            }
            Part::U64(v) => h = mix(h ^ mix(*v ^ 0x5A5A)),
        }
    }
    h
}

/// The seed of one episode: depends only on (run seed, task, episode index).
pub fn episode_seed(run_seed: u64, task: &str, episode: u64) -> u64 {
    derive(run_seed, &[Part::Str("episode"), Part::Str(task), Part::U64(episode)])
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn seeds_are_stable_and_distinct() {
        let a = episode_seed(0, "lift_ball", 0);
        assert_eq!(a, episode_seed(0, "lift_ball", 0));
        assert_ne!(a, episode_seed(0, "lift_ball", 1));
        assert_ne!(a, episode_seed(1, "lift_ball", 0));
        assert_ne!(a, episode_seed(0, "lift_tray", 0));
    }
}
