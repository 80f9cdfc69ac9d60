//! The memory a computation may use, and the one way work that would not fit is refused: before the
//! allocation, with the sizes, as a typed error (never an abort of the interpreter).

use crate::error::{HbrError, Result};

/// `MemAvailable` of /proc/meminfo in bytes (None where there is no such file).
pub fn available_bytes() -> Option<usize> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: usize = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Free memory in bytes as the kernel's `sysinfo` counts it (`freeram`; page cache not included, so
/// at most what MemAvailable says plus the kernel's reserve), None off Linux. One system call, where
/// reading /proc/meminfo costs 15–30 µs: a pass of a few milliseconds checks its histories this way.
pub fn free_bytes() -> Option<usize> {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: sysinfo writes the struct it is given; a zeroed one is a valid start.
        let mut info: libc::sysinfo = unsafe { std::mem::zeroed() };
        if unsafe { libc::sysinfo(&mut info) } == 0 {
            return usize::try_from(info.freeram as u64)
                .ok()?
                .checked_mul(info.mem_unit.max(1) as usize);
        }
    }
    None
}

/// Err([`HbrError::Memory`]) when `need` bytes would not fit in the available memory
/// ([`Budget::available`], the message of [`Budget::check`]). A need of at most half the free memory
/// ([`free_bytes`]) fits whatever MemAvailable says, and is let through without reading it.
pub fn check_available(what: &str, need: usize, remedy: &str) -> Result<()> {
    if free_bytes().is_some_and(|free| need <= free / 2) {
        return Ok(());
    }
    Budget::available().check(what, need, remedy)
}

/// Bytes a computation may use, and where that number comes from (for the message).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    pub bytes: usize,
    pub source: &'static str,
}

impl Budget {
    /// `limit` when given, else MemAvailable; None when neither is known (then nothing is checked).
    pub fn new(limit: Option<usize>) -> Option<Budget> {
        match limit {
            Some(bytes) => Some(Budget {
                bytes,
                source: "the memory limit given",
            }),
            None => available_bytes().map(|bytes| Budget {
                bytes,
                source: "MemAvailable in /proc/meminfo",
            }),
        }
    }

    /// MemAvailable, or where that is unknown the largest allocation there can be (isize::MAX bytes).
    pub fn available() -> Budget {
        Budget::new(None).unwrap_or(Budget {
            bytes: isize::MAX as usize,
            source: "the largest possible allocation",
        })
    }

    /// A `fraction` of this budget (headroom for what the estimate does not count).
    pub fn scaled(self, fraction: f64, source: &'static str) -> Budget {
        Budget {
            bytes: (self.bytes as f64 * fraction) as usize,
            source,
        }
    }

    /// Err([`HbrError::Memory`]) when `need` bytes exceed the budget: "`what` would need … but only …
    /// are available (source); `remedy`".
    pub fn check(&self, what: &str, need: usize, remedy: &str) -> Result<()> {
        if need <= self.bytes {
            return Ok(());
        }
        Err(HbrError::Memory(format!(
            "{what} would need {:.3} GB ({need} bytes) but only {:.3} GB ({} bytes) are available ({}); \
             {remedy}",
            need as f64 / 1e9,
            self.bytes as f64 / 1e9,
            self.bytes,
            self.source
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budget_refuses_with_the_sizes_and_the_remedy() {
        let b = Budget::new(Some(1000)).unwrap();
        assert!(b.check("x", 1000, "r").is_ok());
        let e = b
            .check("the histories", 2_000_000_000, "use a larger dt")
            .unwrap_err();
        let HbrError::Memory(msg) = e else {
            panic!("{e:?}")
        };
        assert!(
            msg.contains("the histories would need 2.000 GB")
                && msg.contains("(1000 bytes)")
                && msg.contains("the memory limit given")
                && msg.ends_with("use a larger dt"),
            "{msg}"
        );
        assert!(b.check("y", usize::MAX, "r").is_err());
        let half = b.scaled(0.5, "half");
        assert_eq!((half.bytes, half.source), (500, "half"));
    }

    /// A small need passes (the free memory's half covers it), an impossible one is refused with
    /// MemAvailable's message, as [`Budget::check`] words it.
    #[test]
    fn available_memory_is_checked_cheaply_and_refuses_with_the_sizes() {
        assert!(check_available("x", 1 << 20, "r").is_ok());
        if cfg!(target_os = "linux") {
            let free = free_bytes().unwrap();
            assert!(free > 0 && free <= 2 * available_bytes().unwrap() + (1 << 30));
            let e =
                check_available("the histories", usize::MAX / 2, "use a larger dt").unwrap_err();
            let HbrError::Memory(msg) = e else {
                panic!("{e:?}")
            };
            assert!(
                msg.contains("the histories would need") && msg.contains("MemAvailable"),
                "{msg}"
            );
        }
    }

    #[test]
    fn mem_available_is_read_on_linux() {
        if cfg!(target_os = "linux") {
            assert!(available_bytes().is_some_and(|b| b > 0));
        }
    }
}
