//! Large buffers of f64: time histories and Cholesky factors.
//!
//! A 10 s pass of a bus at dt = 1 ms writes about 5 MB of history, the factor of the default-mesh
//! road 0.6 GB. Fresh memory is faulted in page by page on first write, and on virtual machines a
//! 4 KB page fault costs about 2 µs: the faults of one rigid pass (~1000) cost as much as its
//! integration, those of a factor's values 0.4-1.3 s of a 3-6 s factorisation. On Linux, buffers of 4 MB and more are
//! therefore mapped at a 2 MB boundary and advised for transparent huge pages (`MADV_HUGEPAGE`),
//! which turns a thousand faults into a few. Elsewhere, or when the kernel declines, the buffer is an
//! ordinary zeroed allocation; the contents are the same either way.
//!
//! Even huge pages are zeroed by the kernel on first touch (5 MB written before the pass writes
//! them). A pass that writes every value of its histories asks for [`Buffer::for_overwrite`]:
//! a mapped buffer dropped earlier in the process (its results no longer referenced) is reused as it
//! is, already faulted in and often still in the last-level cache. Dropped mapped buffers are kept for
//! that up to [`POOL_BYTES`] in all; the rest are unmapped.

/// A zero-initialised buffer of f64 that does not move while it lives.
pub struct Buffer {
    inner: Inner,
}

enum Inner {
    Heap(Vec<f64>),
    #[cfg(target_os = "linux")]
    Mapped(mapped::Mapped),
}

/// Buffers of at least this size (bytes) are huge-page candidates.
const HUGE_THRESHOLD: usize = 4 << 20;

/// At most this many bytes of dropped mapped buffers are kept for reuse by
/// [`Buffer::for_overwrite`].
pub const POOL_BYTES: usize = 128 << 20;

impl Buffer {
    /// `len` zeros (an allocation failure aborts, as `vec!` does).
    pub fn zeroed(len: usize) -> Self {
        Self::try_zeroed(len).unwrap_or_else(|| Buffer {
            inner: Inner::Heap(vec![0.0; len]),
        })
    }

    /// `len` zeros, or None when the memory cannot be had (for a caller that reports it rather than
    /// abort).
    pub fn try_zeroed(len: usize) -> Option<Self> {
        #[cfg(target_os = "linux")]
        if len.checked_mul(std::mem::size_of::<f64>())? >= HUGE_THRESHOLD {
            if let Some(m) = mapped::Mapped::new(len) {
                return Some(Buffer {
                    inner: Inner::Mapped(m),
                });
            }
        }
        let mut v = Vec::new();
        v.try_reserve_exact(len).ok()?;
        v.resize(len, 0.0);
        Some(Buffer {
            inner: Inner::Heap(v),
        })
    }

    /// `len` values of unspecified contents (zeros, or the finite or non-finite values of an earlier
    /// buffer): for a caller that writes every value before anything reads it. Large buffers are
    /// reused from the pool of dropped ones when one fits (at least `len` values, at most twice
    /// as many), else mapped fresh as in [`zeroed`](Self::zeroed).
    pub fn for_overwrite(len: usize) -> Self {
        #[cfg(target_os = "linux")]
        if len * std::mem::size_of::<f64>() >= HUGE_THRESHOLD {
            if let Some(m) = mapped::take(len) {
                return Buffer {
                    inner: Inner::Mapped(m),
                };
            }
        }
        Self::zeroed(len)
    }

    /// Whether the buffer was mapped with the huge-page advice (a diagnostic for benchmarks).
    pub fn is_mapped(&self) -> bool {
        !matches!(self.inner, Inner::Heap(_))
    }

    pub fn as_slice(&self) -> &[f64] {
        match &self.inner {
            Inner::Heap(v) => v,
            #[cfg(target_os = "linux")]
            Inner::Mapped(m) => m.as_slice(),
        }
    }

    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        match &mut self.inner {
            Inner::Heap(v) => v,
            #[cfg(target_os = "linux")]
            Inner::Mapped(m) => m.as_mut_slice(),
        }
    }
}

