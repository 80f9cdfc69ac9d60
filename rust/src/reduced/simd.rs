//! Which SIMD instructions the reduced road's step runs with, chosen at run time.

use crate::error::{HbrError, Result};

/// The instructions a reduced road's step is compiled for, the single road's and the lanes'. Each path
/// runs the same operations in the same order (vertical only, no FMA contraction), so all give the
/// same bits (tested for both); the widest the CPU has is the fastest (AVX-512: one register holds
/// eight doubles, the lanes of a block; AVX2: four).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Simd {
    Avx512,
    Avx2,
    Baseline,
}

impl Simd {
    /// The paths this CPU can run, widest first (`Baseline` always).
    pub fn available() -> Vec<Simd> {
        let mut out = Vec::new();
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                out.push(Simd::Avx512);
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                out.push(Simd::Avx2);
            }
        }
        out.push(Simd::Baseline);
        out
    }

    /// This path if the CPU can run it, else an error naming what it has (`what`: the steps or
    /// sweeps it would run).
    pub fn supported(self, what: &str) -> Result<Simd> {
        if Simd::available().contains(&self) {
            Ok(self)
        } else {
            Err(HbrError::invalid(
                "reduced road",
                format!("{self:?} {what}: this CPU has only {:?}", Simd::available()),
            ))
        }
    }
}
