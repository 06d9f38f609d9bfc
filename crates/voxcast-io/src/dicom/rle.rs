//! RLE Lossless pixel data (PS3.5 Annex G), checked and decoded here rather than by
//! dicom-rs.
//!
//! dicom-rs 0.10's RLE decoder (`dicom-transfer-syntax-registry`, `adapters/rle_lossless.rs`)
//! trusts the fragment: `read_rle_header` reserves the segment count as given (a damaged
//! count of 4·10⁹ asks for 16 GiB and aborts the process) and slices the offset table
//! without a bounds check, and the decoded segment is indexed up to rows × columns whatever
//! its length (index out of bounds on a short segment). [`decode_rle`] refuses, with the
//! cause, what would reach those: each frame's fragment must hold the 64-byte header, name
//! exactly Samples per Pixel × Bits Allocated / 8 segments (at most 15), their offsets
//! ascending from 64 inside the fragment, and each segment must unpack (PackBits) to at
//! least rows × columns bytes. It decodes the rest for any Bits Allocated of 8,
//! 16 or 32 (dicom-rs refuses 32, as in pydicom's `rtdose_rle.dcm`): segment 2·s + k holds
//! byte k (most significant first) of sample s.

use std::path::Path;

use super::FrameShape;
use crate::IoError;

/// The RLE Lossless transfer syntax.
pub const RLE_LOSSLESS: &str = "1.2.840.10008.1.2.5";

/// Checks the RLE fragments `fragments` (one per frame) against `shape` (a decode whose
/// frames are dropped).
#[cfg(test)]
pub(crate) fn check_rle(
    path: &Path,
    fragments: &[Vec<u8>],
    shape: &FrameShape,
) -> Result<(), IoError> {
    decode_rle(path, fragments, shape).map(|_| ())
}

/// The frames of `fragments`, one after another, each sample little-endian and the samples
/// of a pixel together. Every fragment's header is checked before the frames are allocated,
/// and each segment's length as it is unpacked.
pub(crate) fn decode_rle(
    path: &Path,
    fragments: &[Vec<u8>],
    shape: &FrameShape,
) -> Result<Vec<u8>, IoError> {
    let bad = |frame: usize, why: String| {
        IoError::data(path, "PixelData", format!("RLE frame {frame}: {why}"))
    };
    if fragments.len() < shape.frames as usize {
        return Err(IoError::data(
            path,
            "PixelData",
            format!("RLE data has {} fragments for {} frames", fragments.len(), shape.frames),
        ));
    }
    let fragments = &fragments[..shape.frames as usize];
    let bytes = shape.bits_allocated as usize / 8;
    let samples = shape.samples as usize;
    let want = samples * bytes;
    let segments: Vec<Vec<usize>> = fragments
        .iter()
        .enumerate()
        .map(|(f, fragment)| segment_bounds(fragment, want).map_err(|why| bad(f, why)))
        .collect::<Result<_, _>>()?;
    let pixels = shape.rows as usize * shape.columns as usize;
    let frame_len = pixels * want;
    let mut out = vec![0u8; frame_len * fragments.len()];
    let mut segment = Vec::with_capacity(pixels);
    for (f, (fragment, bounds)) in fragments.iter().zip(&segments).enumerate() {
        let frame = &mut out[f * frame_len..(f + 1) * frame_len];
        for (s, w) in bounds.windows(2).enumerate() {
            unpack(&fragment[w[0]..w[1]], pixels, &mut segment);
            if segment.len() < pixels {
                return Err(bad(
                    f,
                    format!(
                        "segment {s} unpacks to {} bytes, {pixels} (rows × columns) expected",
                        segment.len()
                    ),
                ));
            }
            let (sample, significance) = (s / bytes, s % bytes);
            let at = sample * bytes + (bytes - 1 - significance);
            for (p, v) in segment.iter().enumerate() {
                frame[p * want + at] = *v;
            }
        }
    }
    Ok(out)
}

