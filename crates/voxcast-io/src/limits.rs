//! Limits on what a file may make us allocate, checked against the header before any
//! allocation, and bounded reading and decompression.
//!
//! Every reader of voxcast-io follows the same three rules (after image-rs's `io::Limits`):
//! 1. The header's dims and type are checked with [`Limits::check_volume`] before a byte of
//!    data is read: more than [`Limits::max_voxels`] voxels or [`Limits::max_bytes`] bytes of
//!    decoded data is a [`IoError::LimitExceeded`].
//! 2. Uncompressed data is checked against the file's length before it is read
//!    ([`check_file_holds`]): a header claiming more than the file holds is an
//!    [`IoError::Truncated`] that says how many bytes were expected and found.
//! 3. Data of unknown size, and decompressed data, are read through [`Limits::read_exact`]
//!    and [`Limits::decompress`], which never read past the expected size (so a gzip or zlib
//!    bomb stops there) and grow their buffer as data arrives (so a tiny file claiming a huge
//!    volume allocates only what it really holds, not what it claims).
//!
//! Text headers are bounded too: no reader takes more than [`MAX_HEADER_BYTES`] of header.

use std::io::Read;
use std::path::Path;

use crate::IoError;

/// The most bytes of text header any reader accepts (1 MiB).
pub const MAX_HEADER_BYTES: u64 = 1 << 20;

/// The first allocation for data whose size is only claimed (64 MiB); the buffer then grows
/// as real data arrives.
const INITIAL_CAPACITY: u64 = 64 << 20;

/// How much a file may make a reader allocate.
///
/// The defaults fit a 24 GiB machine: 2³¹ voxels and 8 GiB of decoded data. Build other
/// limits with [`Limits::new`] or by setting the public fields; [`Limits::unlimited`] turns
/// both checks off (trusted files only).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// The most voxels a volume may have.
    pub max_voxels: u64,
    /// The most bytes of data (as stored in the file's own type, after decompression) a read
    /// may produce, and the largest file that is read whole into memory.
    pub max_bytes: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits { max_voxels: 1 << 31, max_bytes: 8 << 30 }
    }
}

/// The compressed stream formats that [`Limits::decompress`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// gzip (RFC 1952); several members in a row are read as one stream.
    Gzip,
    /// zlib (RFC 1950).
    Zlib,
    /// zlib or gzip, told apart by the first bytes (as MetaIO's `inflateInit2(…, 47)`).
    ZlibOrGzip,
    /// bzip2 (several streams in a row are read as one).
    Bzip2,
}

impl Compression {
    /// The name used in messages.
    pub fn name(self) -> &'static str {
        match self {
            Compression::Gzip => "gzip data",
            Compression::Zlib | Compression::ZlibOrGzip => "zlib data",
            Compression::Bzip2 => "bzip2 data",
        }
    }
}

impl Limits {
    /// Limits of `max_voxels` voxels and `max_bytes` bytes.
    pub fn new(max_voxels: u64, max_bytes: u64) -> Self {
        Limits { max_voxels, max_bytes }
    }

    /// No limits (for files you trust).
    pub fn unlimited() -> Self {
        Limits { max_voxels: u64::MAX, max_bytes: u64::MAX }
    }

    /// Checks a volume of `dims` voxels of `bytes_per_voxel` bytes each (as stored in the
    /// file) and returns its size in bytes. Products are checked, so absurd dims cannot
    /// overflow.
    pub fn check_volume(
        &self,
        path: &Path,
        dims: [usize; 3],
        bytes_per_voxel: usize,
    ) -> Result<u64, IoError> {
        let voxels = (dims[0] as u64)
            .checked_mul(dims[1] as u64)
            .and_then(|n| n.checked_mul(dims[2] as u64))
            .unwrap_or(u64::MAX);
        if voxels > self.max_voxels {
            return Err(IoError::LimitExceeded {
                path: path.into(),
                what: format!("the volume ({}x{}x{})", dims[0], dims[1], dims[2]),
                requested: voxels,
                limit: self.max_voxels,
                unit: "voxels",
            });
        }
        let bytes = voxels.saturating_mul(bytes_per_voxel as u64);
        self.check_bytes(path, "the volume's data", bytes)?;
        Ok(bytes)
    }

