//! Giving back the pages of a read-only file map already read, so that a
//! reader's peak memory stays near what it decoded, not the file's size.

/// The map's pages given back so far.
pub(crate) struct Released {
    upto: usize,
}

/// The unit pages are given back in (64 KiB, a multiple of every page size
/// we run on).
const PAGE: usize = 1 << 16;

impl Released {
    pub(crate) fn new() -> Released {
        Released { upto: 0 }
    }

    /// Give back the whole pages of `map` before byte `to`.
    pub(crate) fn upto(&mut self, map: &memmap2::Mmap, to: usize) {
        let to = to.min(map.len()) / PAGE * PAGE;
        if to > self.upto {
            // SAFETY: DontNeed on a private read-only file mapping only drops
            // pages; touching them again reads them from the file.
            #[cfg(unix)]
            let _ = unsafe {
                map.unchecked_advise_range(
                    memmap2::UncheckedAdvice::DontNeed,
                    self.upto,
                    to - self.upto,
                )
            };
            self.upto = to;
        }
    }
}
