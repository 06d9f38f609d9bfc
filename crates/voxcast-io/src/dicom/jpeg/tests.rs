//! The decoder on streams made by the tests' encoder: round trips at 8 and 12 bits, the
//! frame layouts, and each kind of damage refused with its cause.

use super::*;

#[path = "../../../tests/dicom_files/jpeg_encoder.rs"]
mod jpeg_encoder;
use jpeg_encoder::{encode_jpeg, JpegOptions};

fn shape(columns: u32, rows: u32, samples: u16, bits_allocated: u16) -> FrameShape {
    FrameShape { rows, columns, samples, bits_allocated, frames: 1 }
}

/// A test image: a gradient with a checker pattern, spanning `max`'s whole range.
fn image(width: usize, height: usize, count: usize, max: u16) -> Vec<u16> {
    let mut v = Vec::new();
    for y in 0..height {
        for x in 0..width {
            for c in 0..count {
                let g = (x * 7 + y * 5 + c * 3) as f64 / (width * 7 + height * 5) as f64;
                let checker = if (x / 3 + y / 2) % 2 == 0 { 0.1 } else { -0.1 };
                v.push(((g + checker).clamp(0.0, 1.0) * max as f64).round() as u16);
            }
        }
    }
    v
}

fn decode(stream: &[u8], shape: &FrameShape) -> Result<Vec<u16>, IoError> {
    let bytes = decode_jpeg(Path::new("j.dcm"), &[stream.to_vec()], &[], shape)?;
    Ok(if shape.bits_allocated == 8 {
        bytes.iter().map(|b| *b as u16).collect()
    } else {
        bytes.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect()
    })
}

fn max_error(a: &[u16], b: &[u16]) -> i32 {
    a.iter().zip(b).map(|(x, y)| (*x as i32 - *y as i32).abs()).max().unwrap()
}

/// With a quantisation table of ones the decoded image is the original within 1 (the
/// float DCT, its rounding and the integer IDCT's), at 8 and 12 bits, for every layout.
#[test]
fn round_trips_at_8_and_12_bits() {
    for (precision, bits_allocated, count, interleaved, restart, wide_quant, sampling) in [
        (12, 16, 1, true, 0, false, (1, 1)),
        (12, 16, 1, true, 3, true, (2, 2)),
        (12, 16, 3, true, 2, false, (1, 1)),
        (12, 16, 3, false, 5, false, (1, 1)),
        (8, 8, 1, true, 0, false, (1, 2)),
        (8, 16, 3, true, 1, false, (1, 1)),
        (8, 8, 3, false, 0, true, (2, 1)),
    ] {
        let max = (1u16 << precision) - 1;
        let (w, h) = (21, 17);
        let original = image(w, h, count, max);
        let o = JpegOptions {
            precision,
            restart,
            interleaved,
            wide_quant,
            sampling,
            ..Default::default()
        };
        let sampling = if count == 1 { sampling } else { (1, 1) };
        let o = JpegOptions { sampling, ..o };
        let stream = encode_jpeg(&original, w, h, count, &o);
        let got = decode(&stream, &shape(w as u32, h as u32, count as u16, bits_allocated))
            .unwrap_or_else(|e| panic!("{precision} bits, {count} components: {e}"));
        let e = max_error(&got, &original);
        assert!(e <= 1, "{precision} bits, {count} components, restart {restart}: error {e}");
    }
}

/// A coarse table: the decoding is close to the original, not equal.
#[test]
fn coarse_quantisation_decodes_close() {
    let (w, h) = (16, 16);
    let original = image(w, h, 1, 4095);
    let quant: [u16; 64] = std::array::from_fn(|i| 4 + 9 * i as u16);
    let o = JpegOptions { quant, wide_quant: true, ..Default::default() };
    let got = decode(&encode_jpeg(&original, w, h, 1, &o), &shape(16, 16, 1, 16)).unwrap();
    let e = max_error(&got, &original);
    assert!(e > 1 && e < 400, "error {e}");
}