    /// Checks that `bytes` bytes of `what` are within [`Limits::max_bytes`].
    pub fn check_bytes(&self, path: &Path, what: &str, bytes: u64) -> Result<(), IoError> {
        if bytes > self.max_bytes {
            return Err(IoError::LimitExceeded {
                path: path.into(),
                what: what.into(),
                requested: bytes,
                limit: self.max_bytes,
                unit: "bytes",
            });
        }
        Ok(())
    }

    /// Reads exactly `expected` bytes of `what` from `reader`. Never reads more; the buffer
    /// grows as bytes arrive, so a short stream costs only what it holds. A short stream is
    /// [`IoError::Truncated`].
    pub fn read_exact(
        &self,
        path: &Path,
        what: &str,
        reader: impl Read,
        expected: u64,
    ) -> Result<Vec<u8>, IoError> {
        self.check_bytes(path, what, expected)?;
        let mut out = Vec::with_capacity(expected.min(INITIAL_CAPACITY) as usize);
        reader.take(expected).read_to_end(&mut out).map_err(|e| read_error(path, what, e))?;
        if (out.len() as u64) < expected {
            return Err(IoError::Truncated {
                path: path.into(),
                what: what.into(),
                expected,
                found: out.len() as u64,
            });
        }
        Ok(out)
    }

    /// Reads everything `reader` holds, failing with [`IoError::LimitExceeded`] as soon as
    /// it passes [`Limits::max_bytes`] (for data whose size no header states).
    pub fn read_to_end(
        &self,
        path: &Path,
        what: &str,
        reader: impl Read,
    ) -> Result<Vec<u8>, IoError> {
        let mut out = Vec::new();
        reader
            .take(self.max_bytes.saturating_add(1))
            .read_to_end(&mut out)
            .map_err(|e| read_error(path, what, e))?;
        self.check_bytes(path, what, out.len() as u64)?;
        Ok(out)
    }

    /// Decompresses exactly `expected` bytes of `compression` from `compressed`; the stream
    /// is not read past that point (a bomb stops at `expected`, which the limits bound).
    /// Bytes after them in the stream are ignored; a stream that ends early is
    /// [`IoError::Truncated`], a corrupt one [`IoError::InvalidData`].
    pub fn decompress(
        &self,
        path: &Path,
        compression: Compression,
        compressed: impl Read,
        expected: u64,
    ) -> Result<Vec<u8>, IoError> {
        let (decoder, what) = decoder(path, compression, compressed)?;
        self.read_exact(path, what, decoder, expected)
    }

    /// [`Limits::decompress`], and how many bytes the stream holds after the `expected`
    /// ones: counted without keeping them, at most [`Limits::max_bytes`]; a stream that is
    /// damaged after them ends the count there (the `expected` bytes are whole).
    pub fn decompress_counting_rest(
        &self,
        path: &Path,
        compression: Compression,
        compressed: impl Read,
        expected: u64,
    ) -> Result<(Vec<u8>, u64), IoError> {
        let (mut decoder, what) = decoder(path, compression, compressed)?;
        let bytes = self.read_exact(path, what, &mut decoder, expected)?;
        let mut rest = 0u64;
        let mut buf = vec![0u8; 64 << 10];
        while rest < self.max_bytes {
            match decoder.read(&mut buf) {
                Ok(0) | Err(_) => break,
                Ok(n) => rest += n as u64,
            }
        }
        Ok((bytes, rest))
    }

    /// Decompresses the whole stream, within [`Limits::max_bytes`] (what NRRD's `byte skip:
    /// -1` with a compressed encoding needs: the data is the stream's last bytes).
    pub fn decompress_all(
        &self,
        path: &Path,
        compression: Compression,
        compressed: impl Read,
    ) -> Result<Vec<u8>, IoError> {
        let (decoder, what) = decoder(path, compression, compressed)?;
        self.read_to_end(path, what, decoder)
    }
}

