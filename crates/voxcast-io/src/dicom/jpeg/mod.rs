//! JPEG Extended (Process 2 & 4, transfer syntax 1.2.840.10008.1.2.4.51) pixel data,
//! decoded here rather than by dicom-rs: its decoder (`jpeg-decoder` 0.3) reads DCT JPEG of
//! 8-bit precision only, and the 12-bit CT and MR of this transfer syntax fail there
//! ("Could not decode pixel data").
//!
//! **Decoded** (ITU-T T.81): sequential DCT with Huffman coding — baseline (SOF0) and
//! extended (SOF1) — of 8- or 12-bit precision; 1 to 4 components, a lone component with
//! any sampling factors, several components only at full resolution (no colour conversion
//! is done: the samples are as coded); DQT with 8- and 16-bit tables; DHT; DRI and RSTn
//! markers; interleaved and non-interleaved scans; byte stuffing and fill bytes; APPn, COM
//! and DAC segments are skipped; trailing bytes after the last scan and a missing EOI are
//! accepted. The inverse DCT is libjpeg's accurate integer one (`idct.rs`), so samples equal
//! those of libjpeg-based readers (GDCM, DCMTK, pydicom with its GDCM plugin).
//!
//! **Refused**, naming the process: progressive, lossless, hierarchical and arithmetic-coded
//! JPEG, JPEG-LS, a line count set by DNL, and subsampled components.
//!
//! **Frames**: the fragments of frame k are those from the Basic Offset Table's entry k to
//! the next; without a table, one fragment per frame when the counts match, all fragments
//! for a single frame, or else a frame per fragment that starts with SOI. Every length read
//! is checked against what is left of the stream, the frame header against Rows, Columns,
//! Samples per Pixel and Bits Allocated, and the scans must hold exactly the frame's blocks;
//! a damaged stream is one line naming the cause, and nothing is allocated beyond the
//! frames themselves (rows × columns × samples × bytes per sample each).

mod huffman;
mod idct;
mod stream;

use std::borrow::Cow;
use std::path::Path;

use super::FrameShape;
use crate::IoError;

/// The JPEG Extended (Process 2 & 4) transfer syntax.
pub const JPEG_EXTENDED: &str = "1.2.840.10008.1.2.4.51";

/// Why a stream is not decoded.
#[derive(Debug)]
enum Fault {
    /// The stream is damaged or contradicts the DICOM attributes.
    Bad(String),
    /// A valid JPEG feature that this decoder does not implement.
    Unsupported(String),
}

/// The frames of `fragments` (with the Basic Offset Table `offsets`), one after another,
/// each sample little-endian in a container of `shape.bits_allocated` bits.
pub(crate) fn decode_jpeg(
    path: &Path,
    fragments: &[Vec<u8>],
    offsets: &[u32],
    shape: &FrameShape,
) -> Result<Vec<u8>, IoError> {
    let frames = shape.frames as usize;
    let streams = frame_streams(fragments, offsets, frames)
        .map_err(|why| IoError::data(path, "PixelData", format!("JPEG data: {why}")))?;
    let frame_len = shape.rows as usize
        * shape.columns as usize
        * shape.samples as usize
        * (shape.bits_allocated as usize / 8);
    let mut out = vec![0u8; frame_len * frames];
    for (f, (stream, frame)) in streams.iter().zip(out.chunks_exact_mut(frame_len)).enumerate() {
        stream::decode_stream(stream, shape, frame).map_err(|fault| match fault {
            Fault::Bad(why) => IoError::data(path, "PixelData", format!("JPEG frame {f}: {why}")),
            Fault::Unsupported(what) => IoError::unsupported_field(
                path,
                "JPEG process",
                what,
                "baseline and extended sequential DCT (SOF0, SOF1) with Huffman coding are decoded",
            ),
        })?;
    }
    Ok(out)
}

/// The JPEG stream of each of `frames` frames in `fragments`.
fn frame_streams<'f>(
    fragments: &'f [Vec<u8>],
    offsets: &[u32],
    frames: usize,
) -> Result<Vec<Cow<'f, [u8]>>, String> {
    let joined = |group: &'f [Vec<u8>]| match group {
        [one] => Cow::Borrowed(one.as_slice()),
        many => Cow::Owned(many.concat()),
    };
    if fragments.is_empty() || frames == 0 {
        return Err(format!("{} fragments for {frames} frames", fragments.len()));
    }
    if !offsets.is_empty() {
        if offsets.len() != frames {
            return Err(format!(
                "a Basic Offset Table of {} entries for {frames} frames",
                offsets.len()
            ));
        }
        // Where each fragment's item starts, from the first (8 bytes of item header each).
        let mut starts = Vec::with_capacity(fragments.len());
        let mut at = 0u64;
        for f in fragments {
            starts.push(at);
            at += 8 + f.len() as u64;
        }
        let mut first: Vec<usize> = Vec::with_capacity(frames);
        for (k, o) in offsets.iter().enumerate() {
            let i = starts.binary_search(&(*o as u64)).map_err(|_| {
                format!("Basic Offset Table entry {k} ({o}) is not where a fragment starts")
            })?;
            if (k == 0 && i != 0) || first.last().is_some_and(|p| *p >= i) {
                return Err(format!(
                    "Basic Offset Table entry {k} ({o}) is out of order (entries ascend from 0)"
                ));
            }
            first.push(i);
        }
        first.push(fragments.len());
        return Ok(first.windows(2).map(|w| joined(&fragments[w[0]..w[1]])).collect());
    }
    if fragments.len() == frames {
        return Ok(fragments.iter().map(|f| Cow::Borrowed(f.as_slice())).collect());
    }
    if frames == 1 {
        return Ok(vec![joined(fragments)]);
    }
    // No table: each frame starts in a fragment that starts with SOI.
    let mut first: Vec<usize> =
        (0..fragments.len()).filter(|i| fragments[*i].starts_with(&[0xFF, 0xD8])).collect();
    if first.len() != frames || first[0] != 0 {
        return Err(format!(
            "{} fragments for {frames} frames, no Basic Offset Table, and {} fragments start with SOI",
            fragments.len(),
            first.len()
        ));
    }
    first.push(fragments.len());
    Ok(first.windows(2).map(|w| joined(&fragments[w[0]..w[1]])).collect())
}

#[cfg(test)]
mod tests;
