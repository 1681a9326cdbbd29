//! Frame sequences: turntables, output names from a pattern, and shards.
//!
//! A pattern holds one placeholder, `{}` or `{:0N}` (zero-padded to N digits), replaced by the
//! frame number: `out/frame-{:04}.png` → `out/frame-0007.png`. A shard `i/n` renders the frames
//! k with k mod n = i, so n independent processes (a Slurm array, a Kubernetes Indexed Job)
//! cover a sequence with no coordinator.

use std::path::PathBuf;

use crate::{Error, Result};

/// Which frames of a sequence this process renders.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard's index, 0-based.
    pub index: u32,
    /// How many shards share the sequence.
    pub count: u32,
}

impl Shard {
    /// Every frame.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `i/n` with 0 <= i < n.
    pub fn parse(s: &str) -> Result<Shard> {
        let bad = || Error::limit("shard", s, "i/n with 0 <= i < n, e.g. 0/4");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            i.trim().parse::<u32>().map_err(|_| bad())?,
            n.trim().parse::<u32>().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// This shard's frames of a sequence of `frames`.
    pub fn frames(self, frames: u32) -> impl Iterator<Item = u32> {
        (self.index..frames).step_by(self.count as usize)
    }
}

/// The path of frame `k` under `pattern`.
pub fn frame_path(pattern: &str, k: u32) -> Result<PathBuf> {
    let start = pattern
        .find('{')
        .ok_or_else(|| Error::limit("output pattern", pattern, "one {} or {:0N} placeholder"))?;
    let end = start
        + pattern[start..]
            .find('}')
            .ok_or_else(|| Error::limit("output pattern", pattern, "a closing }"))?;
    let spec = &pattern[start + 1..end];
    let number = match spec {
        "" => k.to_string(),
        s if s.starts_with(":0") => {
            let width: usize = s[2..]
                .parse()
                .map_err(|_| Error::limit("output pattern", pattern, "{:0N} with N digits"))?;
            format!("{k:0width$}")
        }
        _ => return Err(Error::limit("output pattern", pattern, "{} or {:0N}")),
    };
    if pattern[end + 1..].contains('{') {
        return Err(Error::limit("output pattern", pattern, "exactly one placeholder"));
    }
    Ok(PathBuf::from(format!(
        "{}{number}{}",
        &pattern[..start],
        &pattern[end + 1..]
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_and_shards() {
        assert_eq!(
            frame_path("out/frame-{:04}.png", 7).unwrap(),
            PathBuf::from("out/frame-0007.png")
        );
        assert_eq!(frame_path("f{}.png", 12).unwrap(), PathBuf::from("f12.png"));
        assert!(frame_path("plain.png", 1).is_err());
        assert!(frame_path("{}{}.png", 1).is_err());
        assert!(frame_path("{:x}.png", 1).is_err());
        let s = Shard::parse("1/3").unwrap();
        assert_eq!(s.frames(8).collect::<Vec<_>>(), vec![1, 4, 7]);
        for bad in ["3/3", "1", "a/2", "0/0", "-1/2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        // The shards of a sequence cover it exactly once.
        let mut all: Vec<u32> = (0..4).flat_map(|i| Shard { index: i, count: 4 }.frames(10)).collect();
        all.sort();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
    }
}