/// The segments' bounds in `fragment` (their offsets, then its end), from its 64-byte
/// header, which must name `want` segments (at most 15) ascending from 64 inside it.
fn segment_bounds(fragment: &[u8], want: usize) -> Result<Vec<usize>, String> {
    if fragment.len() < 64 {
        return Err(format!("{} bytes cannot hold the 64-byte RLE header", fragment.len()));
    }
    let word = |i: usize| {
        u32::from_le_bytes(fragment[4 * i..4 * i + 4].try_into().expect("4 bytes")) as usize
    };
    let count = word(0);
    if count != want || count > 15 {
        return Err(format!(
            "the header names {count} segments; {want} expected (samples × bytes per sample, at most 15)"
        ));
    }
    let mut bounds: Vec<usize> = (1..=count).map(word).collect();
    bounds.push(fragment.len());
    if bounds[0] != 64 || bounds.windows(2).any(|w| w[0] > w[1]) {
        return Err(format!(
            "segment offsets {:?} do not ascend from 64 inside the {}-byte fragment",
            &bounds[..count],
            fragment.len()
        ));
    }
    Ok(bounds)
}

/// Unpacks PackBits `segment` into `out`, `n` bytes at most.
fn unpack(segment: &[u8], n: usize, out: &mut Vec<u8>) {
    out.clear();
    let mut at = 0usize;
    while at < segment.len() && out.len() < n {
        let c = segment[at] as i8;
        if c >= 0 {
            let end = (at + 2 + c as usize).min(segment.len());
            out.extend_from_slice(&segment[at + 1..end]);
            at = end;
        } else if c != -128 {
            if let Some(v) = segment.get(at + 1) {
                out.extend(std::iter::repeat_n(*v, (1 - c as i32) as usize));
            }
            at += 2;
        } else {
            at += 1;
        }
    }
    out.truncate(n);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fragment(count: u32, offsets: &[u32], body: &[u8]) -> Vec<u8> {
        let mut f = count.to_le_bytes().to_vec();
        for i in 0..15 {
            f.extend_from_slice(&offsets.get(i).copied().unwrap_or(0).to_le_bytes());
        }
        f.extend_from_slice(body);
        f
    }

    #[test]
    fn headers_and_segments_are_checked() {
        let shape = FrameShape { rows: 2, columns: 3, samples: 1, bits_allocated: 8, frames: 1 };
        let p = Path::new("r.dcm");
        // One segment: a run of 6 (−5 → 6 copies).
        let good = fragment(1, &[64], &[0xFB, 7]);
        check_rle(p, &[good], &shape).unwrap();
        // Literal of 6 bytes.
        check_rle(p, &[fragment(1, &[64], &[5, 1, 2, 3, 4, 5, 6])], &shape).unwrap();
        for (f, why) in [
            (fragment(0xF000_0000, &[64], &[0xFB, 7]), "segments"),
            (fragment(1, &[80], &[0xFB, 7]), "ascend"),
            (fragment(1, &[64], &[0xFC, 7]), "unpacks to 5 bytes"),
            (fragment(1, &[64], &[5, 1, 2]), "unpacks to 2 bytes"),
            (vec![1, 0, 0, 0], "64-byte"),
        ] {
            let err = check_rle(p, &[f], &shape).unwrap_err().to_string();
            assert!(err.contains(why), "{why}: {err}");
        }
        let err = check_rle(p, &[], &shape).unwrap_err().to_string();
        assert!(err.contains("0 fragments for 1 frames"), "{err}");
    }

    /// 32-bit samples: four segments, most significant byte first, decoded little-endian.
    #[test]
    fn thirty_two_bit_frames_decode() {
        let shape = FrameShape { rows: 1, columns: 2, samples: 1, bits_allocated: 32, frames: 1 };
        let values = [0x0102_0304u32, 0xA0B0_C0D0];
        let mut body = Vec::new();
        let mut offsets = Vec::new();
        for k in 0..4 {
            offsets.push(64 + body.len() as u32);
            // A literal run of the two pixels' byte k (most significant first).
            body.push(1);
            body.extend(values.iter().map(|v| v.to_be_bytes()[k]));
        }
        let frame =
            decode_rle(Path::new("r.dcm"), &[fragment(4, &offsets, &body)], &shape).unwrap();
        let got: Vec<u32> =
            frame.chunks_exact(4).map(|c| u32::from_le_bytes(c.try_into().unwrap())).collect();
        assert_eq!(got, values);
        // A replicate run: −1 repeats the next byte twice.
        let shape8 = FrameShape { bits_allocated: 8, ..shape };
        let frame =
            decode_rle(Path::new("r.dcm"), &[fragment(1, &[64], &[0xFF, 7])], &shape8).unwrap();
        assert_eq!(frame, [7, 7]);
    }
}