/// The decoder of `compression` over `compressed`, and the name of what it reads (zlib or
/// gzip told apart by the first bytes where either may come).
fn decoder<'a>(
    path: &Path,
    compression: Compression,
    compressed: impl Read + 'a,
) -> Result<(Box<dyn Read + 'a>, &'static str), IoError> {
    let what = compression.name();
    Ok(match compression {
        Compression::Gzip => (Box::new(flate2::read::MultiGzDecoder::new(compressed)), what),
        Compression::Zlib => (Box::new(flate2::read::ZlibDecoder::new(compressed)), what),
        Compression::ZlibOrGzip => {
            let mut compressed = std::io::BufReader::new(compressed);
            let head = std::io::BufRead::fill_buf(&mut compressed)
                .map_err(|e| read_error(path, what, e))?;
            if head.starts_with(&[0x1f, 0x8b]) {
                let gz = flate2::read::MultiGzDecoder::new(compressed);
                (Box::new(gz), Compression::Gzip.name())
            } else {
                (Box::new(flate2::read::ZlibDecoder::new(compressed)), what)
            }
        }
        Compression::Bzip2 => (Box::new(bzip2::read::MultiBzDecoder::new(compressed)), what),
    })
}

/// Checks that a file of `file_len` bytes holds `needed` bytes of `what` after `offset`;
/// otherwise [`IoError::Truncated`] with the bytes expected and found.
pub fn check_file_holds(
    path: &Path,
    what: &str,
    file_len: u64,
    offset: u64,
    needed: u64,
) -> Result<(), IoError> {
    let available = file_len.saturating_sub(offset);
    if available < needed {
        return Err(IoError::Truncated {
            path: path.into(),
            what: what.into(),
            expected: offset.saturating_add(needed),
            found: file_len,
        });
    }
    Ok(())
}

/// An I/O error while reading `what`: a decoder's "corrupt stream" becomes
/// [`IoError::InvalidData`], an unexpected end [`IoError::Truncated`] is left to the caller.
fn read_error(path: &Path, what: &str, e: std::io::Error) -> IoError {
    use std::io::ErrorKind;
    match e.kind() {
        ErrorKind::InvalidInput
        | ErrorKind::InvalidData
        | ErrorKind::UnexpectedEof
        | ErrorKind::Other => IoError::data(path, what, e.to_string()),
        _ => IoError::os(path, e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn absurd_dims_are_refused_before_allocation() {
        let limits = Limits::default();
        let p = Path::new("x.nrrd");
        let err = limits.check_volume(p, [usize::MAX, 2, 2], 1).unwrap_err();
        assert!(matches!(err, IoError::LimitExceeded { unit: "voxels", .. }), "{err}");
        let err = Limits::new(1 << 40, 1000).check_volume(p, [10, 10, 10], 2).unwrap_err();
        assert!(matches!(err, IoError::LimitExceeded { requested: 2000, limit: 1000, .. }));
        assert_eq!(limits.check_volume(p, [4, 4, 4], 2).unwrap(), 128);
    }

    #[test]
    fn short_streams_say_expected_and_found() {
        let err = Limits::default().read_exact(Path::new("f"), "data", &b"abc"[..], 5).unwrap_err();
        assert!(matches!(err, IoError::Truncated { expected: 5, found: 3, .. }), "{err}");
    }

    #[test]
    fn decompression_stops_at_the_expected_size() {
        let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
        e.write_all(&vec![0u8; 1 << 20]).unwrap();
        let z = e.finish().unwrap();
        let limits = Limits::default();
        let out = limits.decompress(Path::new("f"), Compression::ZlibOrGzip, &z[..], 1000).unwrap();
        assert_eq!(out.len(), 1000);
        let err = Limits::new(1 << 40, 100)
            .decompress(Path::new("f"), Compression::Zlib, &z[..], 1000)
            .unwrap_err();
        assert!(matches!(err, IoError::LimitExceeded { .. }));
        let err = limits.decompress(Path::new("f"), Compression::Zlib, &z[..10], 1000).unwrap_err();
        assert!(matches!(err, IoError::InvalidData { .. } | IoError::Truncated { .. }), "{err}");
    }
}
