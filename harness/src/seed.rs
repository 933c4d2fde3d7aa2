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
    derive(
        run_seed,
        &[Part::Str("episode"), Part::Str(task), Part::U64(episode)],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seeds are part of every published result: episode i of a run must get the same seed forever. These
    /// values were read from episodes.jsonl of runs made before this module moved (run seed 4711); any
    /// change to the derivation breaks them.
    #[test]
    fn episode_seeds_are_pinned() {
        assert_eq!(episode_seed(4711, "push_box", 0), 15182695863715064872);
        assert_eq!(episode_seed(4711, "push_box", 1), 1880974717660573826);
        assert_eq!(episode_seed(4711, "lift_ball", 0), 14718109833071372391);
        assert_eq!(episode_seed(4711, "lift_ball", 1), 9934808379003753650);
    }

    #[test]
    fn every_part_of_the_path_changes_the_seed() {
        let a = episode_seed(0, "lift_ball", 0);
        for other in [
            episode_seed(0, "lift_ball", 1),
            episode_seed(1, "lift_ball", 0),
            episode_seed(0, "lift_tray", 0),
            derive(0, &[Part::Str("episode"), Part::Str("lift_ball")]),
        ] {
            assert_ne!(a, other);
        }
        // Strings are length-delimited: "ab" + "c" is not "a" + "bc".
        assert_ne!(
            derive(0, &[Part::Str("ab"), Part::Str("c")]),
            derive(0, &[Part::Str("a"), Part::Str("bc")])
        );
    }
}
