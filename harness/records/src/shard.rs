//! `--shard K/N`: a run's share of the episode indices. Shards count from 1 (`1/N` … `N/N`, as SLURM's
//! `--array=1-N` numbers its tasks), and the assignment is fixed: episode *i* belongs to shard
//! `(i mod N) + 1`. A shard changes nothing else (seeds, variations), so its episodes are the same episodes
//! of an unsharded run of the same configuration.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Shard {
    /// K, from 1.
    pub index: u64,
    /// N, at least 1.
    pub count: u64,
}

impl Shard {
    /// Parses `K/N` (1 ≤ K ≤ N); errors say what is wrong and give the valid form.
    pub fn parse(s: &str) -> Result<Shard, String> {
        let form = "expected K/N, shard K of N counted from 1 (e.g. 1/4 … 4/4)";
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("--shard `{s}`: {form}"))?;
        let num = |t: &str| {
            t.trim()
                .parse::<u64>()
                .map_err(|_| format!("--shard `{s}`: `{t}` is not a whole number; {form}"))
        };
        let (index, count) = (num(k)?, num(n)?);
        if count == 0 {
            return Err(format!("--shard `{s}`: N must be at least 1"));
        }
        if index == 0 {
            return Err(format!(
                "--shard `{s}`: shards count from 1 (1/{count} … {count}/{count})"
            ));
        }
        if index > count {
            return Err(format!("--shard `{s}`: K ({index}) must be at most N ({count})"));
        }
        Ok(Shard { index, count })
    }

    /// Whether episode `episode` is this shard's: `episode mod N == K − 1`.
    pub fn contains(&self, episode: u64) -> bool {
        episode % self.count == self.index - 1
    }

    /// This shard's episodes among `0..episodes`, in order.
    pub fn episodes(&self, episodes: u64) -> impl Iterator<Item = u64> {
        (self.index - 1..episodes).step_by(self.count as usize)
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        Shard::parse(s)
    }
}

/// Written as `"K/N"` in config.json and summary.json.
impl Serialize for Shard {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Shard {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Shard, D::Error> {
        let s = String::deserialize(d)?;
        Shard::parse(&s).map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_accepts_k_of_n_and_names_every_mistake() {
        assert_eq!(Shard::parse("2/3").unwrap(), Shard { index: 2, count: 3 });
        assert_eq!(Shard::parse(" 1 / 1 ").unwrap(), Shard { index: 1, count: 1 });
        for (bad, says) in [
            ("3", "expected K/N"),
            ("a/3", "`a` is not a whole number"),
            ("1/", "`` is not a whole number"),
            ("-1/3", "not a whole number"),
            ("1/0", "N must be at least 1"),
            ("0/3", "count from 1"),
            ("4/3", "K (4) must be at most N (3)"),
        ] {
            let e = Shard::parse(bad).unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    #[test]
    fn shards_partition_the_episodes_by_index_mod_n() {
        let shards: Vec<Shard> = (1..=3).map(|k| Shard { index: k, count: 3 }).collect();
        assert_eq!(shards[0].episodes(8).collect::<Vec<_>>(), vec![0, 3, 6]);
        assert_eq!(shards[1].episodes(8).collect::<Vec<_>>(), vec![1, 4, 7]);
        assert_eq!(shards[2].episodes(8).collect::<Vec<_>>(), vec![2, 5]);
        for i in 0..100 {
            assert_eq!(shards.iter().filter(|s| s.contains(i)).count(), 1, "episode {i}");
            assert!(shards[(i % 3) as usize].contains(i));
        }
        assert_eq!(Shard { index: 3, count: 3 }.episodes(2).count(), 0);
        let s = Shard { index: 2, count: 5 };
        assert_eq!(serde_json::to_string(&s).unwrap(), "\"2/5\"");
        assert_eq!(serde_json::from_str::<Shard>("\"2/5\"").unwrap(), s);
        assert!(serde_json::from_str::<Shard>("\"6/5\"").is_err());
    }
}
