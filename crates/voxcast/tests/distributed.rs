//! Sort-last rendering in parts: N processes (threads here, linked by channels; MPI in the
//! CLI's `mpi` feature) each render their kd-tree box from only the voxels it holds, and
//! both compositing algorithms give the one-process image — every mode that composites,
//! orthographic and perspective from several octants, an eye inside the volume, jitter and
//! a crop box — as 16-bit output (at most 2/65535 per channel), for 1, 2, 3, 4, 5 and 8 parts.

use std::sync::mpsc::{channel, Receiver, Sender};

use glam::Vec3;
use voxcast::camera::{Camera, Orbit, Projection};
use voxcast::render::distributed::{composite, Compositing, KdTree, Link, SortLast, Viewpoint};
use voxcast::render::{
    render, Bricking, CropBox, IsoSurface, Limitation, Mode, RenderError, RenderSettings,
};
use voxcast::shade::BlinnPhong;
use voxcast::{Image, Volume, VoxelType};

mod parts;

use parts::{field, levels, transfer};

/// Channels between threads: process `rank` of `size`.
struct Threads {
    rank: usize,
    size: usize,
    to: Vec<Sender<(usize, Vec<f32>)>>,
    from: Receiver<(usize, Vec<f32>)>,
    early: Vec<(usize, Vec<f32>)>,
}

impl Threads {
    fn world(size: usize) -> Vec<Threads> {
        let (senders, receivers): (Vec<_>, Vec<_>) = (0..size).map(|_| channel()).unzip();
        receivers
            .into_iter()
            .enumerate()
            .map(|(rank, from)| Threads { rank, size, to: senders.clone(), from, early: vec![] })
            .collect()
    }
}

impl Link for Threads {
    fn rank(&self) -> usize {
        self.rank
    }
    fn size(&self) -> usize {
        self.size
    }
    fn send(&mut self, to: usize, data: &[f32]) {
        self.to[to].send((self.rank, data.to_vec())).unwrap();
    }
    fn receive(&mut self, from: usize, len: usize) -> Vec<f32> {
        let data = match self.early.iter().position(|(r, _)| *r == from) {
            Some(i) => self.early.remove(i).1,
            None => loop {
                let (r, d) = self.from.recv().unwrap();
                if r == from {
                    break d;
                }
                self.early.push((r, d));
            },
        };
        assert_eq!(data.len(), len, "{} from {from}", self.rank);
        data
    }
    fn exchange(&mut self, with: usize, data: &[f32], len: usize) -> Vec<f32> {
        self.send(with, data);
        self.receive(with, len)
    }
}

/// The frame rendered in `parts` parts, each from its own voxels, composited by
/// `algorithm` on threads.
fn in_parts(
    volume: &Volume,
    camera: &Camera,
    settings: &RenderSettings,
    parts: usize,
    algorithm: Compositing,
) -> Result<Image, RenderError> {
    let tf = transfer();
    let settings =
        settings.clone().with_ray_casting(|r| r.bricks = Some(Bricking { size: 256, tint: false }));
    let geometry = volume.geometry();
    let frame =
        SortLast::new(geometry, volume.voxel_type(), camera, &tf, &settings, volume.value_range())?;
    let tree = KdTree::new(volume.dims(), parts).unwrap();
    let view = Viewpoint::of(camera, geometry);
    let mut partials = Vec::new();
    for p in 0..parts {
        let part = tree.part(p);
        let held = volume.region(&part.held(frame.ghost(), volume.dims())).unwrap();
        partials.push(frame.render(&part, &held, None)?.0);
    }
    let kind = frame.partial();
    let composited = std::thread::scope(|s| {
        let handles: Vec<_> = Threads::world(parts)
            .into_iter()
            .zip(partials)
            .map(|(mut link, image)| {
                let (tree, view) = (&tree, &view);
                s.spawn(move || composite(&mut link, tree, view, kind, image, algorithm))
            })
            .collect();
        let mut out: Vec<_> = handles.into_iter().map(|h| h.join().unwrap()).collect();
        assert!(out[1..].iter().all(Option::is_none), "only process 0 ends with the image");
        out.swap_remove(0).expect("process 0 has the image")
    });
    Ok(frame.finish(composited))
}

fn difference(a: &Image, b: &Image) -> u16 {
    levels(a).iter().zip(&levels(b)).map(|(p, q)| p.abs_diff(*q)).max().unwrap_or(0)
}

