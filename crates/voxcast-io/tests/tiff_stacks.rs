//! TIFF stacks and folders of numbered PNG/TIFF slices: synthetic volumes written here and
//! read back, numeric order, spacing, and truncated files.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use tiff::encoder::{colortype, TiffEncoder};
use voxcast::volume::VoxelData;
use voxcast_io::tiff::{read_slice_folder, read_tiff_stack};
use voxcast_io::{IoError, Limits, RawOptions};
use voxcast_testkit::scratch;

const W: u32 = 7;
const H: u32 = 5;
const D: u32 = 4;

fn value(i: u32, j: u32, k: u32) -> u32 {
    i * 3 + j * 50 + k * 1000
}

fn write_u16_stack(path: &Path) {
    let mut enc = TiffEncoder::new(BufWriter::new(File::create(path).unwrap())).unwrap();
    for k in 0..D {
        let page: Vec<u16> =
            (0..H).flat_map(|j| (0..W).map(move |i| value(i, j, k) as u16)).collect();
        enc.write_image::<colortype::Gray16>(W, H, &page).unwrap();
    }
}

fn expected_u16() -> Vec<u16> {
    (0..D)
        .flat_map(|k| (0..H).flat_map(move |j| (0..W).map(move |i| value(i, j, k) as u16)))
        .collect()
}

#[test]
fn multi_page_tiff_round_trips() {
    let dir = scratch("tiff-stack");
    let p = dir.join("stack.tif");
    write_u16_stack(&p);
    let opened = read_tiff_stack(&p, Some([0.5, 0.5, 2.0]), &Limits::default()).unwrap();
    assert_eq!(opened.volume.dims(), [W as usize, H as usize, D as usize]);
    assert_eq!(opened.volume.data(), &VoxelData::U16(expected_u16().into()));
    assert_eq!(opened.volume.geometry().spacing(), [0.5, 0.5, 2.0]);
    // Through open_volume with --spacing.
    let raw = RawOptions { spacing: Some([1.0, 2.0, 3.0]), ..Default::default() };
    let v = voxcast_io::open_volume(p.to_str().unwrap(), &raw).unwrap();
    assert_eq!(v.geometry().spacing(), [1.0, 2.0, 3.0]);

    // 8-bit, signed 16-bit and float pages keep their type.
    let p8 = dir.join("s8.tif");
    let mut enc = TiffEncoder::new(BufWriter::new(File::create(&p8).unwrap())).unwrap();
    for k in 0..2u8 {
        enc.write_image::<colortype::Gray8>(2, 1, &[k, 200 + k]).unwrap();
    }
    drop(enc);
    assert_eq!(
        read_tiff_stack(&p8, None, &Limits::default()).unwrap().volume.data(),
        &VoxelData::U8(vec![0, 200, 1, 201].into())
    );
    let pi = dir.join("si16.tif");
    let mut enc = TiffEncoder::new(BufWriter::new(File::create(&pi).unwrap())).unwrap();
    enc.write_image::<colortype::GrayI16>(2, 1, &[-1000, 3000]).unwrap();
    drop(enc);
    assert_eq!(
        read_tiff_stack(&pi, None, &Limits::default()).unwrap().volume.data(),
        &VoxelData::I16(vec![-1000, 3000].into())
    );
    let pf = dir.join("sf.tif");
    let mut enc = TiffEncoder::new(BufWriter::new(File::create(&pf).unwrap())).unwrap();
    enc.write_image::<colortype::Gray32Float>(2, 1, &[0.25, -7.5]).unwrap();
    enc.write_image::<colortype::Gray32Float>(2, 1, &[1.0, 2.0]).unwrap();
    drop(enc);
    assert_eq!(
        read_tiff_stack(&pf, None, &Limits::default()).unwrap().volume.data(),
        &VoxelData::F32(vec![0.25, -7.5, 1.0, 2.0].into())
    );
    // Pages of different sizes are refused.
    let pm = dir.join("mixed.tif");
    let mut enc = TiffEncoder::new(BufWriter::new(File::create(&pm).unwrap())).unwrap();
    enc.write_image::<colortype::Gray8>(2, 1, &[1, 2]).unwrap();
    enc.write_image::<colortype::Gray8>(1, 2, &[1, 2]).unwrap();
    drop(enc);
    let err = read_tiff_stack(&pm, None, &Limits::default()).unwrap_err().to_string();
    assert!(err.contains("page 1") && err.contains("differs"), "{err}");
    // Limits are checked page by page.
    let err =
        read_tiff_stack(&p, None, &Limits::new(W as u64 * H as u64 * 2, 1 << 30)).unwrap_err();
    assert!(matches!(err, IoError::LimitExceeded { .. }), "{err}");
}

