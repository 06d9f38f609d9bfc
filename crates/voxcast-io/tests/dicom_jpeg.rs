//! JPEG Extended (1.2.840.10008.1.2.4.51) through `open`: a small 12-bit file made by the
//! tests' encoder against the samples libjpeg gives (GDCM), multi-frame objects with and
//! without a Basic Offset Table, and pydicom's `JPGExtended.dcm` where its wheel is cached.

#![cfg(feature = "dicom")]

mod dicom_files;

use std::path::{Path, PathBuf};

use dicom_core::VR;
use dicom_dictionary_std::tags;
use dicom_files::jpeg_encoder::{encode_jpeg, JpegOptions};
use dicom_files::{mr_slice, put_fragments, set_size, strings, write, JPEG_EXTENDED};
use voxcast::volume::VoxelData;
use voxcast_io::{open, IoError, Limits, Opened, RawOptions};
use voxcast_testkit::scratch;

fn read(path: &Path) -> Result<Opened, IoError> {
    open(path.to_str().unwrap(), &RawOptions::default(), &Limits::default())
}

fn u16_voxels(opened: &Opened) -> Vec<u16> {
    match opened.volume.data() {
        VoxelData::U16(v) => v.to_vec(),
        other => panic!("u16 expected, got {:?}", other.voxel_type()),
    }
}

/// The committed small file: 19 × 13 pixels of 12 bits (partial blocks at the right and
/// bottom), a 16-bit quantisation table with values past 255, a restart interval of 2, and
/// edges that ring past 0 and 4095 (the range limit).
fn small_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/jpeg_extended_12bit.dcm")
}

const SMALL: (usize, usize) = (19, 13);

/// Its image: dark and saturated bands with a gradient between.
fn small_image() -> Vec<u16> {
    let (w, h) = SMALL;
    let mut v = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let s = match (x + 2 * y) % 11 {
                0..=2 => 0,
                3..=5 => 4095,
                k => (k as u16 - 5) * 600 + 7 * y as u16,
            };
            v.push(s);
        }
    }
    v
}

/// Rewrites `tests/data/jpeg_extended_12bit.dcm` (run with `--ignored` after changing the
/// encoder or the image; then update `SMALL_EXPECTED` from a reference decoder).
#[test]
#[ignore]
fn write_the_small_file() {
    let (w, h) = SMALL;
    let quant: [u16; 64] = std::array::from_fn(|i| 2 + 5 * i as u16);
    let o = JpegOptions { quant, restart: 2, wide_quant: true, ..Default::default() };
    let stream = encode_jpeg(&small_image(), w, h, 1, &o);
    let mut obj = mr_slice(16);
    set_size(&mut obj, w as u16, h as u16, 12);
    put_fragments(&mut obj, vec![], vec![stream]);
    std::fs::create_dir_all(small_file().parent().unwrap()).unwrap();
    write(obj, &small_file(), JPEG_EXTENDED);
}

/// The samples of the small file as GDCM 3.2.6 decodes it (IJG libjpeg built for 12 bits;
/// `gdcm.ImageReader` in python-gdcm). pylibjpeg 2 (Thomas Richter's libjpeg, another
/// integer IDCT) differs from these by up to 2 at 98 of the 247 samples.
#[rustfmt::skip]
const SMALL_EXPECTED: [u16; 19 * 13] = [
    17, 0, 32, 4089, 4086, 4078, 590, 1181, 1826, 2426, 3003, 99, 0, 6, 4095, 4095, 4013, 651, 1150,
    70, 4095, 4064, 4074, 640, 1229, 1832, 2359, 2979, 0, 23, 0, 4035, 4095, 4026, 587, 1299, 1718, 2440,
    3944, 4006, 617, 1288, 1787, 2382, 3075, 78, 21, 0, 4042, 4095, 4095, 600, 1224, 1824, 2439, 2999, 0,
    706, 1264, 1792, 2264, 3019, 38, 0, 0, 4013, 4095, 4095, 581, 1209, 1786, 2522, 3016, 0, 94, 21,
    1909, 2342, 3024, 102, 0, 0, 4087, 4095, 4095, 638, 1275, 1893, 2454, 3056, 0, 24, 6, 4082, 4095,
    2920, 20, 82, 0, 4095, 4095, 4095, 555, 1164, 1827, 2388, 2958, 2, 0, 9, 4075, 4095, 4093, 618,
    43, 35, 4073, 4095, 4081, 653, 1215, 1926, 2474, 3037, 57, 0, 0, 4095, 4095, 4095, 564, 1251, 1864,
    4072, 4095, 4087, 606, 1227, 1850, 2427, 3019, 0, 24, 0, 4095, 4095, 4029, 600, 1202, 1869, 2431, 3030,
    4093, 699, 1255, 1849, 2494, 3035, 0, 0, 0, 4095, 4080, 4095, 682, 1256, 1769, 2472, 3091, 0, 89,
    1260, 1792, 2507, 3047, 0, 0, 55, 4095, 4095, 4095, 643, 1253, 1830, 2463, 3165, 0, 60, 65, 4023,
    2437, 3131, 0, 0, 0, 4095, 4002, 4095, 647, 1220, 1927, 2431, 3101, 0, 20, 55, 3970, 4069, 4095,
    9, 0, 46, 4075, 4095, 4008, 725, 1187, 1861, 2486, 3022, 0, 0, 0, 4042, 4095, 4095, 711, 1225,
    0, 4095, 4095, 4095, 619, 1286, 1857, 2605, 3122, 65, 11, 125, 4095, 4095, 4095, 663, 1207, 1826, 2502,
];