fn modes() -> Vec<(&'static str, RenderSettings)> {
    let plain = RenderSettings { early_ray_termination: 1.0, ..RenderSettings::default() };
    let shaded = RenderSettings { shading: Some(BlinnPhong::default()), ..plain.clone() };
    let iso = vec![
        IsoSurface { value: 300.0, rgb: Vec3::new(0.3, 0.6, 1.0), alpha: 0.4 },
        IsoSurface { value: 700.0, rgb: Vec3::new(1.0, 0.8, 0.3), alpha: 1.0 },
    ];
    vec![
        ("dvr", plain.clone()),
        ("dvr shaded", shaded.clone()),
        ("iso", shaded.clone().with_mode(Mode::Iso(iso))),
        ("mip", plain.clone().with_mode(Mode::Mip)),
        ("minip", plain.clone().with_mode(Mode::Minip)),
        ("average", plain.clone().with_mode(Mode::Average)),
    ]
}

fn views() -> Vec<Orbit> {
    let mut out = Vec::new();
    for projection in [Projection::Orthographic, Projection::Perspective] {
        for (azimuth, elevation) in [(35.0, 30.0), (215.0, -30.0), (125.0, 60.0)] {
            out.push(Orbit { azimuth, elevation, projection, ..Orbit::default() });
        }
    }
    out
}

#[test]
fn parts_composite_to_the_one_process_image() {
    let volume = field([23, 19, 15], VoxelType::F32);
    let tf = transfer();
    for (name, settings) in modes() {
        for orbit in views() {
            let camera = Camera::orbit(volume.geometry(), &orbit, 36, 30).unwrap();
            let (whole, _) = render(&volume, &camera, &tf, &settings).unwrap();
            for parts in [1, 2, 3, 4, 5, 8] {
                for algorithm in [Compositing::Tree, Compositing::BinarySwap] {
                    let image = in_parts(&volume, &camera, &settings, parts, algorithm).unwrap();
                    let d = difference(&whole, &image);
                    assert!(d <= 2, "{name}, {orbit:?}, {parts} parts, {algorithm}: {d}/65535");
                }
            }
        }
    }
}

#[test]
fn an_eye_inside_jitter_and_a_crop_box_in_parts() {
    let volume = field([21, 18, 16], VoxelType::U16);
    let tf = transfer();
    let plain = RenderSettings { early_ray_termination: 1.0, ..RenderSettings::default() };
    let jitter = RenderSettings { jitter: true, ..plain.clone() };
    let mut crop = plain.clone();
    crop.clip.crop = Some(CropBox { lo: [3.0, 2.5, 1.0], hi: [17.0, 15.0, 12.5] });
    let inside = Orbit {
        azimuth: 40.0,
        elevation: 20.0,
        projection: Projection::Perspective,
        dolly: 0.12,
        ..Orbit::default()
    };
    let outside = Orbit { azimuth: 300.0, elevation: -25.0, ..Orbit::default() };
    for (name, settings, orbit) in [
        ("eye inside", plain.clone(), inside),
        ("eye inside, mip", plain.clone().with_mode(Mode::Mip), inside),
        ("jitter", jitter, outside),
        ("crop", crop, outside),
    ] {
        let camera = Camera::orbit(volume.geometry(), &orbit, 32, 28).unwrap();
        let (whole, _) = render(&volume, &camera, &tf, &settings).unwrap();
        for parts in [2, 3, 4, 7] {
            for algorithm in [Compositing::Tree, Compositing::BinarySwap] {
                let image = in_parts(&volume, &camera, &settings, parts, algorithm).unwrap();
                let d = difference(&whole, &image);
                assert!(d <= 2, "{name}, {parts} parts, {algorithm}: {d}/65535");
            }
        }
    }
}

#[test]
fn modes_that_do_not_composite_are_refused() {
    let volume = field([9, 9, 9], VoxelType::U8);
    let camera = Camera::orbit(volume.geometry(), &Orbit::default(), 8, 8).unwrap();
    let lmip = RenderSettings::default().with_mode(Mode::Lmip { threshold: 10.0 });
    let err = in_parts(&volume, &camera, &lmip, 2, Compositing::Tree).unwrap_err();
    assert!(
        matches!(err, RenderError::Limited { why: Limitation::NotComposited("lmip"), .. }),
        "{err}"
    );
    assert!(err.to_string().contains("not composited across processes"), "{err}");
}