#[test]
fn truncated_tiffs_are_errors_not_panics() {
    let dir = scratch("tiff-trunc");
    let p = dir.join("stack.tif");
    write_u16_stack(&p);
    let bytes = std::fs::read(&p).unwrap();
    let cut_path = dir.join("cut.tif");
    for cut in (0..bytes.len()).step_by(7).chain([bytes.len() - 1]) {
        std::fs::write(&cut_path, &bytes[..cut]).unwrap();
        if let Ok(o) = read_tiff_stack(&cut_path, None, &Limits::default()) {
            // A cut after the last page's data leaves whole pages only if it reads at all.
            assert_eq!(o.volume.data(), &VoxelData::U16(expected_u16().into()), "cut at {cut}");
        }
    }
}

/// A one-page little-endian TIFF, written by hand (the encoder writes neither planar nor
/// palette pages): `data` at offset 8, then each tag's values that do not fit its entry.
/// Tags are (tag, SHORT values) or (tag, LONG values); offsets into `data` are absolute.
fn hand_tiff(path: &Path, data: &[u8], tags: &[(u16, Vec<u16>, Vec<u32>)]) {
    let mut out = b"II*\0\0\0\0\0".to_vec();
    out.extend_from_slice(data);
    let mut entries = Vec::new();
    for (tag, shorts, longs) in tags {
        let (kind, count, bytes): (u16, usize, Vec<u8>) = if longs.is_empty() {
            (3, shorts.len(), shorts.iter().flat_map(|v| v.to_le_bytes()).collect())
        } else {
            (4, longs.len(), longs.iter().flat_map(|v| v.to_le_bytes()).collect())
        };
        let value = if bytes.len() <= 4 {
            let mut inline = bytes.clone();
            inline.resize(4, 0);
            inline
        } else {
            let at = out.len() as u32;
            out.extend_from_slice(&bytes);
            at.to_le_bytes().to_vec()
        };
        entries.push((*tag, kind, count as u32, value));
    }
    let ifd = out.len() as u32;
    out[4..8].copy_from_slice(&ifd.to_le_bytes());
    out.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    for (tag, kind, count, value) in entries {
        out.extend_from_slice(&tag.to_le_bytes());
        out.extend_from_slice(&kind.to_le_bytes());
        out.extend_from_slice(&count.to_le_bytes());
        out.extend_from_slice(&value);
    }
    out.extend_from_slice(&0u32.to_le_bytes());
    std::fs::write(path, out).unwrap();
}