/// `len` indices (usize) in a [`Buffer`]'s memory: large index arrays get its huge pages and its pool
/// of dropped buffers (a copy of a large CSC pattern is otherwise mostly page faults).
pub struct IndexBuffer {
    buf: Buffer,
    len: usize,
}

impl IndexBuffer {
    /// `len` indices of unspecified contents, for a caller that writes every one before reading any
    /// ([`Buffer::for_overwrite`]).
    pub fn for_overwrite(len: usize) -> Self {
        let slots = (len * std::mem::size_of::<usize>()).div_ceil(std::mem::size_of::<f64>());
        IndexBuffer {
            buf: Buffer::for_overwrite(slots),
            len,
        }
    }

    pub fn as_slice(&self) -> &[usize] {
        let data = self.buf.as_slice();
        // SAFETY: the buffer's len·size_of::<usize>() bytes or more are initialised, aligned for f64
        // (8 bytes, at least usize's alignment) and borrowed with self; every bit pattern is a usize.
        unsafe { std::slice::from_raw_parts(data.as_ptr().cast::<usize>(), self.len) }
    }

    pub fn as_mut_slice(&mut self) -> &mut [usize] {
        let data = self.buf.as_mut_slice();
        // SAFETY: as in `as_slice`, borrowed mutably with self; every usize written is a valid f64
        // bit pattern for the buffer's own use (it only ever holds plain values).
        unsafe { std::slice::from_raw_parts_mut(data.as_mut_ptr().cast::<usize>(), self.len) }
    }
}

impl std::fmt::Debug for Buffer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Buffer({} values, mapped: {})",
            self.as_slice().len(),
            self.is_mapped()
        )
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        #[cfg(target_os = "linux")]
        if let Inner::Mapped(m) = std::mem::replace(&mut self.inner, Inner::Heap(Vec::new())) {
            mapped::give(m);
        }
    }
}

impl Clone for Buffer {
    fn clone(&self) -> Self {
        let mut b = Buffer::zeroed(self.as_slice().len());
        b.as_mut_slice().copy_from_slice(self.as_slice());
        b
    }
}

#[cfg(target_os = "linux")]
mod mapped {
    use std::ptr::NonNull;
    use std::sync::Mutex;

    /// Dropped buffers kept for [`take`] (at most [`super::POOL_BYTES`] of mappings in all).
    static POOL: Mutex<Vec<Mapped>> = Mutex::new(Vec::new());

    /// A pooled buffer of at least `len` values and at most twice as many (the smallest), as `len`.
    pub fn take(len: usize) -> Option<Mapped> {
        let mut pool = POOL.lock().ok()?;
        let fits = |m: &Mapped| m.capacity() >= len && m.capacity() <= 2 * len;
        let (i, _) = pool
            .iter()
            .enumerate()
            .filter(|(_, m)| fits(m))
            .min_by_key(|(_, m)| m.capacity())?;
        let mut m = pool.swap_remove(i);
        m.len = len;
        Some(m)
    }

    /// Keep `m` for reuse if the pool has room; else unmap it.
    pub fn give(m: Mapped) {
        let Ok(mut pool) = POOL.lock() else { return };
        let held: usize = pool.iter().map(|p| p.size).sum();
        if held + m.size <= super::POOL_BYTES {
            pool.push(m);
        }
    }

    const HUGE_PAGE: usize = 2 << 20;

    /// An anonymous private mapping (zero-filled by the kernel), `len` f64 from a 2 MB boundary.
    pub struct Mapped {
        base: NonNull<libc::c_void>,
        size: usize,
        data: NonNull<f64>,
        len: usize,
    }

    // SAFETY: the mapping is owned exclusively by this value (like a Box); access goes through
    // &self / &mut self.
    unsafe impl Send for Mapped {}
    unsafe impl Sync for Mapped {}