#[test]
fn a_small_12_bit_file_decodes_as_libjpeg_does() {
    let opened = read(&small_file()).unwrap();
    assert_eq!(opened.volume.geometry().dims(), [SMALL.0, SMALL.1, 1]);
    let got = u16_voxels(&opened);
    let differing: Vec<usize> = (0..got.len()).filter(|i| got[*i] != SMALL_EXPECTED[*i]).collect();
    assert!(
        differing.is_empty(),
        "{} samples differ, first at {:?}",
        differing.len(),
        differing.first()
    );
    // And close to the image it was made from (a coarse table: not equal).
    let error = got.iter().zip(small_image()).map(|(a, b)| (*a as i32 - b as i32).abs()).max();
    assert!(error.unwrap() < 1200, "{error:?}");
}

/// Three frames: with a Basic Offset Table and a frame split over two fragments, and with
/// one fragment per frame and no table. Each frame reads back within 1 of its image.
#[test]
fn multi_frame_objects_find_their_frames() {
    let dir = scratch("dicom-jpeg-frames");
    let (w, h) = (10, 9);
    let images: Vec<Vec<u16>> =
        (0..3u16).map(|f| (0..(w * h) as u16).map(|i| 30 * i + 500 * f).collect()).collect();
    let streams: Vec<Vec<u8>> = images
        .iter()
        .map(|im| encode_jpeg(im, w, h, 1, &JpegOptions::default()))
        .map(|mut s| {
            s.resize(s.len().div_ceil(2) * 2, 0);
            s
        })
        .collect();
    let (a, b) = streams[1].split_at((streams[1].len() / 2) & !1);
    let split = vec![streams[0].clone(), a.to_vec(), b.to_vec(), streams[2].clone()];
    let item = |f: &Vec<u8>| 8 + f.len() as u32;
    let table = vec![0, item(&split[0]), item(&split[0]) + item(&split[1]) + item(&split[2])];
    for (name, offsets, fragments) in
        [("bot.dcm", table, split.clone()), ("plain.dcm", vec![], streams.clone())]
    {
        let mut obj = mr_slice(16);
        set_size(&mut obj, w as u16, h as u16, 12);
        strings(&mut obj, tags::NUMBER_OF_FRAMES, VR::IS, &["3"]);
        strings(&mut obj, tags::SPACING_BETWEEN_SLICES, VR::DS, &["2"]);
        put_fragments(&mut obj, offsets, fragments);
        let opened = read(&write(obj, &dir.join(name), JPEG_EXTENDED)).unwrap();
        assert_eq!(opened.volume.geometry().dims(), [w, h, 3]);
        let got = u16_voxels(&opened);
        for (f, im) in images.iter().enumerate() {
            let frame = &got[f * w * h..(f + 1) * w * h];
            let e = frame.iter().zip(im).map(|(a, b)| (*a as i32 - *b as i32).abs()).max();
            assert!(e.unwrap() <= 1, "{name} frame {f}: {e:?}");
        }
    }
}

/// A JPEG that disagrees with its DICOM attributes is refused with the cause, in one line.
#[test]
fn attributes_and_stream_must_agree() {
    let dir = scratch("dicom-jpeg-disagree");
    let stream = encode_jpeg(&[100; 64], 8, 8, 1, &JpegOptions::default());
    let mut obj = mr_slice(16);
    set_size(&mut obj, 8, 6, 12);
    put_fragments(&mut obj, vec![], vec![stream.clone()]);
    let err = read(&write(obj, &dir.join("rows.dcm"), JPEG_EXTENDED)).unwrap_err().to_string();
    assert!(err.contains("differs from Columns x Rows 8x6") && !err.contains('\n'), "{err}");
    let mut obj = mr_slice(8);
    set_size(&mut obj, 8, 8, 8);
    put_fragments(&mut obj, vec![], vec![stream]);
    let err = read(&write(obj, &dir.join("bits.dcm"), JPEG_EXTENDED)).unwrap_err().to_string();
    assert!(err.contains("12-bit samples do not fit BitsAllocated 8"), "{err}");
}

/// FNV-1a (64 bits) of the samples as little-endian bytes.
fn fnv1a(samples: &[u16]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in samples.iter().flat_map(|s| s.to_le_bytes()) {
        h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// pydicom's `JPGExtended.dcm` (1024 × 256, 12 bits) and `JPEG-lossy.dcm` (the same stream
/// with its scan's spectral selection left 0, 0, which libjpeg decodes with a warning),
/// where `scripts/peer-data` has cached the pydicom wheel: the samples' hash as GDCM
/// decodes them (pylibjpeg differs by 1 at 3612 of the 262144 and refuses
/// `JPEG-lossy.dcm`).
#[test]
fn pydicom_jpeg_extended_files_match_libjpeg() {
    let cache = std::env::var_os("VOXCAST_PEER_CACHE")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".cache/voxcast-peer")));
    let Some(files) = cache.map(|c| c.join("files/pydicom/data/test_files")) else { return };
    for name in ["JPGExtended.dcm", "JPEG-lossy.dcm"] {
        let path = files.join(name);
        if !path.exists() {
            eprintln!("{} not there: skipped", path.display());
            continue;
        }
        let got = u16_voxels(&read(&path).unwrap());
        assert_eq!(got.len(), 1024 * 256);
        assert_eq!(fnv1a(&got), 0x55ea_d43f_2558_5a5c, "{name}");
    }
}