/// RGB stored one plane per sample (scikit-image's `multipage_rgb.tif`) and palette pages
/// are refused in one line that names what they are (the planar one said "fewer samples
/// than its size": the decoder gives the first plane only).
#[test]
fn planar_rgb_and_palette_tiffs_name_their_colour() {
    let dir = scratch("tiff-colour");
    let planar = dir.join("planar.tif");
    // 2x1 pixels, the R, G and B planes one strip each (equal channels: grey, were it
    // interleaved).
    hand_tiff(
        &planar,
        &[10, 20, 10, 20, 10, 20],
        &[
            (256, vec![2], vec![]),
            (257, vec![1], vec![]),
            (258, vec![8, 8, 8], vec![]),
            (259, vec![1], vec![]),
            (262, vec![2], vec![]),
            (273, vec![], vec![8, 10, 12]),
            (277, vec![3], vec![]),
            (278, vec![1], vec![]),
            (279, vec![], vec![2, 2, 2]),
            (284, vec![2], vec![]),
        ],
    );
    let err = read_tiff_stack(&planar, None, &Limits::default()).unwrap_err().to_string();
    assert!(err.contains("RGB, 3 samples per pixel in separate planes"), "{err}");
    assert!(err.contains("convert to grey first") && err.lines().count() == 1, "{err}");

    let palette = dir.join("palette.tif");
    let colour_map: Vec<u16> = (0..3 * 256).map(|i| (i % 256) as u16 * 257).collect();
    hand_tiff(
        &palette,
        &[0, 1],
        &[
            (256, vec![2], vec![]),
            (257, vec![1], vec![]),
            (258, vec![8], vec![]),
            (259, vec![1], vec![]),
            (262, vec![3], vec![]),
            (273, vec![], vec![8]),
            (277, vec![1], vec![]),
            (278, vec![1], vec![]),
            (279, vec![], vec![2]),
            (320, colour_map, vec![]),
        ],
    );
    let err = read_tiff_stack(&palette, None, &Limits::default()).unwrap_err().to_string();
    assert!(err.contains("palette (colour-mapped)"), "{err}");

    // Interleaved RGB (SampleFormat given once per sample, which a single-value read took
    // for "tag has invalid type"): equal channels read as grey, colour says what it is.
    let rgb = dir.join("rgb.tif");
    let mut enc = TiffEncoder::new(BufWriter::new(File::create(&rgb).unwrap())).unwrap();
    enc.write_image::<colortype::RGB8>(2, 1, &[7, 7, 7, 9, 9, 9]).unwrap();
    drop(enc);
    let grey = read_tiff_stack(&rgb, None, &Limits::default()).unwrap();
    assert_eq!(grey.volume.data(), &VoxelData::U8(vec![7, 9].into()));
    let mut enc = TiffEncoder::new(BufWriter::new(File::create(&rgb).unwrap())).unwrap();
    enc.write_image::<colortype::RGB8>(2, 1, &[1, 2, 3, 4, 5, 6]).unwrap();
    drop(enc);
    let err = read_tiff_stack(&rgb, None, &Limits::default()).unwrap_err().to_string();
    assert!(err.contains("RGB, 3 samples per pixel with colour"), "{err}");
}

fn write_png(
    path: &Path,
    width: u32,
    height: u32,
    depth: png::BitDepth,
    color: png::ColorType,
    data: &[u8],
) {
    let mut enc = png::Encoder::new(BufWriter::new(File::create(path).unwrap()), width, height);
    enc.set_depth(depth);
    enc.set_color(color);
    enc.write_header().unwrap().write_image_data(data).unwrap();
}