/// Frames from fragments: the Basic Offset Table, one fragment each, SOI starts, or all
/// fragments of a single frame.
#[test]
fn frames_are_found_in_their_fragments() {
    let (w, h) = (8, 8);
    let a = encode_jpeg(&image(w, h, 1, 4095), w, h, 1, &JpegOptions::default());
    let b = encode_jpeg(&[1000; 64], w, h, 1, &JpegOptions::default());
    let (a1, a2) = a.split_at(a.len() / 2);
    let two = FrameShape { frames: 2, ..shape(8, 8, 1, 16) };
    let p = Path::new("j.dcm");
    let want_b = decode(&b, &shape(8, 8, 1, 16)).unwrap();
    let second = |bytes: Vec<u8>| -> Vec<u16> {
        bytes[128..].chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect()
    };
    // One fragment per frame; SOI starts; the offset table (frame 1 starts at the third
    // fragment's item: two items of 8-byte headers before it).
    let split = vec![a1.to_vec(), a2.to_vec(), b.clone()];
    let bot = [0u32, (16 + a.len()) as u32];
    for (fragments, offsets) in
        [(vec![a.clone(), b.clone()], &[][..]), (split.clone(), &[][..]), (split.clone(), &bot[..])]
    {
        let got = decode_jpeg(p, &fragments, offsets, &two).unwrap();
        assert_eq!(second(got), want_b);
    }
    // One frame in two fragments.
    let one = decode_jpeg(p, &[a1.to_vec(), a2.to_vec()], &[], &shape(8, 8, 1, 16)).unwrap();
    assert_eq!(one.len(), 128);
    for (fragments, offsets, why) in [
        (split.clone(), &[0u32, 5][..], "not where a fragment starts"),
        (split.clone(), &[0u32][..], "1 entries for 2 frames"),
        (split.clone(), &[bot[1], 0][..], "out of order"),
        (vec![a1.to_vec(), a2.to_vec(), a2.to_vec()], &[][..], "start with SOI"),
        (vec![], &[][..], "0 fragments"),
    ] {
        let err = decode_jpeg(p, &fragments, offsets, &two).unwrap_err().to_string();
        assert!(err.contains(why), "{why}: {err}");
    }
}

/// `stream` with the bytes at `at` replaced by `with`.
fn patched(stream: &[u8], at: usize, with: &[u8]) -> Vec<u8> {
    let mut s = stream.to_vec();
    s[at..at + with.len()].copy_from_slice(with);
    s
}

/// Where `marker` (FF xx) first is in `stream`.
fn find(stream: &[u8], marker: u8) -> usize {
    stream.windows(2).position(|w| w == [0xFF, marker]).unwrap()
}

