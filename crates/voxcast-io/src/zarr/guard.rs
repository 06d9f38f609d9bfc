//! A storage adapter that refuses a stored value claiming to decode to more than a chunk can
//! hold, before a codec allocates for it.
//!
//! zarrs' zstd codec allocates the frame's declared content size at once, so one damaged
//! byte in a chunk's frame header could ask for exabytes; its gzip codec inflates a stream
//! to its end whatever it holds (half a megabyte of gzip can hold 512 MiB of zeros). The
//! adapter reads the declared size of every zstd frame fetched, and inflates every gzip
//! stream into a small buffer counting its bytes, and refuses one above the store's largest
//! chunk before zarrs decodes it (the count costs a second inflate of gzip chunks). blosc's
//! header caps its claim at 2 GiB and the codec checks it against the buffer.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use zarrs::storage::byte_range::ByteRangeIterator;
use zarrs::storage::{
    Bytes, MaybeBytes, MaybeBytesIterator, ReadableStorageTraits, StorageError, StoreKey,
};

/// The zstd frame magic number, little endian.
const ZSTD_MAGIC: [u8; 4] = [0x28, 0xB5, 0x2F, 0xFD];

/// A readable store whose zstd frames are checked against a size.
pub struct GuardedStore {
    inner: Arc<dyn ReadableStorageTraits>,
    cap: AtomicU64,
}

impl GuardedStore {
    /// `inner`, with no cap until [`GuardedStore::set_cap`].
    pub fn new(inner: Arc<dyn ReadableStorageTraits>) -> Self {
        GuardedStore { inner, cap: AtomicU64::new(u64::MAX) }
    }

    /// Refuses frames that declare more than `bytes`.
    pub fn set_cap(&self, bytes: u64) {
        self.cap.store(bytes, Ordering::Relaxed);
    }

    /// Checks one value.
    fn check(&self, key: &StoreKey, value: &Bytes) -> Result<(), StorageError> {
        let cap = self.cap.load(Ordering::Relaxed);
        if let Some(size) = zstd_content_size(value).filter(|&s| s > cap) {
            return Err(StorageError::Other(format!(
                "{key}: a zstd frame declares {size} bytes, more than a chunk of this store holds ({cap}): the chunk is damaged"
            )));
        }
        if gzip_exceeds(value, cap) {
            return Err(StorageError::Other(format!(
                "{key}: a gzip stream inflates to more than a chunk of this store holds ({cap} bytes): the chunk is damaged"
            )));
        }
        Ok(())
    }
}

impl std::fmt::Debug for GuardedStore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GuardedStore").field("cap", &self.cap).finish()
    }
}

/// The content size a zstd frame header declares, where the bytes start with one that does.
pub(crate) fn zstd_content_size(b: &[u8]) -> Option<u64> {
    if b.len() < 5 || b[..4] != ZSTD_MAGIC {
        return None;
    }
    let descriptor = b[4];
    let single_segment = descriptor & 0x20 != 0;
    let dictionary = [0usize, 1, 2, 4][(descriptor & 3) as usize];
    let size_bytes = match descriptor >> 6 {
        0 if single_segment => 1,
        0 => return None,
        1 => 2,
        2 => 4,
        _ => 8,
    };
    let at = 5 + usize::from(!single_segment) + dictionary;
    let field = b.get(at..at + size_bytes)?;
    let mut v = [0u8; 8];
    v[..size_bytes].copy_from_slice(field);
    let value = u64::from_le_bytes(v);
    Some(if size_bytes == 2 { value + 256 } else { value })
}

/// True when `b` is a gzip stream that inflates to more than `cap` bytes (counted in a small
/// buffer, never held). Bytes that start like gzip but do not inflate are left to the codec.
pub(crate) fn gzip_exceeds(b: &[u8], cap: u64) -> bool {
    use std::io::Read;
    if b.len() < 18 || b[..3] != [0x1f, 0x8b, 0x08] {
        return false;
    }
    let mut decoder = flate2::read::GzDecoder::new(b);
    let mut buffer = vec![0u8; 64 << 10];
    let mut total = 0u64;
    loop {
        match decoder.read(&mut buffer) {
            Ok(0) | Err(_) => return false,
            Ok(n) => {
                total += n as u64;
                if total > cap {
                    return true;
                }
            }
        }
    }
}

impl ReadableStorageTraits for GuardedStore {
    fn get(&self, key: &StoreKey) -> Result<MaybeBytes, StorageError> {
        let value = self.inner.get(key)?;
        if let Some(v) = &value {
            self.check(key, v)?;
        }
        Ok(value)
    }

    fn get_partial_many<'a>(
        &'a self,
        key: &StoreKey,
        byte_ranges: ByteRangeIterator<'a>,
    ) -> Result<MaybeBytesIterator<'a>, StorageError> {
        let Some(values) = self.inner.get_partial_many(key, byte_ranges)? else {
            return Ok(None);
        };
        let values: Vec<Result<Bytes, StorageError>> =
            values.map(|v| v.and_then(|b| self.check(key, &b).map(|()| b))).collect();
        Ok(Some(Box::new(values.into_iter())))
    }

    fn size_key(&self, key: &StoreKey) -> Result<Option<u64>, StorageError> {
        self.inner.size_key(key)
    }

    fn supports_get_partial(&self) -> bool {
        self.inner.supports_get_partial()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_content_sizes_are_read_from_the_header() {
        // Single segment, a 4-byte content size of 100 000.
        let frame = [0x28, 0xB5, 0x2F, 0xFD, 0xA0, 0xA0, 0x86, 0x01, 0x00, 0, 0, 0];
        assert_eq!(zstd_content_size(&frame), Some(100_000));
        // A damaged size field claims more.
        let mut damaged = frame;
        damaged[8] = 0x7f;
        assert!(zstd_content_size(&damaged).unwrap() > 1 << 30);
        // Two bytes of size count from 256; no size at all is no claim.
        assert_eq!(zstd_content_size(&[0x28, 0xB5, 0x2F, 0xFD, 0x60, 0x01, 0x00]), Some(257));
        assert_eq!(zstd_content_size(&[0x28, 0xB5, 0x2F, 0xFD, 0x00, 0x58]), None);
        assert_eq!(zstd_content_size(b"not zstd"), None);
    }

    #[test]
    fn gzip_streams_are_counted_not_held() {
        use std::io::Write;
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        gz.write_all(&vec![0u8; 1 << 20]).unwrap();
        let stream = gz.finish().unwrap();
        assert!(gzip_exceeds(&stream, 4096));
        assert!(!gzip_exceeds(&stream, 1 << 20));
        assert!(!gzip_exceeds(b"\x1f\x8b\x08 but not a gzip stream at all", 1));
    }
}