#[test]
fn png_slice_folders_sort_numerically() {
    let dir = scratch("png-slices");
    // slice_2 must come before slice_10, whatever the names sort to as text.
    let numbers = [1u32, 2, 10, 11];
    for (k, n) in numbers.iter().enumerate() {
        let page: Vec<u8> = (0..H)
            .flat_map(|j| (0..W).flat_map(move |i| (value(i, j, k as u32) as u16).to_be_bytes()))
            .collect();
        write_png(
            &dir.join(format!("slice_{n}.png")),
            W,
            H,
            png::BitDepth::Sixteen,
            png::ColorType::Grayscale,
            &page,
        );
    }
    std::fs::write(dir.join("notes.txt"), "ignored").unwrap();
    let opened = read_slice_folder(&dir, Some([1.0, 1.0, 2.5]), &Limits::default()).unwrap();
    assert_eq!(opened.volume.dims(), [W as usize, H as usize, 4]);
    assert_eq!(opened.volume.data(), &VoxelData::U16(expected_u16().into()));
    assert_eq!(opened.volume.geometry().spacing(), [1.0, 1.0, 2.5]);
    // 1..11 with four files: the gaps are reported.
    assert_eq!(opened.warnings.len(), 1, "{:?}", opened.warnings);
    assert!(opened.warnings[0].contains("gaps"));
    // A folder through open_volume.
    let v = voxcast_io::open_volume(dir.to_str().unwrap(), &RawOptions::default()).unwrap();
    assert_eq!(v.data(), opened.volume.data());

    // 8-bit grey stored as RGB with equal channels reads as grey; colour is refused.
    let dir = scratch("png-rgb");
    write_png(
        &dir.join("a0.png"),
        2,
        1,
        png::BitDepth::Eight,
        png::ColorType::Rgb,
        &[5, 5, 5, 9, 9, 9],
    );
    write_png(&dir.join("a1.png"), 2, 1, png::BitDepth::Eight, png::ColorType::Grayscale, &[1, 2]);
    let v = read_slice_folder(&dir, None, &Limits::default()).unwrap().volume;
    assert_eq!(v.data(), &VoxelData::U8(vec![5, 9, 1, 2].into()));
    write_png(
        &dir.join("a2.png"),
        2,
        1,
        png::BitDepth::Eight,
        png::ColorType::Rgb,
        &[5, 6, 5, 9, 9, 9],
    );
    let err = read_slice_folder(&dir, None, &Limits::default()).unwrap_err().to_string();
    assert!(err.contains("a2.png") && err.contains("colour"), "{err}");
    // A slice of another size is refused, naming the file.
    std::fs::remove_file(dir.join("a2.png")).unwrap();
    write_png(&dir.join("a3.png"), 1, 1, png::BitDepth::Eight, png::ColorType::Grayscale, &[1]);
    let err = read_slice_folder(&dir, None, &Limits::default()).unwrap_err().to_string();
    assert!(err.contains("a3.png") && err.contains("differs"), "{err}");
    // Duplicate numbers are refused.
    std::fs::remove_file(dir.join("a3.png")).unwrap();
    write_png(&dir.join("b1.png"), 2, 1, png::BitDepth::Eight, png::ColorType::Grayscale, &[1, 2]);
    let err = read_slice_folder(&dir, None, &Limits::default()).unwrap_err().to_string();
    assert!(err.contains("same slice number"), "{err}");
}

#[test]
fn tiff_slice_folders_and_truncated_pngs() {
    let dir = scratch("tiff-slices");
    for k in 0..3u32 {
        let mut enc = TiffEncoder::new(BufWriter::new(
            File::create(dir.join(format!("z{k:03}.tif"))).unwrap(),
        ))
        .unwrap();
        let page: Vec<u8> = (0..4).map(|i| (k * 10 + i) as u8).collect();
        enc.write_image::<colortype::Gray8>(2, 2, &page).unwrap();
    }
    let v = read_slice_folder(&dir, None, &Limits::default()).unwrap().volume;
    assert_eq!(v.data(), &VoxelData::U8(vec![0, 1, 2, 3, 10, 11, 12, 13, 20, 21, 22, 23].into()));

    let dir = scratch("png-trunc");
    let p = dir.join("s1.png");
    write_png(
        &p,
        W,
        H,
        png::BitDepth::Eight,
        png::ColorType::Grayscale,
        &vec![7u8; (W * H) as usize],
    );
    let bytes = std::fs::read(&p).unwrap();
    for cut in 0..bytes.len() {
        std::fs::write(&p, &bytes[..cut]).unwrap();
        if let Ok(o) = read_slice_folder(&dir, None, &Limits::default()) {
            assert_eq!(
                o.volume.data(),
                &VoxelData::U8(vec![7; (W * H) as usize].into()),
                "cut at {cut}"
            );
        }
    }
}