/// Each kind of damage, and each refused process, is one line naming its cause.
#[test]
fn damage_is_refused_with_its_cause() {
    let (w, h) = (16, 16);
    let o = JpegOptions { restart: 2, ..Default::default() };
    let good = encode_jpeg(&image(w, h, 1, 4095), w, h, 1, &o);
    let s16 = shape(16, 16, 1, 16);
    decode(&good, &s16).unwrap();
    let sof = find(&good, 0xC1);
    let sos = find(&good, 0xDA);
    let dht = find(&good, 0xC4);
    let data = sos + 2 + 8; // the entropy-coded data after the 1-component SOS
    let eoi = good.len() - 2;
    let mut truncated_scan = good[..data + (eoi - data) / 2].to_vec();
    truncated_scan.extend_from_slice(&[0xFF, 0xD9]);
    let mut no_code = good[..data].to_vec();
    no_code.extend_from_slice(&[0xFE; 8]); // 11111: no DC code
    no_code.extend_from_slice(&[0xFF, 0xD9]);
    let cases: Vec<(Vec<u8>, FrameShape, &str)> = vec![
        (good.clone(), shape(16, 8, 1, 16), "differs from Columns x Rows 16x8"),
        (good.clone(), shape(16, 16, 3, 16), "1 components differ from SamplesPerPixel 3"),
        (good.clone(), shape(16, 16, 1, 8), "12-bit samples do not fit BitsAllocated 8"),
        // The frame header says fewer rows than the scan holds, or more.
        (patched(&good, sof + 5, &[0, 8]), shape(16, 8, 1, 16), "more entropy-coded data"),
        (patched(&good, sof + 5, &[0, 24]), shape(16, 24, 1, 16), "RST"),
        (truncated_scan, s16.clone(), "MCU"),
        (no_code, s16.clone(), "a Huffman code that its table does not hold"),
        (patched(&good, sof + 1, &[0xC2]), s16.clone(), "progressive DCT (SOF2)"),
        (patched(&good, sof + 1, &[0xC3]), s16.clone(), "lossless (SOF3)"),
        (patched(&good, sof + 1, &[0xC9]), s16.clone(), "arithmetic-coded"),
        (patched(&good, sof + 4, &[16]), s16.clone(), "precision of 16 bits"),
        (patched(&good, sof + 5, &[0, 0]), s16.clone(), "DNL"),
        (patched(&good, sof + 2, &[0x40]), s16.clone(), "past the"),
        (patched(&good, dht + 4, &[0x05]), s16.clone(), "class 0, number 5"),
        (patched(&good, dht + 1, &[0xFE]), s16.clone(), "DC Huffman table 0, which no marker"),
        (patched(&good, sof + 1, &[0xFE]), s16.clone(), "a scan (SOS) before the frame header"),
        (good[..sof].to_vec(), s16.clone(), "no frame header"),
        (patched(&good, 0, &[0]), s16.clone(), "SOI"),
        (patched(&good, sos + 6, &[0x30]), s16.clone(), "DC Huffman table 3"),
        (patched(&good, sos + 5, &[9]), s16.clone(), "component 9, not in the frame"),
        (good[..sos].to_vec(), s16.clone(), "component 1 has no scan"),
    ];
    for (stream, shape, why) in cases {
        let err = decode(&stream, &shape).unwrap_err().to_string();
        assert!(err.contains(why) && !err.contains('\n'), "{why}: {err}");
    }
    // A restart marker out of order.
    let rst = data + good[data..].windows(2).position(|w| w == [0xFF, 0xD0]).unwrap();
    let err = decode(&patched(&good, rst + 1, &[0xD3]), &s16).unwrap_err().to_string();
    assert!(err.contains("RST0 expected after MCU 2 of 4, found 0xFFD3"), "{err}");
}

/// A scan without restarts that ends early, and one with more blocks than the frame.
#[test]
fn scans_must_hold_exactly_the_frames_blocks() {
    let (w, h) = (16, 16);
    let good = encode_jpeg(&image(w, h, 1, 4095), w, h, 1, &JpegOptions::default());
    let sof = find(&good, 0xC1);
    let data = find(&good, 0xDA) + 10;
    let mut short = good[..data + 20].to_vec();
    short.extend_from_slice(&[0xFF, 0xD9]);
    let err = decode(&short, &shape(16, 16, 1, 16)).unwrap_err().to_string();
    assert!(err.contains("ends inside MCU"), "{err}");
    let err =
        decode(&patched(&good, sof + 5, &[0, 24]), &shape(16, 24, 1, 16)).unwrap_err().to_string();
    assert!(err.contains("ends inside MCU"), "{err}");
    let err =
        decode(&patched(&good, sof + 5, &[0, 8]), &shape(16, 8, 1, 16)).unwrap_err().to_string();
    assert!(err.contains("after the 2 MCUs: more entropy-coded data"), "{err}");
}

/// Every byte of a small stream flipped, and the stream cut at every byte: an image or an
/// error, never a panic.
#[test]
fn every_flip_and_cut_is_read_or_refused() {
    let (w, h) = (12, 9);
    for o in [
        JpegOptions { restart: 1, ..Default::default() },
        JpegOptions { precision: 8, interleaved: false, wide_quant: true, ..Default::default() },
    ] {
        let count = if o.interleaved { 1 } else { 3 };
        let bits = if o.precision == 8 { 8 } else { 16 };
        let stream = encode_jpeg(&image(w, h, count, 255), w, h, count, &o);
        let s = shape(w as u32, h as u32, count as u16, bits);
        for i in 0..stream.len() {
            for flip in [0xFF, 0x01, 0x80] {
                let _ = decode(&patched(&stream, i, &[stream[i] ^ flip]), &s);
            }
            let _ = decode(&stream[..i], &s);
        }
    }
}