    impl Mapped {
        pub fn new(len: usize) -> Option<Self> {
            let bytes = len.checked_mul(std::mem::size_of::<f64>())?;
            let used = bytes.div_ceil(HUGE_PAGE) * HUGE_PAGE;
            // One huge page of slack lets the data start at a 2 MB boundary.
            let size = used.checked_add(HUGE_PAGE)?;
            // SAFETY: a fresh anonymous mapping; no existing memory is touched.
            let base = unsafe {
                libc::mmap(
                    std::ptr::null_mut(),
                    size,
                    libc::PROT_READ | libc::PROT_WRITE,
                    libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
                    -1,
                    0,
                )
            };
            if base == libc::MAP_FAILED {
                return None;
            }
            let start = (base as usize).div_ceil(HUGE_PAGE) * HUGE_PAGE;
            let data = start as *mut f64;
            // SAFETY: [start, start + used) lies inside the mapping (start - base < HUGE_PAGE).
            // The advice may be refused (THP disabled); the memory is usable either way.
            unsafe {
                libc::madvise(start as *mut libc::c_void, used, libc::MADV_HUGEPAGE);
            }
            Some(Mapped {
                base: NonNull::new(base)?,
                size,
                data: NonNull::new(data)?,
                len,
            })
        }

        /// Values the mapping holds from `data`.
        fn capacity(&self) -> usize {
            (self.size - (self.data.as_ptr() as usize - self.base.as_ptr() as usize))
                / std::mem::size_of::<f64>()
        }

        pub fn as_slice(&self) -> &[f64] {
            // SAFETY: `len` f64 from `data` are inside the mapping (len <= capacity), initialised
            // (zeroed by the kernel, or written since), aligned (a 2 MB boundary) and borrowed with
            // self.
            unsafe { std::slice::from_raw_parts(self.data.as_ptr(), self.len) }
        }

        pub fn as_mut_slice(&mut self) -> &mut [f64] {
            // SAFETY: as above, borrowed mutably with self (a pooled mapping has no other owner).
            unsafe { std::slice::from_raw_parts_mut(self.data.as_ptr(), self.len) }
        }
    }

    impl Drop for Mapped {
        fn drop(&mut self) {
            // SAFETY: base/size are exactly the mapping made in `new`.
            unsafe {
                libc::munmap(self.base.as_ptr(), self.size);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buffers_are_zeroed_writable_and_cloned() {
        for len in [0usize, 7, 600_000] {
            let mut b = Buffer::zeroed(len);
            assert_eq!(b.as_slice().len(), len);
            assert!(b.as_slice().iter().all(|&v| v == 0.0));
            for (i, v) in b.as_mut_slice().iter_mut().enumerate() {
                *v = i as f64;
            }
            let c = b.clone();
            assert_eq!(c.as_slice(), b.as_slice());
            assert_eq!(
                b.is_mapped(),
                cfg!(target_os = "linux") && len * 8 >= HUGE_THRESHOLD
            );
        }
    }

    /// An index buffer holds what is written to it, small (heap) or large (mapped).
    #[test]
    fn index_buffers_hold_their_indices() {
        for len in [0usize, 5, 1_000_000] {
            let mut b = IndexBuffer::for_overwrite(len);
            for (i, v) in b.as_mut_slice().iter_mut().enumerate() {
                *v = usize::MAX - 3 * i;
            }
            assert_eq!(b.as_slice().len(), len);
            assert!(b
                .as_slice()
                .iter()
                .enumerate()
                .all(|(i, &v)| v == usize::MAX - 3 * i));
        }
    }

    /// A buffer for overwriting has the length asked for and is writable, whether it comes from the
    /// pool (a dropped buffer of a fitting size) or not (none fits).
    #[test]
    fn buffers_for_overwrite_have_their_length() {
        for len in [7usize, 600_000, 700_000, 3_000_000, 600_000] {
            let mut b = Buffer::for_overwrite(len);
            assert_eq!(b.as_slice().len(), len);
            b.as_mut_slice().fill(1.5);
            assert!(b.as_slice().iter().all(|&v| v == 1.5));
            drop(b);
        }
        // Zeroed buffers stay zeroed after pooled ones were written.
        let z = Buffer::zeroed(600_000);
        assert!(z.as_slice().iter().all(|&v| v == 0.0));
    }
}
