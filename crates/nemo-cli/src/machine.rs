//! The CPU a benchmark ran on, as `lscpu` would name it: model, the kernel path nemo chose,
//! and the cache sizes. Every number in BENCHMARKS.md carries these (issue 22: the same bench
//! reads 1.05× its floor on one machine and 2× on another).

use nemo_core::tensor::kernels::Path;
use serde_json::json;

/// What `nemo bench` prints and writes about the machine.
#[derive(Debug, Clone)]
pub struct Machine {
    pub model: String,
    pub path: Path,
    /// Per instance (per core for L1 and L2 on most CPUs; per complex for L3), bytes; `None`
    /// where the OS does not say.
    pub l1d_bytes: Option<usize>,
    pub l2_bytes: Option<usize>,
    pub l3_bytes: Option<usize>,
}

/// Bytes an eviction or DRAM buffer assumes the last-level cache has where the OS does not
/// say: larger than any desktop or server L3 per complex today.
const UNKNOWN_LLC_BYTES: usize = 64 << 20;

impl Machine {
    pub fn detect() -> Self {
        let caches = read_caches();
        Self {
            model: cpu_model().unwrap_or_else(|| "unknown CPU".into()),
            path: Path::detect(),
            l1d_bytes: caches.0,
            l2_bytes: caches.1,
            l3_bytes: caches.2,
        }
    }

    /// The largest cache (L3, else L2), or a generous guess.
    pub fn last_level_bytes(&self) -> usize {
        self.l3_bytes.or(self.l2_bytes).unwrap_or(UNKNOWN_LLC_BYTES)
    }

    pub fn to_json(&self) -> serde_json::Value {
        json!({
            "model": self.model, "kernels": format!("{:?}", self.path), "arch": std::env::consts::ARCH,
            "l1d_bytes": self.l1d_bytes, "l2_bytes": self.l2_bytes, "l3_bytes": self.l3_bytes,
        })
    }
}

impl std::fmt::Display for Machine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let size = |b: Option<usize>| match b {
            Some(b) if b >= 1 << 20 => format!("{} MiB", b >> 20),
            Some(b) => format!("{} KiB", b >> 10),
            None => "?".into(),
        };
        write!(
            f,
            "{} ({}, {:?} kernels; L1d {}, L2 {}, L3 {} per instance)",
            self.model,
            std::env::consts::ARCH,
            self.path,
            size(self.l1d_bytes),
            size(self.l2_bytes),
            size(self.l3_bytes)
        )
    }
}

/// `model name` from /proc/cpuinfo (Linux); `None` elsewhere.
fn cpu_model() -> Option<String> {
    let info = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    info.lines()
        .find_map(|l| l.strip_prefix("model name").and_then(|r| r.split_once(':')).map(|(_, v)| v.trim().to_string()))
}

/// (L1d, L2, L3) of CPU 0 from sysfs (Linux); `None`s elsewhere.
fn read_caches() -> (Option<usize>, Option<usize>, Option<usize>) {
    let mut out = (None, None, None);
    for index in 0..8 {
        let dir = format!("/sys/devices/system/cpu/cpu0/cache/index{index}");
        let read = |name: &str| std::fs::read_to_string(format!("{dir}/{name}")).ok().map(|s| s.trim().to_string());
        let (Some(level), Some(kind), Some(size)) = (read("level"), read("type"), read("size")) else { continue };
        let Some(bytes) = parse_size(&size) else { continue };
        match (level.as_str(), kind.as_str()) {
            ("1", "Data") => out.0 = Some(bytes),
            ("2", _) => out.1 = Some(bytes),
            ("3", _) => out.2 = Some(bytes),
            _ => {}
        }
    }
    out
}

/// sysfs sizes: "32K", "512K", "32768K", "32M".
fn parse_size(s: &str) -> Option<usize> {
    let (digits, unit) = s.split_at(s.find(|c: char| !c.is_ascii_digit()).unwrap_or(s.len()));
    let n: usize = digits.parse().ok()?;
    match unit {
        "" => Some(n),
        "K" => Some(n << 10),
        "M" => Some(n << 20),
        "G" => Some(n << 30),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sysfs_sizes_parse() {
        assert_eq!(parse_size("32K"), Some(32 << 10));
        assert_eq!(parse_size("32768K"), Some(32 << 20));
        assert_eq!(parse_size("8M"), Some(8 << 20));
        assert_eq!(parse_size("123"), Some(123));
        assert_eq!(parse_size("12Q"), None);
        assert_eq!(parse_size(""), None);
    }
}
