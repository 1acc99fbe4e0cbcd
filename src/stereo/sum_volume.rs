//! The one whole-image buffer of the matcher: the partial path sums, 2 bytes per pixel and
//! disparity (236 MB at 1280×720×128). Allocated with the default 4 KiB pages, its first touch
//! cost one page fault per 4 KiB: about a third of the matcher's time on a 2-core VM
//! (`perf`: clear_page, exc_page_fault, unmap). Mapped anonymously and marked for transparent
//! huge pages, it takes one fault per 2 MiB where the OS offers them; a plain vector otherwise.

/// A zeroed `u16` buffer.
pub(super) enum SumVolume {
    Mapped(memmap2::MmapMut),
    Heap(Vec<u16>),
}

impl SumVolume {
    /// `len` zeroed values.
    pub(super) fn zeroed(len: usize) -> Self {
        let bytes = len.saturating_mul(2);
        if bytes >= 1 << 21
            && let Ok(map) = memmap2::MmapOptions::new().len(bytes).map_anon()
        {
            #[cfg(target_os = "linux")]
            {
                // Only advice: where refused the pages stay small, the contents the same.
                let _ = map.advise(memmap2::Advice::HugePage);
            }
            if bytemuck::try_cast_slice::<u8, u16>(&map).is_ok() {
                return Self::Mapped(map);
            }
        }
        Self::Heap(vec![0; len])
    }

    /// The values.
    pub(super) fn as_mut_slice(&mut self) -> &mut [u16] {
        match self {
            Self::Mapped(map) => bytemuck::try_cast_slice_mut(map).unwrap_or_default(),
            Self::Heap(v) => v,
        }
    }
}
